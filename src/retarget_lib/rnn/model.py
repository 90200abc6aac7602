"""The thesis's RNN retargeter (section 5.3, Algorithm 1): configuration, training, prediction.

For every blendshape the retargeter holds small LSTM classifiers (see
:mod:`retarget_lib.rnn.batched`): a first-stage model over the weight's
classes (:mod:`retarget_lib.rnn.quantise`) and, for the two-stage schemes,
one second-stage model per dozen, trained only on examples of that dozen.
``direction="lstm"`` uses one model per stage that reads the current and
previous frames; ``"blstm"`` is the thesis's BLSTM: a second model per stage
reads the current and future frames, and the two models' class probabilities
are multiplied before the argmax. ``"bidirectional"`` is not the thesis's:
it is torch's bidirectional LSTM (``nn.LSTM(bidirectional=True)``), one
model per stage that joins the two directions inside one network, offered
to compare the two ways of looking both ways.

Frames are fed so that the predicted frame comes last: ``t-k+1 .. t`` for the
backward model and ``t+k-1 .. t`` for the forward one, ``k`` the time steps;
the bidirectional model reads ``t-k+1 .. t+k-1`` in time order, and each of
its directions reaches ``t`` after ``k`` frames.
Inputs are the face markers' coordinates, standardised with the mean and
standard deviation of the frames given to :meth:`RNNRetargeter.fit` (the
thesis does not say how it scaled its inputs; raw millimetres would saturate
the gates).

Where a dozen has no training example, no second-stage model can be
trained; a first-stage prediction of that dozen then takes the dozen's
middle value, and :attr:`RNNRetargeter.untrained` lists those dozens.
"""

from __future__ import annotations

import json
import time
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..markers import BLENDSHAPES, FACE_MARKERS, input_features
from . import batched
from .quantise import SCHEMES, join_weights, n_first, n_second, split_weights

DIRECTIONS: tuple[str, ...] = ("lstm", "blstm", "bidirectional")
INPUTS: tuple[str, ...] = ("all", "regions", "specific")
_FORMAT = 2  # version of the saved file layout (2: .npz, no pickle)


