"""The experiment protocol of thesis appendix A, on any session, with explicit seeds.

The thesis cleans the data (section 4.1), cuts one 20-second test sequence per
expression out of it, and draws both learners' training sets from what is
left: 20 random frames per expression for the RBFN, and for the RNN
thousands of 11-frame windows inside turns of one expression, each labelled
with the solved weights of its middle frame. Its RNN experiments then use
five-fold cross-validation over those windows.

The pieces, in order of use:

* :class:`Corpus`: every cleaned face frame of a session in one array, with
  its solved weights, its expression label and its dialog.
* :func:`split`: the held-out :class:`TestSequence` of each expression and the
  training pool (every other labelled frame).
* :func:`rbfn_frames` and :func:`rnn_windows`: the learners' training sets.
* :func:`folds`: random folds as in the thesis, or stratified by expression
  as its future work proposes.

The same seed always gives the same selection. Choices the thesis leaves
open are stated where they are made: how a test sequence is chosen, and that
windows are drawn without replacement.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .clean import clean
from .iemocap import Session
from .markers import BLENDSHAPES, EXPRESSIONS, FACE_MARKERS
from .rbf import minmax_coordinates, minmax_markers
from .rig import Rig
from .solve import solve

RBFN_SELECTIONS: tuple[str, ...] = ("minmax_coordinates", "minmax_markers", "random")
"""Training-set selections of Table 6 that :func:`rbfn_frames` knows."""

_CANDIDATE_STEP_S = 0.5  # spacing of candidate test-sequence starts
_EXTREME_SHARE = 0.9  # candidates within this share of the best coverage are eligible


@dataclass(frozen=True, eq=False)
class Corpus:
    """A session's cleaned face frames, end to end, with what the protocol needs of each.

    Attributes:
        frames: ``(N, 53, 3)`` cleaned face markers, the dialogs one after another.
        weights: ``(N, 14)`` their solved blendshape weights (the training targets).
        labels: ``(N,)`` str, the frame's expression (one of ``EXPRESSIONS``) or ``"other"``.
        dialog: ``(N,)`` int, index into ``names`` of the dialog the frame comes from.
        names: the dialogs' names.
        fps: the frame rate.
    """

    frames: np.ndarray
    weights: np.ndarray
    labels: np.ndarray
    dialog: np.ndarray
    names: tuple[str, ...]
    fps: float

    def __post_init__(self) -> None:
        n = len(self.frames)
        if self.frames.shape != (n, len(FACE_MARKERS), 3):
            raise ValueError(f"Corpus: frames must be (N, 53, 3), got {self.frames.shape}")
        for name, arr, shape in (
            ("weights", self.weights, (n, len(BLENDSHAPES))),
            ("labels", self.labels, (n,)),
            ("dialog", self.dialog, (n,)),
        ):
            if np.shape(arr) != shape:
                raise ValueError(f"Corpus: {name} must have shape {shape}, got {np.shape(arr)}")
        unknown = set(np.unique(self.labels)) - {*EXPRESSIONS, "other"}
        if unknown:
            raise ValueError(
                f"Corpus: labels must be expressions or 'other', got {sorted(unknown)}"
            )

    def __len__(self) -> int:
        return len(self.frames)

    @classmethod
    def from_session(
        cls,
        session: Session,
        rig: Rig,
        *,
        speaker: str | None = None,
        merge_excited: bool = False,
    ) -> Corpus:
        """Clean every dialog (section 4.1), label its frames, and solve its weights (section 5.1).

        Args:
            session: the dialogs to use (all of them, in order).
            rig: the actor's rig for the solve.
            speaker: ``None`` labels frames by every turn, as the thesis
                describes; ``"actor"`` only by the marker-wearing actor's own turns.
            merge_excited: count IEMOCAP's ``exc`` as happy (off, as in the thesis).
        """
        if speaker not in (None, "actor"):
            raise ValueError(
                f"Corpus.from_session: speaker must be None or 'actor', got {speaker!r}"
            )
        if len(session) == 0:
            raise ValueError(f"Corpus.from_session: no dialogs under {session.root}")
        frames, labels, dialog, fps = [], [], [], set()
        for i, d in enumerate(session):
            cleaned = clean(d.mocap)[0]
            frames.append(cleaned.face)
            labels.append(
                d.frame_labels(
                    speaker=d.actor if speaker == "actor" else None, merge_excited=merge_excited
                )
            )
            dialog.append(np.full(len(cleaned), i, dtype=np.intp))
            fps.add(round(cleaned.fps, 6))
        if len(fps) != 1:
            raise ValueError(
                f"Corpus.from_session: dialogs have different frame rates {sorted(fps)}"
            )
        all_frames = np.concatenate(frames)
        return cls(
            frames=all_frames,
            weights=solve(all_frames, rig),
            labels=np.concatenate(labels),
            dialog=np.concatenate(dialog),
            names=tuple(d.name for d in session),
            fps=float(fps.pop()),
        )

    def runs(self, mask: np.ndarray | None = None) -> list[tuple[int, int, str]]:
        """Maximal runs ``(start, stop, expression)`` of consecutive frames of one expression.

        A run never crosses a dialog boundary; frames labelled ``"other"`` and,
        when ``mask`` ``(N,)`` bool is given, frames outside it end a run.
        """
        kinds = ("other", *EXPRESSIONS)
        code = np.zeros(len(self), dtype=np.int64)
        for i, e in enumerate(EXPRESSIONS, start=1):
            code[self.labels == e] = i
        key = code * (len(self.names) + 1) + self.dialog
        usable = self.labels != "other"
        if mask is not None:
            usable = usable & np.asarray(mask, dtype=bool)
        key = np.where(usable, key, -1)
        edges = np.flatnonzero(np.diff(key)) + 1
        starts, stops = np.r_[0, edges], np.r_[edges, len(key)]
        return [
            (int(a), int(b), kinds[code[a]])
            for a, b in zip(starts, stops, strict=True)
            if key[a] >= 0
        ]


@dataclass(frozen=True)
class TestSequence:
    """One expression's held-out test sequence: one or more stretches of consecutive frames.

    ``segments`` are ``(start, stop)`` corpus indices; on the synthetic session
    and whenever a long enough run exists there is exactly one. Learners that
    look at neighbouring frames (the RNN) must treat each segment on its own.
    """

    expression: str
    segments: tuple[tuple[int, int], ...]

    @property
    def index(self) -> np.ndarray:
        """The corpus indices of all its frames, in order."""
        return np.concatenate([np.arange(a, b) for a, b in self.segments])

    def __len__(self) -> int:
        return sum(b - a for a, b in self.segments)


@dataclass(frozen=True, eq=False)
class Split:
    """The held-out test sequences and the training pool of one protocol run.

    Attributes:
        tests: expression -> its :class:`TestSequence`, in ``EXPRESSIONS`` order.
        train: ``(N,)`` bool, the labelled frames outside every test sequence.
        seed: the seed that chose the test sequences.
    """

    tests: dict[str, TestSequence]
    train: np.ndarray
    seed: int


def _coverage(weights: np.ndarray, spans: list[tuple[int, int]], top: np.ndarray) -> np.ndarray:
    """Per span ``(start, stop)``: mean over blendshapes of (its peak weight / the expression's peak)."""
    peaks = np.stack([weights[a:b].max(axis=0) for a, b in spans])
    return (peaks / np.maximum(top, 1e-9)).mean(axis=1)


def split(corpus: Corpus, seed: int = 0, length_s: float = 20.0) -> Split:
    """Choose each expression's test sequence and remove it from the training pool.

    The thesis's test sequences show each expression at its strongest; the
    choice here makes that explicit. Candidate windows of ``length_s`` start
    every half second inside runs of the expression; a window's *coverage* is
    the mean, over the 14 blendshapes, of its peak solved weight divided by
    the peak over all the expression's frames. Among the candidates within 90 %
    of the best coverage, ``seed`` picks one at random. When no run is long
    enough (short turns in real recordings), the sequence is built from the
    runs with the highest coverage, longest first among equals, until it is
    ``length_s`` long; each run then becomes one segment.
    """
    length = round(length_s * corpus.fps)
    if length < 1:
        raise ValueError(f"split: length_s must give at least one frame, got {length_s}")
    rng = np.random.default_rng(seed)
    runs = corpus.runs()
    step = max(1, round(_CANDIDATE_STEP_S * corpus.fps))
    tests: dict[str, TestSequence] = {}
    for e in EXPRESSIONS:
        own = [(a, b) for a, b, x in runs if x == e]
        total = sum(b - a for a, b in own)
        if total < length:
            raise ValueError(
                f"split: expression {e!r} has {total / corpus.fps:.1f} s of labelled frames in "
                f"{list(corpus.names)}; a {length_s:g} s test sequence needs more"
            )
        top = corpus.weights[corpus.labels == e].max(axis=0)
        long_runs = [(a, b) for a, b in own if b - a >= length]
        if long_runs:
            starts = np.concatenate([np.arange(a, b - length + 1, step) for a, b in long_runs])
            score = _coverage(corpus.weights, [(x, x + length) for x in starts], top)
            eligible = starts[score >= _EXTREME_SHARE * score.max()]
            s = int(rng.choice(eligible))
            tests[e] = TestSequence(e, ((s, s + length),))
            continue
        score = _coverage(corpus.weights, own, top)
        order = sorted(range(len(own)), key=lambda i: (-score[i], own[i][0] - own[i][1]))
        segments, left = [], length
        for i in order:
            a, b = own[i]
            take = min(b - a, left)
            segments.append((a, a + take))
            left -= take
            if left == 0:
                break
        tests[e] = TestSequence(e, tuple(sorted(segments)))
    train = corpus.labels != "other"
    for t in tests.values():
        train[t.index] = False
    return Split(tests, train, seed)


def rbfn_frames(
    corpus: Corpus,
    split: Split,
    method: str = "random",
    *,
    per_expression: int = 20,
    seed: int = 0,
) -> np.ndarray:
    """Sorted corpus indices of the RBFN's training frames, drawn from the training pool.

    Args:
        method: ``"random"`` (appendix A: ``per_expression`` frames of each
            expression, without replacement), ``"minmax_coordinates"`` or
            ``"minmax_markers"`` (Table 6's two min/max selections, over the
            whole pool; see :mod:`retarget_lib.rbf`).
        per_expression: frames per expression for ``"random"`` (20 in the thesis).
        seed: seeds ``"random"``.
    """
    pool = np.flatnonzero(split.train)
    if method == "minmax_coordinates":
        return pool[minmax_coordinates(corpus.frames[pool])]
    if method == "minmax_markers":
        return pool[minmax_markers(corpus.frames[pool])]
    if method != "random":
        raise ValueError(f"rbfn_frames: method must be one of {RBFN_SELECTIONS}, got {method!r}")
    if per_expression < 1:
        raise ValueError(f"rbfn_frames: per_expression must be at least 1, got {per_expression}")
    rng = np.random.default_rng(seed)
    chosen = []
    for e in EXPRESSIONS:
        own = pool[corpus.labels[pool] == e]
        if len(own) < per_expression:
            raise ValueError(
                f"rbfn_frames: expression {e!r} has {len(own)} training frames, "
                f"fewer than per_expression={per_expression}"
            )
        chosen.append(rng.choice(own, per_expression, replace=False))
    return np.sort(np.concatenate(chosen))


@dataclass(frozen=True)
class Windows:
    """RNN training windows: ``steps`` consecutive training frames inside one run of one expression.

    Attributes:
        start: ``(n,)`` corpus index of each window's first frame.
        expression: ``(n,)`` str, each window's expression.
        steps: frames per window (11 in the thesis).
    """

    start: np.ndarray
    expression: np.ndarray
    steps: int

    def __len__(self) -> int:
        return len(self.start)

    @property
    def index(self) -> np.ndarray:
        """``(n, steps)``: the corpus indices of every window's frames."""
        return self.start[:, None] + np.arange(self.steps)

    @property
    def middle(self) -> np.ndarray:
        """``(n,)``: the corpus index of each window's middle frame, whose weights are the target."""
        return self.start + self.steps // 2


def window_starts(corpus: Corpus, split: Split, steps: int) -> dict[str, np.ndarray]:
    """Per expression, the first frames of every ``steps``-frame window :func:`rnn_windows` may draw."""
    if steps < 1:
        raise ValueError(f"window_starts: steps must be at least 1 frame, got {steps}")
    runs = corpus.runs(split.train)
    return {
        e: np.concatenate(
            [np.arange(a, b - steps + 1) for a, b, x in runs if x == e and b - a >= steps]
            or [np.zeros(0, dtype=np.intp)]
        )
        for e in EXPRESSIONS
    }


def rnn_windows(
    corpus: Corpus,
    split: Split,
    per_expression: int,
    *,
    steps: int = 11,
    seed: int = 0,
    at_most: bool = False,
) -> Windows:
    """Draw ``per_expression`` windows of each expression from the training pool, without replacement.

    A window lies inside one run of training frames of one expression (one
    dialog, no test frame, no unlabelled frame), like the thesis's 11-frame
    sequences that "all have the same expression". Windows may overlap one
    another; the same window is never drawn twice. The result is grouped by
    expression in ``EXPRESSIONS`` order, each group in random order.

    An expression whose pool holds fewer than ``per_expression`` distinct
    windows is an error, unless ``at_most`` is set: then it gives every
    window it has, and a warning names it with both numbers.
    """
    if steps < 1 or steps % 2 == 0:
        raise ValueError(
            f"rnn_windows: steps must be odd and positive (a middle frame), got {steps}"
        )
    if per_expression < 1:
        raise ValueError(f"rnn_windows: per_expression must be at least 1, got {per_expression}")
    rng = np.random.default_rng(seed)
    pool = window_starts(corpus, split, steps)
    starts, labels, short = [], [], []
    for e in EXPRESSIONS:
        candidates = pool[e]
        if len(candidates) < per_expression:
            message = (
                f"expression {e!r} has {len(candidates)} distinct {steps}-frame windows "
                f"in the training pool, fewer than per_expression={per_expression}"
            )
            if not at_most or len(candidates) == 0:
                raise ValueError(f"rnn_windows: {message}")
            short.append(message)
        take = min(per_expression, len(candidates))
        starts.append(rng.choice(candidates, take, replace=False))
        labels.append(np.full(take, e))
    if short:
        warnings.warn(f"rnn_windows: {'; '.join(short)}: all of them are used", stacklevel=2)
    return Windows(np.concatenate(starts).astype(np.intp), np.concatenate(labels), steps)


def folds(
    expressions: np.ndarray, k: int = 5, *, seed: int = 0, stratified: bool = False
) -> tuple[np.ndarray, ...]:
    """Split items (windows or frames) into ``k`` folds; returns ``k`` sorted index arrays.

    Args:
        expressions: ``(n,)`` the expression of each item.
        k: number of folds (5 in the thesis).
        seed: the same seed gives the same folds, as in the thesis.
        stratified: ``False`` shuffles all items and cuts them into ``k`` near
            equal parts (the thesis's random folds); ``True`` does so within
            each expression, so every fold has the same share of each (the
            variant its future work proposes).

    Overlapping windows from the same stretch of a recording can land in
    different folds, so fold costs are optimistic about unseen recordings;
    the held-out test sequences of :func:`split` are the honest measure.
    """
    labels = np.asarray(expressions)
    if labels.ndim != 1:
        raise ValueError(f"folds: expressions must be one-dimensional, got shape {labels.shape}")
    if not 2 <= k <= len(labels):
        raise ValueError(f"folds: need 2 <= k <= {len(labels)} items, got k={k}")
    rng = np.random.default_rng(seed)
    if not stratified:
        return tuple(np.sort(p) for p in np.array_split(rng.permutation(len(labels)), k))
    parts: list[list[np.ndarray]] = [[] for _ in range(k)]
    offset = 0
    for e in sorted(set(labels.tolist())):
        own = rng.permutation(np.flatnonzero(labels == e))
        pieces = np.array_split(own, k)
        for i in range(k):  # rotate so that remainders spread over the folds
            parts[(i + offset) % k].append(pieces[i])
        offset += len(own) % k
    return tuple(np.sort(np.concatenate(p)) for p in parts)
