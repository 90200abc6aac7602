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
3. **jump** -- the rule of the thesis: "it takes the previous value and finds
   the next value which differs less than 0.5 times the time steps taken from
   the last value to this value". Walking forward through the values that
   rules 1 and 2 left, with ``s = max_step``:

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
loops over all frames: it fills the gaps, tests every step at once, and only
where a step fails walks forward (in growing windows) until a value is
accepted again, so its cost is a few passes over the data plus work in
proportion to the rejected stretches.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import overload

import numpy as np

from .iemocap import Mocap
from .markers import EYELID_RULE, FACE_MARKERS, MARKERS

RULES: tuple[str, ...] = ("missing", "eyelid", "jump")
"""The rules a :class:`CleanReport` has a mask for, in the order :func:`clean` first applies them."""

_AXES = "xyz"
_CHUNK = 4096  # rows per block when scanning all steps; keeps the blocks in cache
_SHORT_LINE = 16  # up to this many frames, a line is checked in plain Python (faster)
_FIRST_WINDOW = 8  # frames looked at first when searching for the next accepted value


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
            (name, *(int(counts[rule][m]) for rule in RULES))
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
        total = ("total", *(sum(row[i] for row in rows) for i in range(1, 4)))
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
    flat_jump = jump.reshape(n_frames, -1)
    series = -1
    end = -1
    for n, q, a in zip(*_suspects(flat, flat_unusable, gaps, inp.max_step), strict=True):
        if n != series:
            series, end = n, -1
        if q > end:
            end = _walk(flat[:, n], flat_unusable[:, n], flat_jump[:, n], a, q, inp.max_step)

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
) -> tuple[list[int], list[int], list[int]]:
    """Known values the jump rule might reject, judged against the previous known value.

    With gaps filled, a known value ``q`` whose previous known value ``a`` is
    also the last accepted one is accepted exactly when ``|v_q - v_a| <
    max_step * (q - a)`` and no filled step between them reaches ``max_step``.
    Returns ``(series, q, a)`` for every ``q`` failing that, sorted by series
    and frame; only these can start a run of rejections.
    """
    n_frames = flat.shape[0]
    found_t, found_n = [], []
    for i0 in range(0, n_frames - 1, _CHUNK):
        i1 = min(i0 + _CHUNK, n_frames - 1)
        bad = np.flatnonzero(np.abs(flat[i0 + 1 : i1 + 1] - flat[i0:i1]) >= max_step)
        t, n = np.divmod(bad, flat.shape[1])
        found_t.append(t + i0)
        found_n.append(n)
    i = np.concatenate(found_t, dtype=np.intp) if found_t else np.zeros(0, np.intp)
    n = np.concatenate(found_n, dtype=np.intp) if found_n else np.zeros(0, np.intp)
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
    return n[first].tolist(), q[first].tolist(), a[first].tolist()


def _line_ok(u: float, v: float, k: int, max_step: float) -> bool:
    """:func:`_may_follow`, with numpy for long lines (same arithmetic, same result)."""
    if k <= _SHORT_LINE:
        return _may_follow(u, v, k, max_step)
    line = np.empty(k + 1)
    line[0], line[k] = u, v
    line[1:k] = u + (v - u) * (np.arange(1, k) / k)
    return bool((np.abs(np.diff(line)) < max_step).all())


def _walk(
    col: np.ndarray, unusable: np.ndarray, jump: np.ndarray, a: int, q: int, max_step: float
) -> int:
    """Run the jump rule from the rejected value ``q`` on, ``a`` being the last accepted.

    Rejects known values until one is accepted, refills the frames between and
    marks the rejections in ``jump``. Returns the accepted frame, or the number
    of frames when none is.
    """
    n_frames = len(col)
    u = float(col[a])
    accepted = n_frames
    start, width = q + 1, _FIRST_WINDOW
    while start < n_frames and accepted == n_frames:
        stop = min(start + width, n_frames)
        frames = np.flatnonzero(~unusable[start:stop]) + start
        values = col[frames]
        for j in np.flatnonzero(np.abs(values - u) < max_step * (frames - a)).tolist():
            if _line_ok(u, float(values[j]), int(frames[j]) - a, max_step):
                accepted = int(frames[j])
                break
        start, width = stop, 2 * width
    jump[a + 1 : accepted] = ~unusable[a + 1 : accepted]
    if accepted < n_frames:
        v = col[accepted]
        col[a + 1 : accepted] = u + (v - u) * (np.arange(1, accepted - a) / (accepted - a))
    else:
        col[a + 1 :] = u
    return accepted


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
        if last is None or _may_follow(series[last], value, t - last, max_step):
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
    out = []
    for t, value in enumerate(series):
        if accepted[t]:
            out.append(value)
            continue
        i = bisect.bisect(kept, t)
        if i == 0:
            out.append(series[kept[0]])
        elif i == len(kept):
            out.append(series[kept[-1]])
        else:
            a, b = kept[i - 1], kept[i]
            u, v = series[a], series[b]
            out.append(u + (v - u) * ((t - a) / (b - a)))
    return out