@dataclass(frozen=True)
class RNNConfig:
    """Every setting of one RNN retargeter; the defaults are the thesis's section 5.3.1 setup.

    Attributes:
        scheme: ``"basic"``, ``"ceil"``, ``"floor"`` or ``"round"`` (section 5.3.1).
        direction: ``"lstm"`` (previous frames), ``"blstm"`` (the thesis's product of
            two models) or ``"bidirectional"`` (torch's bidirectional LSTM, not the thesis's).
        inputs: ``"all"`` markers, Table 1 ``"regions"`` or Table 2 ``"specific"`` markers.
        steps: time steps, the frames each model reads (1 to 11; the thesis uses 2 to 6).
        hidden: hidden units of each cell (the thesis's "hidden layers").
        layers: stacked cells (section 5.3.8).
        dropout: probability of dropping an input value of a cell while training (5.3.5).
        first_iterations, first_batch: training of the first stage.
        second_iterations, second_batch: training of each second-stage model.
        learning_rate: Adam's step size.
        blendshapes: which blendshapes get models (the others are predicted as 0).
        seed: seeds every model's initial weights and mini-batches.
    """

    scheme: str = "ceil"
    direction: str = "lstm"
    inputs: str = "all"
    steps: int = 2
    hidden: int = 400
    layers: int = 1
    dropout: float = 0.0
    first_iterations: int = 10_000
    first_batch: int = 200
    second_iterations: int = 1_000
    second_batch: int = 100
    learning_rate: float = 0.001
    blendshapes: tuple[str, ...] = BLENDSHAPES
    seed: int = 0

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> RNNConfig:
        """The configuration that ``dataclasses.asdict`` gave as ``values`` (also read back from JSON)."""
        return cls(**{**values, "blendshapes": tuple(values["blendshapes"])})

    def __post_init__(self) -> None:
        checks = [
            (self.scheme in SCHEMES, f"scheme must be one of {SCHEMES}"),
            (self.direction in DIRECTIONS, f"direction must be one of {DIRECTIONS}"),
            (self.inputs in INPUTS, f"inputs must be one of {INPUTS}"),
            (1 <= self.steps <= 11, "steps must be 1 to 11"),
            (self.hidden >= 1 and self.layers >= 1, "hidden and layers must be at least 1"),
            (0 <= self.dropout < 1, "dropout must be in [0, 1)"),
            (
                min(self.first_iterations, self.first_batch, self.second_batch) >= 1
                and self.second_iterations >= 0,
                "first_iterations and batch sizes must be at least 1, second_iterations at least 0",
            ),
            (self.learning_rate > 0, "learning_rate must be positive"),
            (
                len(self.blendshapes) > 0 and set(self.blendshapes) <= set(BLENDSHAPES),
                f"blendshapes must be a non-empty subset of {BLENDSHAPES}",
            ),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(f"RNNConfig: {message}; got {self}")

    @property
    def sides(self) -> tuple[str, ...]:
        """The models per stage: ``("backward",)`` for LSTM, ``("backward", "forward")`` for
        BLSTM, ``("both",)`` for the bidirectional LSTM."""
        return {
            "lstm": ("backward",),
            "blstm": ("backward", "forward"),
            "bidirectional": ("both",),
        }[self.direction]

    @property
    def margins(self) -> tuple[int, int]:
        """Frames needed before and after a predicted frame."""
        k = self.steps - 1
        return k, (0 if self.direction == "lstm" else k)

    def offsets(self, side: str) -> np.ndarray:
        """Frame offsets fed to a ``side`` model: the predicted frame last, or in the middle for ``"both"``."""
        k = self.steps - 1
        return {
            "backward": np.arange(-k, 1),
            "forward": np.arange(k, -1, -1),
            "both": np.arange(-k, k + 1),
        }[side]


@dataclass(frozen=True)
class _Slot:
    """Which blendshape, side, stage and dozen a model of a stack serves."""

    blendshape: int
    side: int
    stage: int
    dozen: int


@dataclass(eq=False)
class RNNRetargeter:
    """A trained (or untrained) RNN retargeter: ``fit`` on frames and targets, ``predict`` weights."""

    config: RNNConfig = field(default_factory=RNNConfig)

    def __post_init__(self) -> None:
        self.stacks: list[batched.StackedLSTM] = []
        self.slots: list[list[_Slot]] = []
        self.mean = np.zeros(3 * len(FACE_MARKERS))
        self.scale = np.ones(3 * len(FACE_MARKERS))
        self.untrained: list[tuple[str, int]] = []
        self.losses: list[np.ndarray] = []  # per stack: (iterations, models) training losses

    # ------------------------------------------------------------------ training

    def fit(
        self,
        frames: np.ndarray,
        weights: np.ndarray,
        middles: np.ndarray,
        *,
        device: str | None = None,
        progress: bool | None = None,
    ) -> RNNRetargeter:
        """Train on the windows around ``middles``.

        Args:
            frames: ``(T, 53, 3)`` cleaned face markers, one contiguous array
                (for example :attr:`retarget_lib.protocol.Corpus.frames`).
            weights: ``(T, 14)`` the targets (solved weights) of those frames.
            middles: ``(n,)`` frames to learn; each needs the margins of the
                configuration inside ``frames`` (windows from the protocol do).
            device: ``"cpu"`` (default) or ``"cuda"``; prediction then runs there too.
            progress: show progress bars (default: for long runs).
        """
        trained = fit_many(
            self.config, frames, weights, [middles], device=device, progress=progress
        )[0]
        self.__dict__.update(trained.__dict__)
        return self

    # ---------------------------------------------------------------- prediction

    def predict_windows(
        self, frames: np.ndarray, middles: np.ndarray, *, device: str | None = None
    ) -> np.ndarray:
        """Weights ``(n, 14)`` of the frames ``middles`` of ``frames`` ``(T, 53, 3)``."""
        feats, mids = self._window_features(frames, middles, self._on(device))
        cfg = self.config
        n = len(mids)
        first = np.zeros((len(BLENDSHAPES), n), dtype=np.int64)
        second = np.zeros_like(first)
        joint: dict[int, np.ndarray] = {}
        for stack, slots in self._stage(0):
            probs = batched.probabilities(stack, self._specs(slots), feats, [mids] * len(slots))
            for slot, p in zip(slots, probs, strict=True):
                joint[slot.blendshape] = joint.get(slot.blendshape, 1.0) * p
        for b, p in joint.items():
            first[b] = p.argmax(axis=1)
        sizes = n_second(cfg.scheme)
        middle = (np.array(sizes) - 1) // 2
        for b in joint:  # dozens without a model: their middle value
            second[b] = middle[first[b]]
        joint2: dict[tuple[int, int], np.ndarray] = {}
        for stack, slots in self._stage(1):
            rows = [np.flatnonzero(first[s.blendshape] == s.dozen) for s in slots]
            probs = batched.probabilities(stack, self._specs(slots), feats, [mids[r] for r in rows])
            for slot, p in zip(slots, probs, strict=True):
                key = (slot.blendshape, slot.dozen)
                joint2[key] = joint2.get(key, 1.0) * p
        for (b, d), p in joint2.items():
            second[b, first[b] == d] = p.argmax(axis=1)
        out = np.zeros((n, len(BLENDSHAPES)))
        for b in joint:
            out[:, b] = join_weights(first[b], second[b], cfg.scheme)
        return out

    def first_stage_probabilities(
        self, frames: np.ndarray, middles: np.ndarray, blendshape: str
    ) -> dict[str, np.ndarray]:
        """Each side's first-stage class probabilities ``(n, classes)`` for one blendshape.

        With ``direction="blstm"`` the prediction is the argmax of the product
        of the ``"backward"`` and ``"forward"`` entries.
        """
        b = BLENDSHAPES.index(blendshape)
        feats, mids = self._window_features(frames, middles, self._on(None))
        out = {}
        for stack, slots in self._stage(0):
            wanted = [i for i, s in enumerate(slots) if s.blendshape == b]
            if wanted:
                sub = stack.subset(wanted)
                picked = [slots[i] for i in wanted]
                probs = batched.probabilities(sub, self._specs(picked), feats, [mids] * len(wanted))
                out.update(
                    {self.config.sides[s.side]: p for s, p in zip(picked, probs, strict=True)}
                )
        if not out:
            raise ValueError(f"no model for blendshape {blendshape!r} in this retargeter")
        return out

    def predict(self, frames: np.ndarray, *, device: str | None = None) -> np.ndarray:
        """Weights ``(T, 14)`` for a contiguous sequence of frames ``(T, 53, 3)``.

        The first and last frames lack the neighbours the models read
        (:attr:`RNNConfig.margins`); their rows are NaN, and the thesis skips
        them for both methods when it compares costs.
        """
        before, after = self.config.margins
        out = np.full((len(frames), len(BLENDSHAPES)), np.nan)
        mids = np.arange(before, len(frames) - after)
        if len(mids):
            out[mids] = self.predict_windows(frames, mids, device=device)
        return out

    def _window_features(
        self, frames: np.ndarray, middles: np.ndarray, device: torch.device
    ) -> tuple[torch.Tensor, np.ndarray]:
        """Features of the frames the windows around ``middles`` read, and the middles among them."""
        margins = self.config.margins
        rows, (mids,) = _read_rows([_check_middles(middles, len(frames), margins)], margins)
        return _features(frames[rows], self.mean, self.scale, device), mids

    def _on(self, device: str | None) -> torch.device:
        """The device to predict on (default: where the models are); moves them there."""
        if not self.stacks:
            raise RuntimeError("RNNRetargeter: call fit (or load) before predicting")
        dev = _device(device) if device else self.stacks[0].out_weight.device
        self.stacks = [s.to(dev) for s in self.stacks]
        return dev

    def _stage(self, stage: int) -> list[tuple[batched.StackedLSTM, list[_Slot]]]:
        """The stacks (one per input size) holding the models of ``stage`` (0: first, 1: second)."""
        return [(s, x) for s, x in zip(self.stacks, self.slots, strict=True) if x[0].stage == stage]

    def _specs(self, slots: list[_Slot]) -> list[batched.ModelSpec]:
        """What each model reads (its frames and columns), for prediction."""
        cfg = self.config
        return [
            batched.ModelSpec(
                middles=np.zeros(0, dtype=np.int64),
                labels=np.zeros(0, dtype=np.int64),
                n_classes=0,
                offsets=cfg.offsets(cfg.sides[slot.side]),
                columns=input_features(BLENDSHAPES[slot.blendshape], cfg.inputs),
                seed=0,
            )
            for slot in slots
        ]

    # ------------------------------------------------------------------- storage

    def save(self, path: str | Path) -> Path:
        """Write the configuration and weights to ``path``: an ``.npz`` of arrays and one JSON text.

        Nothing in it is pickled: :meth:`load` reads it with ``allow_pickle=False``.
        """
        if not self.stacks:
            raise RuntimeError("RNNRetargeter.save: nothing trained to save")
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "format": _FORMAT,
            "config": asdict(self.config),
            "untrained": [[b, d] for b, d in self.untrained],
            "stacks": [
                {
                    "in_dims": s.in_dims,
                    "n_classes": s.n_classes,
                    "slots": [[x.blendshape, x.side, x.stage, x.dozen] for x in slots],
                    "state": list(s.state_dict()),
                }
                for s, slots in zip(self.stacks, self.slots, strict=True)
            ],
        }
        arrays = {
            f"stack{i}.{name}": value.detach().cpu().numpy()
            for i, s in enumerate(self.stacks)
            for name, value in s.state_dict().items()
        }
        with path.open("wb") as f:  # a file object: np.savez would append .npz to a name
            np.savez(f, meta=np.array(json.dumps(meta)), mean=self.mean, scale=self.scale, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path, *, device: str | None = None) -> RNNRetargeter:
        """Read a retargeter written by :meth:`save`; a ``ValueError`` names a bad file or array."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {name: z[name] for name in z.files}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
            raise ValueError(f"{path}: not a saved RNN retargeter ({err})") from err
        if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
            raise ValueError(f"{path}: not a saved RNN retargeter of format {_FORMAT}")
        out = cls(RNNConfig.from_dict(meta["config"]))
        out.mean, out.scale = arrays["mean"], arrays["scale"]
        out.untrained = [(str(b), int(d)) for b, d in meta["untrained"]]
        dev = _device(device)
        for i, entry in enumerate(meta["stacks"]):
            stack = _new_stack(out.config, entry["in_dims"], entry["n_classes"], None)
            missing = [n for n in entry["state"] if f"stack{i}.{n}" not in arrays]
            if missing:
                raise ValueError(f"{path}: array stack{i}.{missing[0]} is missing")
            state = {n: torch.from_numpy(arrays[f"stack{i}.{n}"]) for n in entry["state"]}
            try:
                stack.load_state_dict(state)
            except RuntimeError as err:
                raise ValueError(
                    f"{path}: stack {i} does not fit its configuration ({err})"
                ) from err
            out.stacks.append(stack.to(dev).eval())
            out.slots.append([_Slot(*map(int, s)) for s in entry["slots"]])
        return out


# ---------------------------------------------------------------------- helpers


def _device(device: str | None) -> torch.device:
    if device in (None, "cpu"):
        return torch.device("cpu")
    if device == "cuda":
        if not torch.cuda.is_available():
            raise RuntimeError("device='cuda' asked for, but torch sees no CUDA device")
        return torch.device("cuda")
    raise ValueError(f"device must be 'cpu' or 'cuda', got {device!r}")


def _features(
    frames: np.ndarray, mean: np.ndarray, scale: np.ndarray, device: torch.device
) -> torch.Tensor:
    """Standardised flat frames with a trailing zero column, as a float32 tensor on ``device``."""
    f = np.asarray(frames, dtype=np.float64)
    if f.ndim != 3 or f.shape[1:] != (len(FACE_MARKERS), 3):
        raise ValueError(f"frames must be (T, {len(FACE_MARKERS)}, 3), got {f.shape}")
    if not np.isfinite(f).all():
        raise ValueError("frames has missing or infinite values; clean them first")
    flat = (f.reshape(len(f), -1) - mean) / scale
    out = np.zeros((len(f), flat.shape[1] + 1), dtype=np.float32)
    out[:, :-1] = flat
    return torch.from_numpy(out).to(device)


def _read_rows(
    middles: list[np.ndarray], margins: tuple[int, int] | list[tuple[int, int]]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The frames that the windows around ``middles`` read, and each middle's place among them.

    Features are computed for these frames only, not for a whole corpus. A
    window's frames are consecutive, so they stay consecutive among the rows
    and the models' offsets apply unchanged to the new positions. A list of
    margins reads the frames that any of them needs.
    """
    spans = [np.arange(-before, after + 1) for before, after in np.atleast_2d(margins)]
    read = [(m[:, None] + span).ravel() for m in middles for span in spans]
    rows = np.unique(np.concatenate(read))
    return rows, [np.searchsorted(rows, m) for m in middles]


