"""Profiles, the cross-validation runner of section 5.3, and its on-disk cache.

**Profiles.** Chapters describe every experiment at the thesis's own sizes
(:func:`thesis_config`) and run it at the sizes of a profile, chosen with the
environment variable ``RETARGET_PROFILE``:

* ``book`` (the default) scales hidden units, iterations, batch sizes and the
  number of training windows down so that an ablation chapter executes in
  about two minutes on a 2-core CPU;
* ``paper`` runs the thesis's sizes unchanged (20 000 windows per expression,
  400 to 800 hidden units, 10 000 to 100 000 iterations): hours to days on a
  CPU, meant for a GPU (``device="cuda"``). An expression with fewer
  distinct windows in its pool gives all it has, with a warning
  (:attr:`Profile.windows_at_most`).

The ablations of sections 5.3.4 to 5.3.8 run grids of up to 20 BLSTM
configurations; in the ``book`` profile they train four of the 14
blendshapes (:data:`ABLATION_SUBSET`, one per kind of input) and score the
others at their solved weights. Each trained model is the same as in a run
of all 14 (its seed depends on its own blendshape only), so this measures
the same networks at about a third of the cost.

**The runner.** :func:`cross_validate` takes an :class:`~retarget_lib.rnn.RNNConfig`
and returns the cost of each of five folds and their total, the layout of
Tables 7 to 16. The data are fixed by the protocol (:mod:`retarget_lib.protocol`):
the book's session, its test sequences held out (seed 0), and from the
training pool ``windows_per_expression`` windows of each expression, split
into five random folds. Each fold's models are trained on the other four;
the fold's cost is the thesis's cost (:func:`retarget_lib.cost.cost`) of
the predicted weights of its windows' middle frames. All five folds train
together in one stack. :func:`cross_validate_many` runs a grid of
configurations and trains a model that several of them hold only once (an
LSTM's models are the backward models of the BLSTM with the same settings;
runs that differ only in the first stage hold the same second-stage
models); each result is the one :func:`cross_validate` gives alone.

**The final model.** :func:`final_retargeter` trains one retargeter on all
of those windows, no fold held out, as the thesis trained its best setup
before testing it on the held-out sequences; it is cached like a result.

**The cache.** A result is stored as JSON under a key made of the
configuration, the profile's sizes, the seeds, a fingerprint of the data
(the cleaned frames, the targets and the labels) and a fingerprint of the
source code the result depends on (:data:`RUNNER_SOURCES`) and which LSTM kernel ran
(:func:`retarget_lib.rnn.kernel.name`), in ``RETARGET_CACHE`` (default
``~/.cache/retarget_lib/experiments``). Chapters that run the same
configuration share the result; a change of configuration, data or code
gives a new key, so a stale result is never read. Each record also notes
the code fingerprint it was computed with, so that :func:`prune_cache`
(``python scripts/prune_cache.py``) can delete what the current code will
never read again.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
import zipfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from functools import cache
from pathlib import Path
from typing import TypeVar

import numpy as np

from . import cost, data, protocol
from .markers import BLENDSHAPES, input_features
from .rig import Rig
from .rnn import RNNConfig, RNNRetargeter, fit_shared, kernel
from .rnn.batched import window_flops
from .rnn.quantise import to_integers

ENV_PROFILE = "RETARGET_PROFILE"
ENV_CACHE = "RETARGET_CACHE"
FOLDS = 5
_RESULT_FORMAT = 1
K = TypeVar("K")


@dataclass(frozen=True)
class Profile:
    """How far a profile scales the thesis's sizes down (1 everywhere for ``paper``).

    Attributes:
        name: ``"book"`` or ``"paper"``.
        windows_per_expression: RNN training windows per expression (20 000 in the thesis).
        hidden: factor on hidden units.
        first_iterations, second_iterations: factors on each stage's iterations.
        batch: factor on both batch sizes.
        ablation_blendshapes: the blendshapes that the ablations of sections
            5.3.4 to 5.3.8 train (their grids are too large to train all 14
            in a chapter's time budget; ``paper`` trains all of them).
        windows_at_most: take every window of an expression whose pool
            holds fewer than ``windows_per_expression`` (with a warning that
            names it) instead of stopping with an error. ``paper`` needs it
            on the synthetic session, which is shorter than the thesis's
            IEMOCAP session: its pools of 11-frame angry and neutral
            windows hold 19 479 and 19 707, not 20 000.
    """

    name: str
    windows_per_expression: int
    hidden: float
    first_iterations: float
    second_iterations: float
    batch: float
    ablation_blendshapes: tuple[str, ...] = BLENDSHAPES
    windows_at_most: bool = False

    def scale(self, config: RNNConfig) -> RNNConfig:
        """``config`` (at the thesis's sizes) at this profile's sizes; rounded, at least 1."""

        def times(value: int, factor: float) -> int:
            return max(1, round(value * factor))

        return replace(
            config,
            hidden=times(config.hidden, self.hidden),
            first_iterations=times(config.first_iterations, self.first_iterations),
            second_iterations=times(config.second_iterations, self.second_iterations),
            first_batch=times(config.first_batch, self.batch),
            second_batch=times(config.second_batch, self.batch),
        )


ABLATION_SUBSET = ("smile", "mouth_open", "left_eye_closed", "left_brow_up")
"""Four blendshapes, one for each kind of input of Table 2: a whole-face
expression (all 53 markers), the mouth, the eyes and the brows."""

PROFILES: dict[str, Profile] = {
    "book": Profile("book", 1_000, hidden=0.08, first_iterations=0.03, second_iterations=0.04, batch=0.5,
                    ablation_blendshapes=ABLATION_SUBSET),
    "paper": Profile("paper", 20_000, hidden=1.0, first_iterations=1.0, second_iterations=1.0, batch=1.0,
                     windows_at_most=True),
}  # fmt: skip
"""The two profiles. ``book``: 400 hidden units become 32, 10 000 iterations 300, batch 200 100."""


def profile(name: str | None = None) -> Profile:
    """The profile called ``name``, or the one ``RETARGET_PROFILE`` names (default ``book``)."""
    chosen = name or os.environ.get(ENV_PROFILE) or "book"
    if chosen not in PROFILES:
        raise ValueError(
            f"unknown profile {chosen!r} (from {ENV_PROFILE} or the argument); "
            f"expected one of {sorted(PROFILES)}"
        )
    return PROFILES[chosen]


def thesis_config(**changes: object) -> RNNConfig:
    """Section 5.3.1's setup at the thesis's sizes (ceil, LSTM, 2 time steps, 400 units ...), changed."""
    return replace(RNNConfig(), **changes)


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
        cached: whether this result was read from the cache.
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


@dataclass(frozen=True, eq=False)
class RunData:
    """What the runner trains and scores on: a corpus, its rig, and a fingerprint of both."""

    corpus: protocol.Corpus
    rig: Rig
    fingerprint: str

    @classmethod
    def of(cls, corpus: protocol.Corpus, rig: Rig) -> RunData:
        """Wrap a corpus and rig, fingerprinting the frames, targets, labels, dialogs and rig."""
        digest = hashlib.sha256()
        for arr in (
            corpus.frames,
            corpus.weights,
            corpus.labels.astype("U10"),
            corpus.dialog,
            rig.neutral,
            rig.deltas,
        ):
            digest.update(np.ascontiguousarray(arr).tobytes())
        return cls(corpus, rig, digest.hexdigest()[:16])


DATA_SOURCES = ("data.py", "iemocap.py", "clean.py", "solve.py", "rig.py", "protocol.py", "markers.py", "synth.py", "experiments.py")  # fmt: skip
"""The sources that read, clean and solve the book's session: the key of its stored corpus."""


@cache
def book_data() -> RunData:
    """The book's session (``retarget_lib.data``), cleaned and solved: once per process, kept on disk.

    Reading, cleaning and solving the session takes about 9 s here, which
    every chapter would pay again; the result is stored in the cache folder
    as ``corpus-<code>-<files>.npz``, under a fingerprint of
    :data:`DATA_SOURCES` and one of the session's files (their names, sizes
    and modification times), so that editing either builds it anew.
    """
    root = data.session_root()
    path = cache_dir() / f"corpus-{_fingerprint(DATA_SOURCES)}-{_files_key(root)}.npz"
    stored = _read_run_data(path)
    if stored is not None:
        return stored
    session = data.book_session()
    rig = data.book_rig(session)
    run = RunData.of(protocol.Corpus.from_session(session, rig), rig)
    _write_run_data(path, run)
    return run


def _files_key(root: Path) -> str:
    """A hash of the names, sizes and modification times of every file under ``root``."""
    digest = hashlib.sha256(str(root.resolve()).encode())
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        stat = path.stat()
        digest.update(
            f"{path.relative_to(root).as_posix()}:{stat.st_size}:{stat.st_mtime_ns}".encode()
        )
    return digest.hexdigest()[:16]


def _write_run_data(path: Path, run: RunData) -> None:
    """Store ``run`` as an ``.npz``."""
    c = run.corpus
    with _written_atomically(path) as tmp, tmp.open("wb") as f:
        np.savez(
            f, frames=c.frames, weights=c.weights, labels=c.labels.astype(str), dialog=c.dialog,
            names=np.array(c.names, dtype=str), fps=c.fps, neutral=run.rig.neutral,
            deltas=run.rig.deltas, rig_names=np.array(run.rig.names, dtype=str),
            fingerprint=run.fingerprint,
        )  # fmt: skip


def _read_run_data(path: Path) -> RunData | None:
    """The :class:`RunData` stored at ``path``; None when there is none or it cannot be read."""
    try:
        with np.load(path, allow_pickle=False) as z:
            corpus = protocol.Corpus(
                frames=z["frames"], weights=z["weights"], labels=z["labels"],
                dialog=z["dialog"], names=tuple(z["names"].tolist()), fps=float(z["fps"]),
            )  # fmt: skip
            rig = Rig(z["neutral"], z["deltas"], tuple(z["rig_names"].tolist()))
            return RunData(corpus, rig, str(z["fingerprint"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):  # none, or unreadable
        return None


RUNNER_SOURCES = ("experiments.py", "protocol.py", "cost.py", "rig.py", "markers.py", "rnn")
"""The sources a result depends on once its data are fixed (the data have their own fingerprint):
Python and C files. Whether the LSTM steps ran compiled or as torch operations
(:func:`retarget_lib.rnn.kernel.name`), which rounds differently, is part of the key too.

Reading, cleaning and solving the session are covered by the data
fingerprint (:class:`RunData`); the book's tables, plots, renderer and the
RBFN do not touch an RNN result, so editing them keeps the cache.
"""


@cache
def code_fingerprint() -> str:
    """A hash of :data:`RUNNER_SOURCES`: a change to any of them gives new cache keys."""
    return _fingerprint(RUNNER_SOURCES)


@cache
def _fingerprint(names: tuple[str, ...]) -> str:
    """A hash of the package's sources ``names`` (files, or folders of Python and C files)."""
    digest = hashlib.sha256()
    root = Path(__file__).parent
    for name in names:
        source = root / name
        files = (
            [p for p in source.rglob("*") if p.suffix in (".py", ".c")]
            if source.is_dir()
            else [source]
        )
        for path in sorted(files):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def training_flops(config: RNNConfig) -> float:
    """Floating-point operations to train one retargeter of ``config`` (forward and backward).

    Counts the LSTM's matrix products (3 times the forward products, for the
    backward pass) of every first-stage model and of ten second-stage models
    per blendshape and side (the thesis's count for the split schemes). With
    the thesis's best setup this gives about 4e16, the figure quoted for its
    19 h 38 min of training.
    """
    h = config.hidden
    sides = len(config.sides)
    bidirectional = config.direction == "bidirectional"

    def stage(iterations: int, batch: int) -> float:
        total = 0.0
        for b in config.blendshapes:
            d = len(input_features(b, config.inputs))
            window = window_flops(d, h, config.layers, config.steps, bidirectional=bidirectional)
            total += 3 * window * batch * iterations * sides
        return total

    first = stage(config.first_iterations, config.first_batch)
    second = (
        0.0
        if config.scheme == "basic"
        else 10 * stage(config.second_iterations, config.second_batch)
    )
    return first + second


def window_steps(config: RNNConfig) -> int:
    """Frames per training window: 11 as in the thesis, longer when the time steps need it."""
    return max(11, 2 * config.steps - 1)


def cache_dir() -> Path:
    """Where results are kept (``RETARGET_CACHE`` or ``~/.cache/retarget_lib/experiments``)."""
    given = os.environ.get(ENV_CACHE)
    return (
        Path(given).expanduser()
        if given
        else Path.home() / ".cache" / "retarget_lib" / "experiments"
    )


def _key(
    config: RNNConfig,
    prof: Profile,
    seed: int,
    stratified: bool,
    window: int,
    fingerprint: str,
    kind: str = "cross-validation",
) -> str:
    blob = json.dumps(
        {
            "format": _RESULT_FORMAT,
            "kind": kind,
            "config": asdict(config),
            "profile": asdict(prof),
            "seed": seed,
            "stratified": stratified,
            "window": window,
            "data": fingerprint,
            "code": code_fingerprint(),
            "kernel": kernel.name(),
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _prepare(
    config: RNNConfig,
    profile_name: str | None,
    scale: bool,
    window: int | None,
    progress: bool | None,
    run_data: RunData | None,
    caller: str,
) -> tuple[Profile, RNNConfig, int, bool, RunData]:
    """The profile, the configuration at its sizes, the frames per window, progress and data."""
    prof = profile(profile_name)
    cfg = prof.scale(config) if scale else config
    frames_per_window = window_steps(cfg) if window is None else window
    if frames_per_window < 2 * cfg.steps - 1:
        raise ValueError(
            f"{caller}: window={window} frames is too short for {cfg.steps} time steps "
            f"on both sides (at least {2 * cfg.steps - 1})"
        )
    shown = prof.name == "paper" if progress is None else progress
    return prof, cfg, frames_per_window, shown, run_data or book_data()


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
        use_cache: read and write the result cache.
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
    them. The configurations that are not in the cache and draw the same
    windows are trained together (:func:`retarget_lib.rnn.model.fit_shared`),
    so that a model two of them hold (an LSTM's is the backward model of the
    BLSTM with the same settings) is trained once. Each result is the one
    :func:`cross_validate` gives for its configuration alone, and is cached
    as such; its ``train_s`` counts a shared model in full.
    """
    prof, book = profile(profile_name), run_data or book_data()
    results: dict[K, CVResult] = {}
    todo: dict[int, list[tuple[K, RNNConfig, Path]]] = {}
    for name, config in configs.items():
        _, cfg, frames_per_window, shown, _ = _prepare(
            config, profile_name, scale, window, progress, book, "cross_validate"
        )
        key = _key(cfg, prof, seed, stratified, frames_per_window, book.fingerprint)
        path = cache_dir() / f"{key}.json"
        if use_cache and path.is_file():
            results[name] = _from_json(json.loads(path.read_text()), cfg)
        else:
            todo.setdefault(frames_per_window, []).append((name, cfg, path))
    for frames_per_window, group in todo.items():
        windows = _training_windows(book, prof, frames_per_window, seed)
        parts = protocol.folds(windows.expression, FOLDS, seed=seed, stratified=stratified)
        trained = fit_shared(
            [cfg for _, cfg, _ in group],
            book.corpus.frames,
            book.corpus.weights,
            [np.delete(windows.middle, p) for p in parts],
            device=device,
            progress=shown,
        )
        for c, models, train_s in trained:  # scored as soon as its models are trained
            name, cfg, path = group[c]
            result = _scored(cfg, prof, book, models, windows.middle, parts, train_s, device)
            if use_cache:
                _write_json(path, result)
            results[name] = result
    return {name: results[name] for name in configs}


def _scored(
    cfg: RNNConfig,
    prof: Profile,
    book: RunData,
    models: list[RNNRetargeter],
    middles: np.ndarray,
    parts: list[np.ndarray],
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


def _write_json(path: Path, result: CVResult) -> None:
    record = asdict(result)  # the configuration becomes a dict too
    record.pop("cached")
    _atomic_json(path, record)


def _atomic_json(path: Path, record: dict) -> None:
    """Write ``record`` with the code fingerprint added."""
    with _written_atomically(path) as tmp:
        tmp.write_text(json.dumps({**record, "code": code_fingerprint()}))


@contextmanager
def _written_atomically(path: Path) -> Iterator[Path]:
    """A temporary file beside ``path`` for the block to write; then renamed onto ``path``.

    The rename is atomic, so a reader never sees half a file; a run killed
    mid-write leaves only a ``.tmp`` file, which :func:`prune_cache` removes.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    os.close(handle)
    yield Path(name)
    os.replace(name, path)


def prune_cache(*, dry_run: bool = False, unfinished_after_s: float = 3600.0) -> dict[Path, int]:
    """Delete what the cache holds that this code can never read again; returns each file's bytes.

    That is every record computed with another :func:`code_fingerprint` (or
    written before records noted theirs), or that cannot be read; each
    corpus :func:`book_data` stored with other :data:`DATA_SOURCES`; the saved
    weights of a final model whose record goes or never was written; and
    ``.tmp`` files that an interrupted run left more than
    ``unfinished_after_s`` seconds ago (younger ones, and young weights
    without a record, may still be being written).
    Results of other checkouts that share the cache go too, so prune from
    the checkout whose results you want to keep. ``dry_run`` lists the files
    without deleting them.
    """
    folder = cache_dir()
    if not folder.is_dir():
        return {}
    current = code_fingerprint()
    kept: set[str] = set()
    doomed: list[Path] = []
    for record in sorted(folder.glob("*.json")):
        try:
            code = json.loads(record.read_text()).get("code")
        except (OSError, ValueError):
            code = None  # unreadable: no run will ever use it
        if code == current:
            kept.add(record.stem)
        else:
            doomed.append(record)
    cutoff = time.time() - unfinished_after_s
    for weights in sorted(folder.glob("*.pt")):  # a young one without a record may be mid-write
        recorded = weights.with_suffix(".json").exists()
        if weights.stem not in kept and (recorded or weights.stat().st_mtime < cutoff):
            doomed.append(weights)
    doomed += [p for p in sorted(folder.glob("*.tmp")) if p.stat().st_mtime < cutoff]
    corpus = f"corpus-{_fingerprint(DATA_SOURCES)}-"  # stored corpora of other data code
    doomed += [p for p in sorted(folder.glob("corpus-*.npz")) if not p.name.startswith(corpus)]
    sizes = {path: path.stat().st_size for path in doomed}
    if not dry_run:
        for path in doomed:
            path.unlink(missing_ok=True)
    return sizes


def _from_json(record: dict, config: RNNConfig) -> CVResult:
    return CVResult(
        config=config,
        profile=record["profile"],
        folds=tuple(record["folds"]),
        solved=tuple(record["solved"]),
        counts=tuple(record["counts"]),
        target_counts=tuple(record["target_counts"]),
        windows=record["windows"],
        train_s=record["train_s"],
        predict_s=record["predict_s"],
        first_loss=tuple(record["first_loss"]),
        loss_every=record["loss_every"],
        cached=True,
    )


@dataclass(frozen=True, eq=False)
class FinalModel:
    """A retargeter trained on all of a profile's training windows, no fold held out.

    Attributes:
        retargeter: the trained :class:`~retarget_lib.rnn.RNNRetargeter`.
        profile: the profile's name.
        windows: training windows per expression.
        train_s: seconds its training took (when it was trained, also if read from the cache).
        cached: whether it was read from the cache.
    """

    retargeter: RNNRetargeter
    profile: str
    windows: int
    train_s: float
    cached: bool = False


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
    retargeter, for use on the test sequences. The trained retargeter is kept
    in the cache (:meth:`~retarget_lib.rnn.RNNRetargeter.save`, read back with
    ``weights_only=True``) under a key made like a cross-validation result's.
    The arguments are those of :func:`cross_validate`.
    """
    prof, cfg, frames_per_window, progress, book = _prepare(
        config, profile_name, scale, window, progress, run_data, "final_retargeter"
    )
    key = _key(cfg, prof, seed, False, frames_per_window, book.fingerprint, kind="final")
    weights, record = cache_dir() / f"{key}.pt", cache_dir() / f"{key}.json"
    if use_cache and record.is_file() and weights.is_file():
        meta = json.loads(record.read_text())
        model = RNNRetargeter.load(weights, device=device)
        return FinalModel(model, meta["profile"], meta["windows"], meta["train_s"], cached=True)
    windows = _training_windows(book, prof, frames_per_window, seed)
    t0 = time.perf_counter()
    model = RNNRetargeter(cfg).fit(
        book.corpus.frames, book.corpus.weights, windows.middle, device=device, progress=progress
    )
    result = FinalModel(model, prof.name, prof.windows_per_expression, time.perf_counter() - t0)
    if use_cache:
        with _written_atomically(weights) as tmp:
            model.save(tmp)  # the record is written last: it marks a complete model
        meta = {"profile": result.profile, "windows": result.windows, "train_s": result.train_s}
        _atomic_json(record, meta)
    return result
