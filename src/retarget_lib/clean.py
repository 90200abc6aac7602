"""Cleaning raw marker trajectories: the preprocessing of the thesis (section 4.1).

The thesis names three faults and one repair. Markers that were not captured
are NaN; an eyelid marker below its cheek marker is impossible; and a value
that moves more than 0.5 (mm) in one frame is not human movement. Every
rejected value is replaced by linear interpolation between the last and the
next value that is kept.

:func:`clean` applies the rules in this order, each to one coordinate series
(one axis of one marker over time) unless it says otherwise:

1. **missing** -- a NaN in the input is rejected.
2. **eyelid** -- in a frame where an eyelid marker (LLID, RLID) is below its
   cheek marker (LC8, RC8), i.e. ``lid z < cheek z`` with both known, the whole
   eyelid triple is rejected, as if it had not been captured. Equal heights
   are allowed.
3. **jump** -- the rule of the thesis: from the last value it kept, the
   rule looks for the next value that lies within 0.5 times the number of
   frames stepped, and replaces everything in between. Walking forward
   through the values that rules 1 and 2 left, with ``s = max_step``:

   * the first of them is accepted; it is the starting reference and is never
     judged itself (if it is an outlier, the values after it are bent towards
     it until the rule accepts a value again);
   * a value ``k`` frames after the last accepted one is accepted when it
     differs from it by *less than* ``s * k``, and otherwise rejected. Missing
     and rejected frames do not move the reference but do count in ``k``. The
     thesis's "more than 0.5" to reject is read as "not less than", so that a
     value is accepted or rejected, never both: a change of exactly ``s`` is
     rejected.
   * In floating point, "differs by less than ``s * k``" and "the straight
     line that will fill the frames in between moves less than ``s`` in each
     frame" can disagree in the last bit, right at the threshold. A value is
     accepted only if both hold; that is what makes cleaning exactly
     idempotent.

4. **fill** -- every rejected value is replaced by linear interpolation between
   the last and the next accepted value of its series,
   ``u + (v - u) * ((t - a) / (b - a))``; before the first (after the last)
   accepted value the nearest one is repeated. A series with no usable value
   at all cannot be filled and raises a ``ValueError`` naming the marker and
   axis: nothing is made up.
5. **eyelid, again** -- after filling, an eyelid's z can still lie below its
   cheek's (an interpolated lid beside a real cheek raise, or a cheek that was
   itself filled). Interpolating again would give the same line, so instead
   the lid's z is raised to the cheek's z. Both series already move less than
   ``s`` per frame, and so does their maximum, so this breaks no jump rule.

The result passes every rule unchanged: no NaN is left, every step is below
``s`` and no lid is below its cheek. Cleaning it again changes nothing and
reports nothing.

Known weaknesses, which the thesis states itself or which follow from it:

* Consistent outliers -- a long stretch of values offset from the rest -- are
  not removed. The rule rejects values until the growing allowance ``s * k``
  reaches the offset and then accepts them, so the step into the stretch (and
  back out of it) is smoothed into a ramp while the offset stays.
* Fast legitimate motion is flattened as well: at 120 frames a second
  0.5 mm a frame is 60 mm/s, which a blink or fast lips exceed. Such motion is
  reported as "jump" and replaced by a slower ramp.

:func:`clean` returns a :class:`CleanReport` beside the cleaned data: one
boolean mask per rule (missing, eyelid, jump) of the data's shape, to compare
with known fault masks, and frame counts per marker.

:func:`clean_reference` applies the same rules one value at a time in plain
Python. It is slow and meant to be read; :func:`clean` is the vectorised
version and is tested to give exactly the same values and masks. It never
loops over frames in Python. It fills the gaps and tests every step at once; a
known value that fails against the previous known one is a *suspect*, which
may start a run of rejections. Where such a run ends depends only on its
reference (the last accepted value) and the values after it, so the end of
every suspect's run is searched for all suspects together, a few frames per
round with the resolved ones dropping out, using the same floating-point tests
(difference and line) as the reference. One plain Python pass, from run to run
of each series, then keeps the real runs, dropping suspects inside an earlier
run; a real run still unresolved after the first 64 frames is searched on to
its end (so the many suspects inside a long run cost little). Finally the runs
are marked and refilled at once. Its cost is a few passes over the data plus
work in proportion to the suspects.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import cast, overload

import numpy as np

from .iemocap import Mocap
from .markers import EYELID_RULE, FACE_MARKERS, MARKERS

RULES: tuple[str, ...] = ("missing", "eyelid", "jump")
"""The rules a :class:`CleanReport` has a mask for, in the order :func:`clean` first applies them."""

_AXES = "xyz"
_CHUNK = 512  # rows per block when scanning all steps; keeps the blocks in cache
_BLOCK = 1 << 15  # candidate values judged per round while resolving suspects
_HORIZON = 64  # frames each suspect is searched at first; the few real runs left go on


@dataclass(frozen=True, eq=False)
class CleanReport:
    """What :func:`clean` replaced, per value and per rule.

    Attributes:
        names: the marker names (``"#m"`` for unnamed markers of an array).
        missing: ``(T, M, 3)`` bool, the input value was NaN.
        eyelid: ``(T, M, 3)`` bool, an eyelid value rejected because the lid was
            below its cheek (rule 2: the whole triple, except coordinates that
            were already missing), or an eyelid z raised to its cheek after
            filling (rule 5).
        jump: ``(T, M, 3)`` bool, a known value rejected by the jump rule.
        max_step: the jump threshold used, in mm per frame.

    ``missing``, ``jump`` and rule 2 of ``eyelid`` never overlap. Rule 5 can
    mark an eyelid z that is also in ``missing`` or ``jump`` (it was filled,
    then raised). A rejected value is replaced, though the replacement can
    happen to equal it (e.g. the x of a rejected lid on a still face).
    """

    names: tuple[str, ...]
    missing: np.ndarray
    eyelid: np.ndarray
    jump: np.ndarray
    max_step: float

    @property
    def changed(self) -> np.ndarray:
        """``(T, M, 3)`` bool: the value was replaced by any rule."""
        return self.missing | self.eyelid | self.jump

    @property
    def is_empty(self) -> bool:
        """True when no rule replaced any value."""
        return not (self.missing.any() or self.eyelid.any() or self.jump.any())

    def counts(self) -> dict[str, np.ndarray]:
        """Per rule, ``(M,)`` int: the number of frames in which the rule replaced
        at least one coordinate of each marker."""
        return {rule: getattr(self, rule).any(axis=2).sum(axis=0) for rule in RULES}

    def rows(self) -> list[tuple[str, int, int, int]]:
        """``(marker, missing, eyelid, jump)`` frame counts for markers with any change."""
        counts = self.counts()
        return [
            cast("tuple[str, int, int, int]", (name, *(int(counts[rule][m]) for rule in RULES)))
            for m, name in enumerate(self.names)
            if any(counts[rule][m] for rule in RULES)
        ]

    def summary(self) -> str:
        """A text table of :meth:`rows` with a total line."""
        frames = self.missing.shape[0]
        rows = self.rows()
        if not rows:
            return f"no value changed ({frames} frames, {len(self.names)} markers)"
        header = ("marker", *RULES)
        total = ("total", *(sum(cast(int, row[i]) for row in rows) for i in range(1, 4)))
        width = max(len(header[0]), *(len(row[0]) for row in rows))
        lines = [f"frames changed per marker and rule, of {frames} frames"]
        for row in (header, *rows, total):
            lines.append(f"{row[0]:<{width}}" + "".join(f"{cell:>9}" for cell in row[1:]))
        return "\n".join(lines)


@dataclass(frozen=True)
class _Input:
    """Validated arguments: a private float64 copy of the positions and what to return."""

    xyz: np.ndarray
    labels: tuple[str, ...]
    pairs: tuple[tuple[int, int], ...]
    max_step: float
    wrap: Callable[[np.ndarray], Mocap | np.ndarray]


def _prepare(
    data: Mocap | np.ndarray,
    max_step: float,
    eyelid_rule: bool,
    names: Sequence[str] | None,
) -> _Input:
    """Check the arguments of :func:`clean`; raise ``ValueError`` naming the one at fault."""
    if isinstance(max_step, bool) or not isinstance(
        max_step, int | float | np.integer | np.floating
    ):
        raise ValueError(f"max_step must be a number (mm per frame), got {max_step!r}")
    if not (math.isfinite(max_step) and max_step > 0):
        raise ValueError(
            f"max_step must be a positive finite number (mm per frame), got {max_step}"
        )
    if isinstance(data, Mocap):
        if names is not None:
            raise ValueError("names must be None for a Mocap: its own names are used")
        xyz = np.array(data.xyz, dtype=np.float64, order="C")
        names = data.names
        wrap: Callable[[np.ndarray], Mocap | np.ndarray] = data.replace_xyz
    else:
        array = np.asarray(data)
        if array.dtype.kind not in "fiu":
            raise ValueError(
                f"data must be a Mocap or a real-valued array of shape (T, M, 3), "
                f"got dtype {array.dtype}"
            )
        if array.ndim != 3 or array.shape[2] != 3 or array.shape[0] < 1 or array.shape[1] < 1:
            raise ValueError(
                f"data must have shape (T, M, 3) with T >= 1 frames and M >= 1 markers, "
                f"got shape {array.shape}"
            )
        xyz = np.array(array, dtype=np.float64, order="C")
        if names is None:
            names = {len(MARKERS): MARKERS, len(FACE_MARKERS): FACE_MARKERS}.get(xyz.shape[1])
        wrap = np.asarray
    n_markers = xyz.shape[1]
    if names is not None:
        names = tuple(names)
        if len(names) != n_markers or not all(isinstance(name, str) for name in names):
            raise ValueError(f"names must be {n_markers} strings, one per marker, got {names!r}")
        if len(set(names)) != n_markers:
            raise ValueError(f"names must be distinct, got {names!r}")
    if np.isinf(xyz).any():
        raise ValueError("data must hold finite values or NaN (for missing); it holds inf")
    pairs: tuple[tuple[int, int], ...] = ()
    if eyelid_rule:
        if names is None:
            raise ValueError(
                f"the eyelid rule needs marker names: data has {n_markers} markers, not 55 "
                f"(MARKERS) or 53 (FACE_MARKERS); pass names=... or eyelid_rule=False"
            )
        absent = [m for pair in EYELID_RULE for m in pair if m not in names]
        if absent:
            raise ValueError(
                f"the eyelid rule needs markers {', '.join(absent)}, which are not in names; "
                f"pass eyelid_rule=False to clean without it"
            )
        pairs = tuple((names.index(lid), names.index(cheek)) for lid, cheek in EYELID_RULE)
    labels = names if names is not None else tuple(f"#{m}" for m in range(n_markers))
    return _Input(xyz, labels, pairs, float(max_step), wrap)


def _check_fillable(unusable: np.ndarray, missing: np.ndarray, labels: tuple[str, ...]) -> None:
    """Raise for the first (marker, axis) series that has no usable value at all."""
    empty = np.argwhere(unusable.all(axis=0))
    if len(empty):
        m, axis = empty[0]
        reason = (
            "NaN in every frame"
            if missing[:, m, axis].all()
            else "NaN or below its cheek marker (eyelid rule) in every frame"
        )
        raise ValueError(
            f"cannot fill marker {labels[m]} axis {_AXES[axis]}: it is {reason} "
            f"({unusable.shape[0]} frames), so there is no value to interpolate from"
        )


@overload
def clean(
    data: Mocap, max_step: float = ..., *, eyelid_rule: bool = ..., names: None = ...
) -> tuple[Mocap, CleanReport]: ...
@overload
def clean(
    data: np.ndarray,
    max_step: float = ...,
    *,
    eyelid_rule: bool = ...,
    names: Sequence[str] | None = ...,
) -> tuple[np.ndarray, CleanReport]: ...
def clean(
    data: Mocap | np.ndarray,
    max_step: float = 0.5,
    *,
    eyelid_rule: bool = True,
    names: Sequence[str] | None = None,
) -> tuple[Mocap | np.ndarray, CleanReport]:
    """Clean marker positions with the rules of section 4.1 (see the module docstring).

    Args:
        data: a :class:`~retarget_lib.iemocap.Mocap` or an array ``(T, M, 3)``
            in mm, NaN where a marker is missing. It is not modified.
        max_step: the largest accepted change of a coordinate per frame (mm).
        eyelid_rule: apply the eyelid-below-cheek rule (needs LLID, LC8, RLID, RC8).
        names: marker names of an array; by default ``MARKERS`` for M = 55 and
            ``FACE_MARKERS`` for M = 53.

    Returns:
        The cleaned data, of the same kind as ``data`` (a new Mocap with the
        same frames and times, or a new float64 array), and a :class:`CleanReport`.
    """
    inp = _prepare(data, max_step, eyelid_rule, names)
    x = inp.xyz
    n_frames = x.shape[0]
    missing = np.isnan(x)
    unusable = missing.copy()
    eyelid = np.zeros_like(missing)
    for lid, cheek in inp.pairs:
        below = x[:, lid, 2] < x[:, cheek, 2]
        eyelid[below, lid] = ~missing[below, lid]
        unusable[below, lid] = True
    _check_fillable(unusable, missing, inp.labels)

    flat, flat_unusable = x.reshape(n_frames, -1), unusable.reshape(n_frames, -1)
    gaps = _Gaps.find(flat_unusable)
    gaps.fill(flat)
    jump = np.zeros_like(missing)
    n, q, a = _suspects(flat, flat_unusable, gaps, inp.max_step)
    n, a, b = _runs(flat, flat_unusable, n, q, a, inp.max_step)
    _reject(flat, flat_unusable, jump.reshape(n_frames, -1), n, a, b)

    for lid, cheek in inp.pairs:
        low = x[:, lid, 2] < x[:, cheek, 2]
        x[low, lid, 2] = x[low, cheek, 2]
        eyelid[low, lid, 2] = True
    return inp.wrap(x), CleanReport(inp.labels, missing, eyelid, jump, inp.max_step)


@dataclass(frozen=True)
class _Gaps:
    """The unusable values of all series ``(T, N)``, grouped into runs.

    Elements are sorted by series, then frame. Run ``r`` lies in series
    ``series[r]`` strictly between the usable frames ``before[r]`` (-1 at the
    start) and ``after[r]`` (T at the end).
    """

    t: np.ndarray
    n: np.ndarray
    run: np.ndarray
    series: np.ndarray
    before: np.ndarray
    after: np.ndarray
    n_frames: int

    @classmethod
    def find(cls, unusable: np.ndarray) -> _Gaps:
        # np.nonzero on 2-d arrays is slow; divmod the flat indices instead. They
        # come sorted by frame; re-sort them by series (a radix sort).
        t, n = np.divmod(np.flatnonzero(unusable), unusable.shape[1])
        order = np.argsort(
            n.astype(np.uint16 if unusable.shape[1] <= 1 << 16 else np.intp), kind="stable"
        )
        t, n = t[order], n[order]
        first = np.ones(len(t), dtype=bool)
        first[1:] = (n[1:] != n[:-1]) | (t[1:] != t[:-1] + 1)
        last = np.empty_like(first)
        last[:-1], last[-1:] = first[1:], True
        return cls(t, n, np.cumsum(first) - 1, n[first], t[first] - 1, t[last] + 1, len(unusable))

    def fill(self, flat: np.ndarray) -> None:
        """Replace every unusable value by the line between its run's neighbours (rule 4)."""
        before, after = self.before[self.run], self.after[self.run]
        lead, trail = before < 0, after >= self.n_frames
        mid = ~(lead | trail)
        t, n, a, b = self.t[mid], self.n[mid], before[mid], after[mid]
        u, v = flat[a, n], flat[b, n]
        flat[t, n] = u + (v - u) * ((t - a) / (b - a))
        flat[self.t[lead], self.n[lead]] = flat[after[lead], self.n[lead]]
        flat[self.t[trail], self.n[trail]] = flat[before[trail], self.n[trail]]

    def run_of(self, t: np.ndarray, n: np.ndarray) -> np.ndarray:
        """The run holding each unusable value ``(t, n)``."""
        keys = self.n * self.n_frames + self.t
        return self.run[np.searchsorted(keys, n * self.n_frames + t)]