def _check_middles(middles: np.ndarray, n_frames: int, margins: tuple[int, int]) -> np.ndarray:
    mids = np.asarray(middles, dtype=np.int64)
    if mids.ndim != 1:
        raise ValueError(f"middles must be one-dimensional, got shape {mids.shape}")
    before, after = margins
    bad = (mids < before) | (mids >= n_frames - after)
    if bad.any():
        raise ValueError(
            f"middle frame {int(mids[bad][0])} lacks the {before} frames before and {after} after "
            f"it that the models read (frames 0..{n_frames - 1})"
        )
    return mids


def _new_stack(
    cfg: RNNConfig, in_dims: list[int], n_classes: list[int], seeds: list[int] | None
) -> batched.StackedLSTM:
    return batched.StackedLSTM(
        in_dims,
        n_classes,
        cfg.hidden,
        cfg.layers,
        cfg.dropout,
        seeds,
        initialise=seeds is not None,
        bidirectional=cfg.direction == "bidirectional",
    )


def fit_many(
    config: RNNConfig,
    frames: np.ndarray,
    weights: np.ndarray,
    train_middles: list[np.ndarray],
    *,
    device: str | None = None,
    progress: bool | None = None,
) -> list[RNNRetargeter]:
    """Train one retargeter per entry of ``train_middles`` (e.g. cross-validation folds) at once.

    All their models (blendshapes x sides x stages x folds) are stacked and
    trained together, first stages in one stack and second stages in another;
    retargeter ``i`` gets the models trained on ``train_middles[i]``. Each
    model's result is the same as if it were trained alone: its seed depends
    on the configuration's seed, its blendshape, side, stage and dozen, not on
    the other models or on which training set it belongs to.
    """
    [(_, trained, _)] = fit_shared(
        [config], frames, weights, train_middles, device=device, progress=progress
    )
    return trained


