"""The cross-validation runner of section 5.3 and the final model, reading the results store first.

**The runner.** :func:`cross_validate` takes an :class:`~retarget_lib.rnn.RNNConfig`
and returns the cost of each of five folds and their total, the layout of
Tables 7 to 16. The data are fixed by the protocol (:mod:`retarget_lib.protocol`):
the book's session (:func:`~retarget_lib.corpus.book_data`), its test
sequences held out (seed 0), and from the training pool
``windows_per_expression`` windows of each expression of the profile
(:mod:`retarget_lib.profiles`), split into five random folds. Each fold's
models are trained on the other four; the fold's cost is the thesis's cost
(:func:`retarget_lib.cost.cost`) of the predicted weights of its windows'
middle frames. All five folds train together in one stack.
:func:`cross_validate_many` runs a grid of configurations and trains a
model that several of them hold only once (an LSTM's models are the
backward models of the BLSTM with the same settings; runs that differ only
in the first stage hold the same second-stage models); each result is the
one :func:`cross_validate` gives alone.

**The final model.** :func:`final_retargeter` trains one retargeter on all
of those windows, no fold held out, as the thesis trained its best setup
before testing it on the held-out sequences.

**Results are records.** Each result is a record of :mod:`retarget_lib.store`
under a key of what determines it: the configuration at the profile's
sizes, the profile, the seeds and folds, the window, the data's fingerprint
and :data:`RESULTS_VERSION`. The results store in the repository is read
first, then the local cache; only a miss trains, says so in the output
(:class:`~retarget_lib.store.StoreMissWarning`) and writes the record.
Source text is not part of the key: **a change to the code that changes
any result (training, prediction, scoring, the protocol, cleaning or
solving the session) must bump** :data:`RESULTS_VERSION` and re-record the
store (``bash scripts/execute.sh --record``); CI's retrain check
(``scripts/retrain.py``) catches a forgotten bump. Which LSTM kernel ran,
and on which machine, is provenance, not key: the results are the same up
to float32 rounding (``scripts/retrain.sh`` measures how far).

Before training, the runner lets glibc keep freed memory for reuse
(:func:`retarget_lib.rnn.batched.keep_freed_memory`, a process-wide switch
that the library's own training functions leave alone).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from . import cache, corpus, cost, protocol, store, synth
from .corpus import RunData, book_data
from .markers import BLENDSHAPES
from .profiles import (
    ABLATION_SUBSET,
    ENV_PROFILE,
    PROFILES,
    Profile,
    profile,
    thesis_config,
    training_flops,
    window_steps,
)
from .rnn import RNNConfig, RNNRetargeter, fit_shared
from .rnn.batched import keep_freed_memory
from .rnn.quantise import to_integers
from .synth import scanned

__all__ = [
    "ABLATION_SUBSET",
    "ENV_PROFILE",
    "FOLDS",
    "PROFILES",
    "RESULTS_VERSION",
    "CVResult",
    "FinalModel",
    "Profile",
    "RunData",
    "book_data",
    "cross_validate",
    "cross_validate_many",
    "final_retargeter",
    "profile",
    "prune_cache",
    "thesis_config",
    "training_flops",
    "window_steps",
]

FOLDS = 5
RESULTS_VERSION = 2
"""The version of everything between the session's files and a result. Bump it
with any change that changes a result, and re-record the store."""
K = TypeVar("K")


@dataclass(frozen=True)
class CVResult:
    """The result of one cross-validation run.

    When the configuration trains only some blendshapes (``config.blendshapes``),
    the others take their solved weights in the cost, so that the cost
    measures the errors of the trained ones alone (the floor, ``solved``, is
    the same either way).

    Attributes:
        config: the configuration that was trained (at the profile's sizes).
        profile: the profile's name.
        folds: per fold, the cost by region (``cost.COST_REGIONS``).
        solved: per fold, the cost of the solved weights themselves (the floor).
        counts: ``(101,)`` how often each weight 0..100 (hundredths) was
            predicted, over all folds and blendshapes (Table 5 shows 0..9).
        target_counts: the same count for the solved targets of the test windows.
        windows: training windows per expression.
        train_s, predict_s: seconds spent training and predicting (all folds);
            a model that :func:`cross_validate_many` trained for several
            configurations counts in full in each one's ``train_s``.
        first_loss: the first stage's training loss (mean over its models) every
            ``loss_every`` iterations, for judging whether training had converged.
        loss_every: iterations between the entries of ``first_loss``.
        cached: whether this result was read from the results store or the cache.
    """

    config: RNNConfig
    profile: str
    folds: tuple[dict[str, float], ...]
    solved: tuple[dict[str, float], ...]
    counts: tuple[int, ...]
    target_counts: tuple[int, ...]
    windows: int
    train_s: float
    predict_s: float
    first_loss: tuple[float, ...] = ()
    loss_every: int = 1
    cached: bool = False

    @property
    def fold_totals(self) -> np.ndarray:
        """``(5,)``: each fold's total cost (all 53 markers)."""
        return np.array([f["total"] for f in self.folds])

    @property
    def total(self) -> float:
        """The sum over the folds, the thesis's "Total" row."""
        return float(self.fold_totals.sum())

    def column(self) -> list[float]:
        """Folds 1-5 and the total: one column of Tables 7 to 16."""
        return [*self.fold_totals.tolist(), self.total]


def result_key(
    kind: str,
    config: RNNConfig,
    prof: Profile,
    seed: int,
    stratified: bool,
    window: int,
    fingerprint: str,
) -> dict[str, Any]:
    """What determines a result of ``kind`` (a record's key): nothing of the code but its version."""
    return {
        "kind": kind,
        "config": asdict(config),
        "profile": asdict(prof),
        "seed": seed,
        "stratified": stratified,
        "window": window,
        "data": fingerprint,
        "results_version": RESULTS_VERSION,
    }


def describe(config: RNNConfig) -> str:
    """``config`` in one line: the settings that differ from section 5.3.1's, at their sizes."""
    base = asdict(RNNConfig())
    changed = [f"{k}={v}" for k, v in asdict(config).items() if v != base[k]]
    return ", ".join(changed) or "section 5.3.1's setup"


def _prepare(
    config: RNNConfig,
    profile_name: str | None,
    scale: bool,
    window: int | None,
    caller: str,
) -> tuple[Profile, RNNConfig, int]:
    """The profile, the configuration at its sizes, and the frames per window."""
    prof = profile(profile_name)
    cfg = prof.scale(config) if scale else config
    frames_per_window = window_steps(cfg) if window is None else window
    if frames_per_window < 2 * cfg.steps - 1:
        raise ValueError(
            f"{caller}: window={window} frames is too short for {cfg.steps} time steps "
            f"on both sides (at least {2 * cfg.steps - 1})"
        )
    return prof, cfg, frames_per_window


def _shown(prof: Profile, progress: bool | None) -> bool:
    """Progress bars: by default in the ``paper`` profile, whose runs take hours."""
    return prof.name == "paper" if progress is None else progress


def _training_windows(
    book: RunData, prof: Profile, frames_per_window: int, seed: int
) -> protocol.Windows:
    """The profile's training windows: drawn from the pool left by the test sequences (seed 0)."""
    split = protocol.split(book.corpus, seed=0)
    return protocol.rnn_windows(
        book.corpus,
        split,
        prof.windows_per_expression,
        steps=frames_per_window,
        seed=seed,
        at_most=prof.windows_at_most,
    )


def cross_validate(
    config: RNNConfig,
    *,
    profile_name: str | None = None,
    scale: bool = True,
    seed: int = 0,
    stratified: bool = False,
    use_cache: bool = True,
    run_data: RunData | None = None,
    device: str | None = None,
    progress: bool | None = None,
    window: int | None = None,
) -> CVResult:
    """Five-fold cross-validation of ``config`` on the book's session (see the module docstring).

    Args:
        config: the experiment at the thesis's sizes (see :func:`thesis_config`).
        profile_name: ``"book"`` or ``"paper"``; default from ``RETARGET_PROFILE``.
        scale: scale ``config`` to the profile (off: run ``config`` as given).
        seed: seeds the windows and the folds (the models have ``config.seed``).
        stratified: stratified folds instead of the thesis's random ones.
        use_cache: read the results store and the cache, and write a record
            of what was trained (off: train, keep nothing).
        run_data: the corpus to use (default: :func:`book_data`).
        device: ``"cpu"`` (default) or ``"cuda"``.
        progress: progress bars (default: in the ``paper`` profile, whose runs
            take hours; ``book`` runs take seconds and stay quiet).
        window: frames per training window (default :func:`window_steps`);
            a longer window draws other windows, which lets runs with
            different time steps share one training set.
    """
    return cross_validate_many(
        {0: config},
        profile_name=profile_name,
        scale=scale,
        seed=seed,
        stratified=stratified,
        use_cache=use_cache,
        run_data=run_data,
        device=device,
        progress=progress,
        window=window,
    )[0]


def cross_validate_many(
    configs: Mapping[K, RNNConfig],
    *,
    profile_name: str | None = None,
    scale: bool = True,
    seed: int = 0,
    stratified: bool = False,
    use_cache: bool = True,
    run_data: RunData | None = None,
    device: str | None = None,
    progress: bool | None = None,
    window: int | None = None,
) -> dict[K, CVResult]:
    """:func:`cross_validate` of each configuration of ``configs``, by the same keys.

    The arguments after ``configs`` are :func:`cross_validate`'s, for all of
    them. The configurations that are in neither the store nor the cache
    and draw the same windows are trained together
    (:func:`retarget_lib.rnn.model.fit_shared`), so that a model two of
    them hold (an LSTM's is the backward model of the BLSTM with the same
    settings) is trained once. Each result is the one :func:`cross_validate`
    gives for its configuration alone, and is recorded as such; its
    ``train_s`` counts a shared model in full.
    """
    prof, book = profile(profile_name), run_data or book_data()
    results: dict[K, CVResult] = {}
    todo: dict[int, list[tuple[K, RNNConfig, dict[str, Any]]]] = {}
    for name, config in configs.items():
        _, cfg, frames_per_window = _prepare(config, profile_name, scale, window, "cross_validate")
        key = result_key(
            "cross-validation", cfg, prof, seed, stratified, frames_per_window, book.fingerprint
        )
        found = store.find("cross-validation", key) if use_cache else None
        if found is not None:
            try:
                results[name] = _from_record(found[0], found[1], cfg)
                continue
            except store.RecordError as err:
                store.warn_unusable(err)
        todo.setdefault(frames_per_window, []).append((name, cfg, key))
    for frames_per_window, group in todo.items():
        keep_freed_memory()
        windows = _training_windows(book, prof, frames_per_window, seed)
        parts = protocol.folds(windows.expression, FOLDS, seed=seed, stratified=stratified)
        trained = fit_shared(
            [cfg for _, cfg, _ in group],
            book.corpus.frames,
            book.corpus.weights,
            [np.delete(windows.middle, p) for p in parts],
            device=device,
            progress=_shown(prof, progress),
        )
        for c, models, train_s in trained:  # scored as soon as its models are trained
            name, cfg, key = group[c]
            result = _scored(cfg, prof, book, models, windows.middle, parts, train_s, device)
            if use_cache:
                record = asdict(result)
                for dropped in ("config", "cached"):  # the key holds the configuration
                    record.pop(dropped)
                path = store.put("cross-validation", key, record, train_s + result.predict_s)
                store.missed(f"cross-validation of {describe(cfg)}", train_s, path)
            results[name] = result
    return {name: results[name] for name in configs}


def _scored(
    cfg: RNNConfig,
    prof: Profile,
    book: RunData,
    models: list[RNNRetargeter],
    middles: np.ndarray,
    parts: list[np.ndarray] | tuple[np.ndarray, ...],
    train_s: float,
    device: str | None,
) -> CVResult:
    """The result of trained folds ``models``: each scored on its part of the windows ``middles``."""
    t0 = time.perf_counter()
    corpus = book.corpus
    folds, solved = [], []
    counts = np.zeros(101, dtype=np.int64)
    target_counts = np.zeros(101, dtype=np.int64)
    chosen = [BLENDSHAPES.index(b) for b in cfg.blendshapes]
    others = [i for i in range(len(BLENDSHAPES)) if i not in chosen]
    for model, part in zip(models, parts, strict=True):
        test = middles[part]
        predicted = model.predict_windows(corpus.frames, test, device=device)
        predicted[:, others] = corpus.weights[test][:, others]  # see CVResult
        folds.append(cost.cost(predicted, corpus.frames[test], book.rig))
        solved.append(cost.cost(corpus.weights[test], corpus.frames[test], book.rig))
        counts += np.bincount(to_integers(predicted[:, chosen]).ravel(), minlength=101)
        target_counts += np.bincount(
            to_integers(corpus.weights[test][:, chosen]).ravel(), minlength=101
        )
    every = max(1, cfg.first_iterations // 100)
    first = [c for r in models for c, x in zip(r.losses, r.slots, strict=True) if x[0].stage == 0]
    mean_loss = np.concatenate(first, axis=1).mean(axis=1)  # over every fold's first-stage models
    return CVResult(
        config=cfg,
        profile=prof.name,
        folds=tuple(folds),
        solved=tuple(solved),
        counts=tuple(int(c) for c in counts),
        target_counts=tuple(int(c) for c in target_counts),
        windows=prof.windows_per_expression,
        train_s=train_s,
        predict_s=time.perf_counter() - t0,
        first_loss=tuple(float(v) for v in mean_loss[::every]),
        loss_every=every,
    )


def _from_record(record: dict[str, Any], path: Path, config: RNNConfig) -> CVResult:
    """The :class:`CVResult` of a cross-validation record; :class:`~retarget_lib.store.RecordError` names a bad field."""
    r = {
        name: store.field(record, f"result.{name}", kind, path)
        for name, kind in (
            ("profile", str), ("folds", list), ("solved", list), ("counts", list),
            ("target_counts", list), ("windows", int), ("train_s", (int, float)),
            ("predict_s", (int, float)), ("first_loss", list), ("loss_every", int),
        )
    }  # fmt: skip
    for name in ("folds", "solved"):
        for i, fold in enumerate(r[name]):
            if not isinstance(fold, dict) or set(fold) != set(cost.COST_REGIONS):
                raise store.RecordError(
                    f"{path}: field 'result.{name}' entry {i} should map {cost.COST_REGIONS} to costs"
                )
            if not all(isinstance(v, (int, float)) and np.isfinite(v) for v in fold.values()):
                raise store.RecordError(f"{path}: field 'result.{name}' entry {i} is not finite")
    if len(r["folds"]) != FOLDS or len(r["counts"]) != 101:
        raise store.RecordError(
            f"{path}: field 'result.folds' or 'result.counts' has the wrong length"
        )
    return CVResult(
        config=config,
        profile=r["profile"],
        folds=tuple(r["folds"]),
        solved=tuple(r["solved"]),
        counts=tuple(r["counts"]),
        target_counts=tuple(r["target_counts"]),
        windows=r["windows"],
        train_s=r["train_s"],
        predict_s=r["predict_s"],
        first_loss=tuple(r["first_loss"]),
        loss_every=r["loss_every"],
        cached=True,
    )


PROBE_EVERY = 120
"""A network record keeps its first-stage probabilities at every this many frames of each test
sequence (once a second at 120 fps), for the chapters that show how a class is chosen."""


@dataclass(frozen=True, eq=False)
class FinalModel:
    """A retargeter trained on all of a profile's training windows, no fold held out.

    What the chapters show of it comes from its record: its raw predictions
    on the held-out test sequences (``protocol.split(corpus, seed=0)``),
    its first-stage probabilities at every :data:`PROBE_EVERY` frames of
    them, and its size. The network itself (:attr:`retargeter`) is read from
    the local cache, or trained again where it is not there: its weights
    (57 MB for the book's final setup) are too large for the results store.

    Attributes:
        config: its configuration (at the profile's sizes).
        profile: the profile's name.
        windows: training windows per expression.
        train_s: seconds its training took (when it was trained, also if read from a record).
        predict_s: seconds it took to predict the test sequences, then.
        test_cost: the cost (all 53 markers) of its raw predictions on the test
            sequences (the frames it answers): what the retrain check compares.
        models: ``(inputs, classes)`` of each of its trained models.
        untrained: how many of its dozens had no training example (no model).
        weights_bytes: the size of its saved weights.
        outputs: per test sequence, its raw predictions ``(T, 14)`` (NaN at the margins).
        probes: per test sequence, side and blendshape (``"happy backward smile"``),
            the first-stage probabilities ``(P, classes)`` at frames 0, 120, 240, ...
        cached: whether it was read from the results store or the cache.
    """

    config: RNNConfig
    profile: str
    windows: int
    train_s: float
    predict_s: float
    test_cost: float
    models: tuple[tuple[int, int], ...]
    untrained: int
    weights_bytes: int
    outputs: dict[str, np.ndarray]
    probes: dict[str, np.ndarray]
    cached: bool
    _book: RunData
    _network: Callable[[], RNNRetargeter]

    @cached_property
    def retargeter(self) -> RNNRetargeter:
        """The trained network: from the local cache, or trained again (with a note) where it is not."""
        return self._network()

    @cached_property
    def _tests(self) -> dict[str, str]:
        corpus = self._book.corpus
        return {
            cache.digest(corpus.frames[t.index]): e
            for e, t in protocol.split(corpus, seed=0).tests.items()
        }

    def predict(self, frames: np.ndarray) -> np.ndarray:
        """Raw weights ``(T, 14)`` for ``frames``: the recorded ones for a test sequence, else the network's."""
        frames = np.asarray(frames, dtype=np.float64)
        expression = self._tests.get(cache.digest(frames))
        if expression is not None:
            return self.outputs[expression].copy()
        return self.retargeter.predict(frames)

    def first_stage_probabilities(
        self, expression: str, frame: int, blendshape: str
    ) -> dict[str, np.ndarray]:
        """Each side's first-stage probabilities ``(classes,)`` at ``frame`` of a test sequence.

        ``frame`` must be a multiple of :data:`PROBE_EVERY` (the record keeps those).
        """
        if frame % PROBE_EVERY:
            raise ValueError(f"frame {frame}: the record keeps every {PROBE_EVERY}th frame only")
        return {
            side: self.probes[f"{expression} {side} {blendshape}"][frame // PROBE_EVERY]
            for side in self.config.sides
        }


def _outputs(
    model: RNNRetargeter, book: RunData, device: str | None
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], float]:
    """A network's raw predictions on the test sequences, its probes, and the seconds predicting took."""
    corpus, outputs, probes = book.corpus, {}, {}
    tests = {e: corpus.frames[t.index] for e, t in protocol.split(corpus, seed=0).tests.items()}
    t0 = time.perf_counter()
    for e, frames in tests.items():
        outputs[e] = model.predict(frames, device=device)
    predict_s = time.perf_counter() - t0
    for e, frames in tests.items():
        probe = np.arange(0, len(frames), PROBE_EVERY)
        before, after = model.config.margins
        probe = probe[(probe >= before) & (probe < len(frames) - after)]
        for b in model.config.blendshapes:
            for side, p in model.first_stage_probabilities(frames, probe, b).items():
                full = np.full((len(frames) // PROBE_EVERY + 1, p.shape[1]), np.nan)
                full[probe // PROBE_EVERY] = p
                probes[f"{e} {side} {b}"] = full
    return outputs, probes, predict_s


def test_cost(outputs: Mapping[str, np.ndarray], book: RunData) -> float:
    """The total cost of raw predictions ``outputs`` on the test sequences (on the frames answered)."""
    corpus, total = book.corpus, 0.0
    for e, t in protocol.split(corpus, seed=0).tests.items():
        predicted, frames = outputs[e], corpus.frames[t.index]
        answered = ~np.isnan(predicted).any(axis=1)
        total += cost.cost(predicted[answered], frames[answered], book.rig)["total"]
    return total


def final_retargeter(
    config: RNNConfig,
    *,
    profile_name: str | None = None,
    scale: bool = True,
    seed: int = 0,
    use_cache: bool = True,
    run_data: RunData | None = None,
    device: str | None = None,
    progress: bool | None = None,
    window: int | None = None,
) -> FinalModel:
    """Train ``config`` on every training window of the profile, as the thesis trained its final RNN.

    The windows are those :func:`cross_validate` splits into folds (same
    ``seed``, same held-out test sequences); here all of them train one
    retargeter, for use on the test sequences. The result is a record of
    kind ``network`` (with its outputs and probes as arrays), read from the
    store or the cache like a cross-validation result; the network's weights
    go to the local cache (``networks/<id>.npz``,
    :meth:`~retarget_lib.rnn.RNNRetargeter.save`). The arguments are those
    of :func:`cross_validate`.
    """
    prof, cfg, frames_per_window = _prepare(config, profile_name, scale, window, "final_retargeter")
    book = run_data or book_data()
    key = result_key("network", cfg, prof, seed, False, frames_per_window, book.fingerprint)
    weights = cache.cache_dir("networks") / f"{store.record_id('network', key)}.npz"

    def train() -> tuple[RNNRetargeter, float]:
        keep_freed_memory()
        windows = _training_windows(book, prof, frames_per_window, seed)
        t0 = time.perf_counter()
        model = RNNRetargeter(cfg).fit(
            book.corpus.frames, book.corpus.weights, windows.middle, device=device,
            progress=_shown(prof, progress),
        )  # fmt: skip
        train_s = time.perf_counter() - t0
        if use_cache:
            with cache.written_atomically(weights) as tmp:
                model.save(tmp)
        return model, train_s

    def network() -> RNNRetargeter:
        if use_cache and weights.is_file():
            try:
                cache.touch(weights)
                return RNNRetargeter.load(weights, device=device)
            except ValueError as err:
                store.warn_unusable(err)
        model, train_s = train()
        if use_cache:
            store.missed(f"the weights of the network of {describe(cfg)}", train_s, weights)
        return model

    found = store.find("network", key) if use_cache else None
    if found is not None:
        try:
            return _final_from_record(*found, cfg, book, network)
        except store.RecordError as err:
            store.warn_unusable(err)
    t0 = time.perf_counter()
    model, train_s = train()
    outputs, probes, predict_s = _outputs(model, book, device)
    models = tuple(
        (int(d), int(c)) for s in model.stacks for d, c in zip(s.in_dims, s.n_classes, strict=True)
    )
    total = test_cost(outputs, book)
    size = weights.stat().st_size if use_cache else 0
    result = {
        "profile": prof.name,
        "windows": prof.windows_per_expression,
        "train_s": train_s,
        "predict_s": predict_s,
        "test_cost": total,
        "models": [list(m) for m in models],
        "untrained": len(model.untrained),
        "weights_bytes": size,
    }
    arrays = {f"output {e}": w for e, w in outputs.items()} | {
        f"probe {k}": p for k, p in probes.items()
    }
    if use_cache:
        path = store.put("network", key, result, time.perf_counter() - t0, arrays=arrays)
        store.missed(f"network of {describe(cfg)}", train_s, path)
    return FinalModel(
        cfg, prof.name, prof.windows_per_expression, train_s, predict_s, total, models,
        len(model.untrained), size, outputs, probes, False, book, lambda: model,
    )  # fmt: skip


def _final_from_record(
    record: dict[str, Any],
    path: Path,
    cfg: RNNConfig,
    book: RunData,
    network: Callable[[], RNNRetargeter],
) -> FinalModel:
    """The :class:`FinalModel` of a network record and its arrays; RecordError names a bad field."""
    arrays = store.read_arrays(path)
    outputs = {k.split(" ", 1)[1]: v for k, v in arrays.items() if k.startswith("output ")}
    probes = {k.split(" ", 1)[1]: v for k, v in arrays.items() if k.startswith("probe ")}
    tests = protocol.split(book.corpus, seed=0).tests
    for e, t in tests.items():
        if e not in outputs or outputs[e].shape != (len(t.index), len(BLENDSHAPES)):
            raise store.RecordError(
                f"{store.arrays_path(path)}: array 'output {e}' is missing or of the wrong shape"
            )
    models = store.field(record, "result.models", list, path)
    return FinalModel(
        cfg,
        store.field(record, "result.profile", str, path),
        store.field(record, "result.windows", int, path),
        store.field(record, "result.train_s", (int, float), path),
        store.field(record, "result.predict_s", (int, float), path),
        store.field(record, "result.test_cost", (int, float), path),
        tuple((int(d), int(c)) for d, c in models),
        store.field(record, "result.untrained", int, path),
        store.field(record, "result.weights_bytes", int, path),
        outputs,
        probes,
        True,
        book,
        network,
    )


def _current_record(path: Path) -> bool:
    """Whether this code reads the record at ``path`` (its results version is this one)."""
    try:
        return store.read_record(path)["key"].get("results_version") == RESULTS_VERSION
    except store.RecordError:
        return False


def prune_cache(*, keep_days: float = 14.0, dry_run: bool = False) -> dict[Path, int]:
    """Delete local-cache entries that this code never reads and nobody used for ``keep_days``.

    Records of another :data:`RESULTS_VERSION` (and their networks), corpora
    and synthetic sessions built by other code, and LSTM kernels built for
    another source, compiler or CPU; unreadable records and interrupted
    writes go at once (:func:`retarget_lib.store.prune`). The results store
    in the repository is never touched. Returns each deleted path's bytes.
    """
    from .rnn import kernel

    def network(path: Path) -> bool:  # weights: kept while this code reads their record
        places = [cache.cache_dir(), store.results_dir()]
        return any(p and _current_record(p / "records" / f"{path.stem}.json") for p in places)

    current = {
        "records": _current_record,
        "networks": network,
        "corpus": corpus.current_name,
        "synth": lambda path: (
            path.name == synth.session_name() or path.name.startswith(scanned.name_prefix())
        ),
        "kernels": kernel.current,
    }
    return store.prune(current, keep_days=keep_days, dry_run=dry_run)