def _suspects(
    flat: np.ndarray, unusable: np.ndarray, gaps: _Gaps, max_step: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Known values the jump rule might reject, judged against the previous known value.

    With gaps filled, a known value ``q`` whose previous known value ``a`` is
    also the last accepted one is accepted exactly when ``|v_q - v_a| <
    max_step * (q - a)`` and no filled step between them reaches ``max_step``.
    Returns ``(series, q, a)`` for every ``q`` failing that, sorted by series
    and frame; only these can start a run of rejections.
    """
    n_frames, width = flat.shape
    diff = np.empty((_CHUNK, width))
    big = np.empty((_CHUNK, width), dtype=bool)
    found = []
    for i0 in range(0, n_frames - 1, _CHUNK):
        rows = min(_CHUNK, n_frames - 1 - i0)
        d, g = diff[:rows], big[:rows]
        np.subtract(flat[i0 + 1 : i0 + 1 + rows], flat[i0 : i0 + rows], out=d)
        np.abs(d, out=d)
        np.greater_equal(d, max_step, out=g)
        found.append(np.flatnonzero(g) + i0 * width)
    i, n = np.divmod(np.concatenate(found) if found else np.zeros(0, np.intp), width)
    # A step touching a gap belongs to the pair of known values around the gap.
    after_gap, before_gap = unusable[i + 1, n], unusable[i, n]
    in_gap = after_gap | before_gap
    run = gaps.run_of(np.where(after_gap, i + 1, i)[in_gap], n[in_gap])
    a, q = i.copy(), i + 1
    a[in_gap], q[in_gap] = gaps.before[run], gaps.after[run]
    # Gaps whose two neighbours differ by too much for the frames between them.
    inner = np.flatnonzero((gaps.before >= 0) & (gaps.after < n_frames))
    ga, gq, gn = gaps.before[inner], gaps.after[inner], gaps.series[inner]
    steep = ~(np.abs(flat[gq, gn] - flat[ga, gn]) < max_step * (gq - ga))
    a = np.concatenate([a, ga[steep]])
    q = np.concatenate([q, gq[steep]])
    n = np.concatenate([n, gn[steep]])
    _, first = np.unique(n * n_frames + q, return_index=True)
    return n[first], q[first], a[first]


def _runs(
    flat: np.ndarray,
    unusable: np.ndarray,
    n: np.ndarray,
    q: np.ndarray,
    a: np.ndarray,
    max_step: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of rejections that the suspects ``(n, q, a)`` of :func:`_suspects` start.

    Returns ``(series, a, b)`` per run: the known values strictly between the
    accepted frames ``a`` and ``b`` are rejected (``b`` is the number of
    frames where no value after ``a`` is accepted).

    A run depends only on its suspect, so all are resolved at once first, each
    searched up to ``_HORIZON`` frames (:func:`_resolve`). Then one pass over
    the suspects of each series keeps the real ones: the first one is real;
    after a real run, which ends at ``b``, the next real one is the first
    suspect after ``b`` (those up to ``b`` were judged against a value that the
    rule rejects, or ``b``, which it accepts). A real suspect still unresolved
    stops the pass in its series; those are searched on to the end and the
    pass goes on, so no time is spent on long searches of suspects that are
    not real (such as the many steps of a fast move, searched only to the
    horizon).
    """
    n_frames = flat.shape[0]
    b = _resolve(flat, unusable, n, q, a, max_step, _HORIZON)
    keys = n * (n_frames + 1) + q
    follow = np.where(b < 0, -1, np.searchsorted(keys, n * (n_frames + 1) + b, side="right"))
    follow_list = follow.tolist()
    first = np.flatnonzero(np.diff(n, prepend=-1)).tolist()  # each series' first suspect
    heads = list(pairwise([*first, len(n)]))  # (suspect, end of its series' suspects)
    keep: list[int] = []
    while heads:
        stuck = []
        for s, end in heads:
            while s < end:
                if follow_list[s] < 0:
                    stuck.append((s, end))
                    break
                keep.append(s)
                s = follow_list[s]
        if stuck:
            i = np.array([s for s, _ in stuck], dtype=np.intp)
            b[i] = _resolve(flat, unusable, n[i], q[i], a[i], max_step, None)
            ahead = np.searchsorted(keys, n[i] * (n_frames + 1) + b[i], side="right")
            for s, f in zip(i.tolist(), ahead.tolist(), strict=True):
                follow_list[s] = f
        heads = stuck
    runs = np.array(keep, dtype=np.intp)
    return n[runs], a[runs], b[runs]


def _resolve(
    flat: np.ndarray,
    unusable: np.ndarray,
    n: np.ndarray,
    q: np.ndarray,
    a: np.ndarray,
    max_step: float,
    horizon: int | None,
) -> np.ndarray:
    """Per suspect, the first known frame after ``q`` whose value may follow ``a``'s.

    That is the value the jump rule accepts next if ``a`` is the last accepted
    value and ``q`` is rejected; the number of frames where there is none, and
    -1 where none is found within ``horizon`` frames after ``q`` (if given).
    All suspects are searched at once, in rounds: each round judges the next
    ``width`` frames of every unresolved suspect (more frames the fewer are
    left), takes the first that passes the difference test and checks its
    line; the resolved ones drop out.
    """
    n_frames, n_series = flat.shape
    values, known = flat.reshape(-1), ~unusable.reshape(-1)
    found = np.full(len(q), n_frames)
    todo = np.arange(len(q))
    u, start = values[a * n_series + n], q + 1
    limit = (
        np.full_like(start, n_frames) if horizon is None else np.minimum(start + horizon, n_frames)
    )
    while len(todo):
        width = min(max(1, _BLOCK // len(todo)), n_frames)
        frames = start[:, None] + np.arange(width)
        pos = np.minimum(frames, n_frames - 1) * n_series + n[:, None]
        near = np.abs(values[pos] - u[:, None]) < max_step * (frames - a[:, None])
        near &= known[pos] & (frames < n_frames)
        hit = near.any(axis=1)
        first = start + near.argmax(axis=1)
        (rows,) = np.nonzero(hit)
        k = first[rows] - a[rows]
        ok = rows[_lines_ok(u[rows], values[first[rows] * n_series + n[rows]], k, max_step)]
        found[todo[ok]] = first[ok]
        start = np.where(hit, first + 1, start + width)
        more = start < limit
        cut = ~more & (start < n_frames)
        more[ok] = cut[ok] = False
        found[todo[cut]] = -1
        todo, n, a, u, start, limit = (x[more] for x in (todo, n, a, u, start, limit))
    return found


def _lines_ok(u: np.ndarray, v: np.ndarray, k: np.ndarray, max_step: float) -> np.ndarray:
    """The line test of :func:`_may_follow` for many lines at once (same arithmetic).

    Line ``i`` runs from ``u[i]`` to ``v[i]`` over ``k[i] >= 1`` frames; it is
    ok when each of its ``k[i]`` steps is less than ``max_step``.
    """
    line = np.repeat(np.arange(len(k)), k + 1)
    last = np.cumsum(k + 1) - 1  # where each line's points end
    j = np.arange(len(line)) - np.repeat(last - k, k + 1)  # 0 .. k along each line
    points = u[line] + (v - u)[line] * (j / k[line])
    points[last - k], points[last] = u, v
    too_big = ~(np.abs(np.diff(points)) < max_step)
    too_big[last[:-1]] = False  # from the end of one line to the start of the next
    return np.bincount(line[:-1][too_big], minlength=len(k)) == 0


def _reject(
    flat: np.ndarray,
    unusable: np.ndarray,
    jump: np.ndarray,
    n: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
) -> None:
    """Mark and refill the runs between accepted frames ``a`` and ``b`` of series ``n``.

    The known values strictly between are rejected (``jump``); all values
    between become the line from ``a`` to ``b``, or ``a``'s value where ``b``
    is the number of frames (no value accepted after ``a``).
    """
    n_frames, n_series = flat.shape
    values = flat.reshape(-1)
    inner = b - a - 1
    run = np.repeat(np.arange(len(inner)), inner)
    j = np.arange(len(run)) - np.repeat(np.cumsum(inner) - inner, inner) + 1
    pos = (a[run] + j) * n_series + n[run]
    jump.reshape(-1)[pos] = ~unusable.reshape(-1)[pos]
    u = values[a * n_series + n]
    v = values[np.minimum(b, n_frames - 1) * n_series + n]
    line = u[run] + (v - u)[run] * (j / (b - a)[run])
    values[pos] = np.where(b[run] < n_frames, line, u[run])


def clean_reference(
    data: Mocap | np.ndarray,
    max_step: float = 0.5,
    *,
    eyelid_rule: bool = True,
    names: Sequence[str] | None = None,
) -> tuple[Mocap | np.ndarray, CleanReport]:
    """The rules of :func:`clean`, one value at a time: the readable specification.

    Same arguments and results as :func:`clean`, exactly, but a plain Python
    loop over every value: a hundred times slower or more. It exists to be
    read, and to test and time :func:`clean` against.
    """
    inp = _prepare(data, max_step, eyelid_rule, names)
    x = inp.xyz
    n_frames, n_markers, _ = x.shape
    missing = np.isnan(x)  # rule 1
    eyelid = np.zeros_like(missing)
    jump = np.zeros_like(missing)
    usable = ~missing
    for lid, cheek in inp.pairs:  # rule 2
        for t in range(n_frames):
            if x[t, lid, 2] < x[t, cheek, 2]:
                for axis in range(3):
                    eyelid[t, lid, axis] = usable[t, lid, axis]
                    usable[t, lid, axis] = False
    _check_fillable(~usable, missing, inp.labels)

    for m in range(n_markers):
        for axis in range(3):
            series = [
                value if ok else None
                for value, ok in zip(
                    x[:, m, axis].tolist(), usable[:, m, axis].tolist(), strict=True
                )
            ]
            accepted = _accept_reference(series, inp.max_step)  # rule 3
            for t in range(n_frames):
                jump[t, m, axis] = series[t] is not None and not accepted[t]
            x[:, m, axis] = _fill_reference(series, accepted)  # rule 4

    for lid, cheek in inp.pairs:  # rule 5
        for t in range(n_frames):
            if x[t, lid, 2] < x[t, cheek, 2]:
                x[t, lid, 2] = x[t, cheek, 2]
                eyelid[t, lid, 2] = True
    return inp.wrap(x), CleanReport(inp.labels, missing, eyelid, jump, inp.max_step)


def _accept_reference(series: list[float | None], max_step: float) -> list[bool]:
    """The jump rule on one series (None = missing): which values are accepted."""
    accepted = [False] * len(series)
    last: int | None = None
    for t, value in enumerate(series):
        if value is None:
            continue
        # series[last] was accepted, so it is a value, not None.
        if last is None or _may_follow(cast(float, series[last]), value, t - last, max_step):
            accepted[t] = True
            last = t
    return accepted


def _may_follow(u: float, v: float, k: int, max_step: float) -> bool:
    """May value ``v`` come ``k`` frames after the accepted value ``u``?"""
    if not abs(v - u) < max_step * k:
        return False
    line = [u, *(u + (v - u) * (j / k) for j in range(1, k)), v]
    return all(abs(b - a) < max_step for a, b in pairwise(line))


def _fill_reference(series: list[float | None], accepted: list[bool]) -> list[float]:
    """Linear interpolation between accepted values; the nearest one at the edges."""
    kept = [t for t, ok in enumerate(accepted) if ok]
    # Only accepted entries are read below, and an accepted entry is never None.
    known = cast("list[float]", series)
    out: list[float] = []
    for t, value in enumerate(known):
        if accepted[t]:
            out.append(value)
            continue
        i = bisect.bisect(kept, t)
        if i == 0:
            out.append(known[kept[0]])
        elif i == len(kept):
            out.append(known[kept[-1]])
        else:
            a, b = kept[i - 1], kept[i]
            u, v = known[a], known[b]
            out.append(u + (v - u) * ((t - a) / (b - a)))
    return out


# --------------------------------------------------------------------------
# Judging the cleaning against known faults (possible only on synthetic data)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class FaultCatch:
    """How the rules met one kind of known fault.

    Attributes:
        fault: the fault kind (a key of the ground-truth masks), or ``"none"``
            for marker-frames without any gross fault.
        marker_frames: how many (frame, marker) pairs carry this fault.
        by_rule: per rule, the fraction of those marker-frames in which the
            rule replaced at least one coordinate.
        caught: the fraction replaced by any rule. For ``"none"`` this is the
            false-alarm rate: good data the rules replaced anyway.
    """

    fault: str
    marker_frames: int
    by_rule: dict[str, float]
    caught: float


def fault_catches(report: CleanReport, fault_masks: dict[str, np.ndarray]) -> list[FaultCatch]:
    """Compare what each rule replaced with where faults really were.

    Args:
        report: the report of :func:`clean` on the faulty data.
        fault_masks: ``(T, M)`` bool per fault kind, e.g. ``GroundTruth.masks``
            of :mod:`retarget_lib.synth`.

    Returns:
        One :class:`FaultCatch` per fault kind, in the order given, then one
        for ``"none"`` (marker-frames that no mask marks).
    """
    per_rule = {rule: getattr(report, rule).any(axis=2) for rule in RULES}
    shape = report.missing.shape[:2]
    for kind, mask in fault_masks.items():
        if mask.shape != shape:
            raise ValueError(
                f"fault mask {kind!r} has shape {mask.shape}, expected (T, M) = {shape}"
            )
    any_fault = np.zeros(shape, dtype=bool)
    for mask in fault_masks.values():
        any_fault |= mask
    changed = cast(np.ndarray, report.changed.any(axis=2))
    out = []
    for kind, mask in [*fault_masks.items(), ("none", ~any_fault)]:
        n = int(mask.sum())

        def share(hit: np.ndarray, n: int = n, mask: np.ndarray = mask) -> float:
            return float((hit & mask).sum() / n) if n else float("nan")

        out.append(FaultCatch(kind, n, {r: share(h) for r, h in per_rule.items()}, share(changed)))
    return out


def combine_catches(per_recording: Sequence[Sequence[FaultCatch]]) -> list[FaultCatch]:
    """Pool :func:`fault_catches` results of several recordings into one row per fault kind.

    Shares are weighted by each recording's marker-frames; a recording without
    a fault of some kind (``marker_frames == 0``) adds nothing to that row.
    Kinds keep the order of their first appearance.
    """
    totals: dict[str, list] = {}
    for catches in per_recording:
        for row in catches:
            entry = totals.setdefault(row.fault, [0, 0.0, dict.fromkeys(RULES, 0.0)])
            if row.marker_frames == 0:
                continue
            entry[0] += row.marker_frames
            entry[1] += row.caught * row.marker_frames
            for rule in RULES:
                entry[2][rule] += row.by_rule[rule] * row.marker_frames
    return [
        FaultCatch(
            kind,
            n,
            {r: (v / n if n else float("nan")) for r, v in by_rule.items()},
            hit / n if n else float("nan"),
        )
        for kind, (n, hit, by_rule) in totals.items()
    ]


def fault_distances(
    xyz: np.ndarray, reference: np.ndarray, fault_masks: dict[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """Distances (mm) between ``xyz`` and ``reference`` on the marker-frames of each fault kind.

    Args:
        xyz: ``(T, M, 3)`` positions to judge (recorded or cleaned; NaN where missing).
        reference: ``(T, M, 3)`` true positions.
        fault_masks: ``(T, M)`` bool per fault kind.

    Returns:
        Per fault kind, and for ``"none"`` (marker-frames no mask marks), the
        1-D array of Euclidean distances on those marker-frames, NaN where
        ``xyz`` is missing.
    """
    if xyz.shape != reference.shape or xyz.ndim != 3 or xyz.shape[2] != 3:
        raise ValueError(
            f"xyz and reference must both be (T, M, 3), got {xyz.shape} and {reference.shape}"
        )
    dist = np.linalg.norm(xyz - reference, axis=2)
    any_fault = np.zeros(dist.shape, dtype=bool)
    out = {}
    for kind, mask in fault_masks.items():
        if mask.shape != dist.shape:
            raise ValueError(
                f"fault mask {kind!r} has shape {mask.shape}, expected (T, M) = {dist.shape}"
            )
        out[kind] = dist[mask]
        any_fault |= mask
    out["none"] = dist[~any_fault]
    return out