def fit_shared(
    configs: list[RNNConfig],
    frames: np.ndarray,
    weights: np.ndarray,
    train_middles: list[np.ndarray],
    *,
    device: str | None = None,
    progress: bool | None = None,
) -> Iterator[tuple[int, list[RNNRetargeter], float]]:
    """:func:`fit_many` of several configurations on the same training sets, each model trained once.

    Two configurations can hold the same model: an LSTM's model is the
    backward model of the BLSTM with the same settings (same offsets, inputs,
    seed, examples and training). Such a model is trained once and serves
    both. Models without dropout that train alike share a stack whichever
    configuration they come from; a configuration with dropout keeps its
    stacks to itself, because its masks are drawn for a whole stack.

    The configurations are trained a group at a time, a group being those
    that share models (directly or through another), and the iterator yields
    each configuration of a group as ``(index in configs, retargeters (one
    per training set), training seconds)`` before the next group trains, so
    that only one group's models are held at once. The seconds are the time
    of the stacks that hold the configuration's models, each stack's time
    shared out by its models, so that a shared model counts in full for each
    configuration that holds it. The arguments are checked before this
    returns.
    """
    dev = _device(device)
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (len(frames), len(BLENDSHAPES)):
        raise ValueError(f"weights must be ({len(frames)}, {len(BLENDSHAPES)}), got {w.shape}")
    flat = np.asarray(frames, dtype=np.float64).reshape(len(frames), -1)
    mean, scale = flat.mean(axis=0), flat.std(axis=0)
    if not np.isfinite(mean).all():
        raise ValueError("frames has missing or infinite values; clean them first")
    scale[scale == 0] = 1.0
    folds = [np.asarray(m, dtype=np.int64) for m in train_middles]
    for cfg in configs:
        folds = [_check_middles(m, len(frames), cfg.margins) for m in folds]
    if any(len(m) == 0 for m in folds):
        raise ValueError("fit: every training set needs at least one middle frame")
    t0 = time.perf_counter()
    rows, local = _read_rows(folds, [cfg.margins for cfg in configs])
    feats = _features(frames[rows], mean, scale, dev)
    setup_s = time.perf_counter() - t0
    # every model once: its key says all that its training depends on
    unique: dict[tuple, _Model] = {}
    uses: list[list[tuple[int, _Slot, _Model]]] = []
    out: list[list[RNNRetargeter]] = []
    for c, cfg in enumerate(configs):
        uses.append([])
        out.append([RNNRetargeter(cfg) for _ in folds])
        for f, (absolute, mids) in enumerate(zip(folds, local, strict=True)):
            r = out[c][f]
            r.mean, r.scale = mean, scale
            for slot, spec in _model_specs(cfg, w[absolute], mids, r.untrained):
                stack_key = _stack_key(cfg, slot.stage, len(spec.columns), c)
                key = (stack_key, f, slot.blendshape, slot.dozen, spec.seed,
                       tuple(spec.offsets), tuple(spec.columns))  # fmt: skip
                model = unique.setdefault(key, _Model(stack_key, c, spec))
                uses[c].append((f, slot, model))
    return _trained_groups(configs, feats, uses, out, setup_s, progress)


def _trained_groups(
    configs: list[RNNConfig],
    feats: torch.Tensor,
    uses: list[list[tuple[int, _Slot, _Model]]],
    out: list[list[RNNRetargeter]],
    setup_s: float,
    progress: bool | None,
) -> Iterator[tuple[int, list[RNNRetargeter], float]]:
    """:func:`fit_shared`'s training, one group of configurations that share models at a time."""
    for group in _sharing_groups(uses):
        stacks: dict[tuple, list[_Model]] = {}
        for model in dict.fromkeys(m for c in group for _, _, m in uses[c]):
            stacks.setdefault(model.stack_key, []).append(model)
        for stack_key, members in sorted(stacks.items(), key=lambda kv: kv[0][:2]):
            cfg = configs[members[0].config]  # one with the stack's settings
            iterations, batch, label = (
                (cfg.first_iterations, cfg.first_batch, "first stage")
                if stack_key[0] == 0
                else (cfg.second_iterations, cfg.second_batch, "second stage")
            )
            if iterations == 0:
                continue
            specs = [m.spec for m in members]
            t0 = time.perf_counter()
            widths, classes, seeds = ([len(s.columns) for s in specs], [s.n_classes for s in specs],
                                      [s.seed for s in specs])  # fmt: skip
            stack = _new_stack(cfg, widths, classes, seeds).to(feats.device)
            losses = batched.train(
                stack,
                specs,
                feats,
                iterations=iterations,
                batch=batch,
                learning_rate=cfg.learning_rate,
                progress=progress,
                description=f"{label}: {len(specs)} models of {stack_key[1]} inputs",
            )
            share = (time.perf_counter() - t0) / len(members)
            place = {m: i for i, m in enumerate(members)}
            for m in members:
                m.seconds = share
            for c in group:  # each retargeter takes its models from the stack
                for f, r in enumerate(out[c]):
                    held = [(slot, place[m]) for g, slot, m in uses[c] if g == f and m in place]
                    if held:
                        r.stacks.append(stack.subset([i for _, i in held]))
                        r.slots.append([slot for slot, _ in held])
                        r.losses.append(losses[:, [i for _, i in held]])
        for c in group:
            trained, out[c] = out[c], []  # held by the caller only
            yield c, trained, setup_s + sum(m.seconds for _, _, m in uses[c])


def _sharing_groups(uses: list[list[tuple[int, _Slot, _Model]]]) -> list[list[int]]:
    """The configurations that share a model, directly or through others, in groups."""
    parent = list(range(len(uses)))

    def root(c: int) -> int:
        while parent[c] != c:
            c = parent[c]
        return c

    first: dict[_Model, int] = {}
    for c, used in enumerate(uses):
        for _, _, m in used:
            a, b = root(c), root(first.setdefault(m, c))
            parent[max(a, b)] = min(a, b)
    groups: dict[int, list[int]] = {}
    for c in range(len(uses)):
        groups.setdefault(root(c), []).append(c)
    return list(groups.values())


@dataclass(eq=False)
class _Model:
    """One model to train for :func:`fit_shared`, and its share of its stack's time."""

    stack_key: tuple
    config: int  # the first configuration that holds it
    spec: batched.ModelSpec
    seconds: float = 0.0


def _stack_key(cfg: RNNConfig, stage: int, width: int, config_index: int) -> tuple:
    """What models must share to train in one stack (with dropout: their configuration too)."""
    first = stage == 0
    iterations = cfg.first_iterations if first else cfg.second_iterations
    batch = cfg.first_batch if first else cfg.second_batch
    own = (config_index,) if cfg.dropout else ()
    return (stage, width, cfg.scheme, cfg.direction == "bidirectional", cfg.steps, cfg.hidden,
            cfg.layers, cfg.dropout, iterations, batch, cfg.learning_rate, *own)  # fmt: skip


def _model_specs(
    cfg: RNNConfig, w: np.ndarray, mids: np.ndarray, untrained: list[tuple[str, int]]
) -> list[tuple[_Slot, batched.ModelSpec]]:
    """The models of one retargeter of ``cfg`` on targets ``w`` at ``mids``.

    Dozens without an example get no model and are added to ``untrained``.
    """
    sizes = n_second(cfg.scheme)
    models = []
    for b in [BLENDSHAPES.index(b) for b in cfg.blendshapes]:
        first, second = split_weights(w[:, b], cfg.scheme)
        cols = input_features(BLENDSHAPES[b], cfg.inputs)
        for s, side in enumerate(cfg.sides):
            offs = cfg.offsets(side)
            seed = batched.combined_seed(cfg.seed, b, s, 0, 0)
            spec = batched.ModelSpec(mids, first, n_first(cfg.scheme), offs, cols, seed)
            models.append((_Slot(b, s, 0, 0), spec))
            for d, size in enumerate(sizes):
                if size == 1:  # one value in the dozen (every class of "basic")
                    continue
                sel = first == d
                if not sel.any():
                    if s == 0:
                        untrained.append((BLENDSHAPES[b], d))
                    continue
                seed = batched.combined_seed(cfg.seed, b, s, 1, d)
                spec = batched.ModelSpec(mids[sel], second[sel], size, offs, cols, seed)
                models.append((_Slot(b, s, 1, d), spec))
    return models
