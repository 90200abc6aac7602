"""The blendshape solve of the thesis's section 5.1: weights for every captured frame.

For one frame ``m`` (the 53 face markers, 159 numbers) and a rig
(:class:`~retarget_lib.rig.Rig`: ``neutral`` plus ``deltas``), the solve finds
the weights ``w`` in [0, 1]^14 that minimise the squared marker error

    E(w) = || m - (neutral + w @ deltas) ||^2 .

With ``A`` the ``(159, 14)`` matrix of deltas and ``b = m - neutral`` this is
box-constrained linear least squares, a convex problem with one optimum.
Writing ``G = A^T A`` and ``c = A^T b``, ``E(w) = w^T G w - 2 c^T w + b^T b``,
so every method here works on ``G`` and ``c`` and never touches the 159
numbers again.

Two methods:

``"hill_climb"``
    The thesis's method: best-improvement hill climbing. From ``w = 0``, try
    moving each weight up or down by a step (clipped to [0, 1]), take the
    single move that lowers ``E`` most, and repeat; when no move helps, halve
    the step. The thesis gives neither the steps nor the stopping rule; here
    the step starts at ``0.1`` and the climb stops when it falls below
    ``0.001`` (:data:`HILL_CLIMB_START`, :data:`HILL_CLIMB_STOP`). Each move
    changes ``E`` by ``2 d g_j + d^2 G_jj`` (``g = G w - c``), so all candidate
    moves of all frames are scored at once.

``"exact"``
    The global optimum, batched over frames with a primal-dual active-set
    method: guess which weights sit at 0, which at 1 and which are free; solve
    the free ones exactly with the others fixed; move weights between the sets
    where the optimality (KKT) conditions fail; repeat until nothing moves.
    Each distinct pair of sets costs one inverse of ``G`` restricted to its
    free weights, kept for every later frame and round that meets it. The
    few frames on which the primal-dual rounds cycle are finished by the
    classic monotone active-set method. Any frame that still does not settle
    (this has not been seen, but the methods give no guarantee) or whose
    sub-problem is singular is handed to
    ``scipy.optimize.lsq_linear(method="bvls")``, so the answer is always
    the optimum.

Missing coordinates (NaN) are left out of the fit of their frame: such frames
get their own ``G`` and ``c`` built from the coordinates that are there.

The same solve serves rigs of other sizes, such as the face model's 53
ARKit-style controls (``retarget solve --shapes arkit``). Past
:data:`_CACHED_MAX` weights the primal-dual rounds solve each frame's free
block directly instead of keeping inverses (:func:`_box_qp_dense`), and any
frame they do not settle goes to BVLS. ``ridge`` adds ``lambda |w|^2`` to
``E(w)``, that is ``lambda`` to the diagonal of ``G``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

from .rig import N_FACE, Rig

METHODS = ("exact", "hill_climb")
HILL_CLIMB_START = 0.1
"""First step of the hill climber (weight units)."""
HILL_CLIMB_STOP = 1e-3
"""The hill climber stops once its step would fall below this."""
_PDAS_ROUNDS = 12  # primal-dual rounds before the monotone method takes over
_ACTIVE_SET_STEPS = 200
_EDGE = 1e-12  # a weight this close to a bound (after a Newton step) is held at it
_CHUNK = 4096  # rows per gathered block in _solve_sets
_CACHED_MAX = 16  # up to this many weights, inverses are kept per pair of sets (keys below 2^53)
_DENSE_CHUNK = 1024  # rows per batch of direct solves for larger rigs


def _check(frames: np.ndarray, rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    """``frames`` as float64 ``(T, 53, 3)`` and the rows that miss a coordinate; errors name the problem."""
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim != 3 or frames.shape[1:] != (N_FACE, 3):
        hint = " (use mocap.face for the 53 face markers)" if frames.shape[1:2] == (55,) else ""
        raise ValueError(
            f"solve: frames must have shape (T, {N_FACE}, 3), got {frames.shape}{hint}"
        )
    gaps = np.flatnonzero(np.isnan(frames.reshape(len(frames), 3 * N_FACE).sum(axis=1)))
    empty = np.isnan(frames[gaps]).all(axis=(1, 2))
    if empty.any():
        raise ValueError(
            f"solve: frame {int(gaps[np.flatnonzero(empty)[0]])} has no known coordinate; "
            "nothing to fit"
        )
    return frames, gaps


def _normal_equations(
    frames: np.ndarray, gaps: np.ndarray, rig: Rig
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Group frames by their pattern of known coordinates and build ``G`` and ``c`` for each group.

    ``gaps`` are the frames that miss a coordinate (:func:`_check`). Returns
    a list of ``(rows, G, C, known)``: frame indices, ``(14, 14)``, ``(n, 14)``
    and the mask of known coordinates ``(159,)`` the group shares.
    """
    a = rig.basis
    flat = frames.reshape(len(frames), 3 * N_FACE)
    neutral = rig.neutral.reshape(-1)
    complete = np.setdiff1d(np.arange(len(flat)), gaps, assume_unique=True)
    groups = []
    if len(complete):
        c = (flat if len(gaps) == 0 else flat[complete]) @ a - neutral @ a
        groups.append((complete, a.T @ a, c, np.ones(len(neutral), dtype=bool)))
    if len(gaps) == 0:
        return groups
    known = ~np.isnan(flat[gaps])
    patterns, inverse = np.unique(known, axis=0, return_inverse=True)
    for p, mask in enumerate(patterns):
        rows = gaps[inverse.ravel() == p]
        ak = a[mask]
        groups.append((rows, ak.T @ ak, (flat[np.ix_(rows, mask)] - neutral[mask]) @ ak, mask))
    return groups


class _Inverses:
    """Inverses of ``G`` restricted to the free weights, one per pair of sets, kept across rounds.

    A pair of sets (the weights held at 0, those held at 1) is known by its
    key (:func:`_set_keys`); ``keys`` holds the registered ones in sorted
    order with the slot of each. An inverse is stored compactly, only the
    block of its ``m`` free weights, in ``blocks[m][slot]``; ``index[m][slot]``
    holds those weights' positions and ``singular[m][slot]`` marks a
    singular sub-problem (stored as zeros).
    """

    def __init__(self, gram: np.ndarray) -> None:
        k = len(gram)
        self.gram = gram
        self.keys = np.zeros(0, dtype=np.int64)
        self.slots = np.zeros(0, dtype=np.intp)
        self.blocks = [np.zeros((0, m, m)) for m in range(k + 1)]
        self.index = [np.zeros((0, m), dtype=np.intp) for m in range(k + 1)]
        self.singular = [np.zeros(0, dtype=bool) for _ in range(k + 1)]
        self.used = [0] * (k + 1)

    def _store(self, m: int, inverses: np.ndarray, index: np.ndarray, bad: np.ndarray) -> int:
        """Append ``inverses`` of size ``m`` (growing the store geometrically); returns the first slot."""
        first, need = self.used[m], self.used[m] + len(inverses)
        if need > len(self.blocks[m]):
            grow = max(need, 2 * len(self.blocks[m]), 64)
            self.blocks[m] = np.resize(self.blocks[m], (grow, m, m))
            self.index[m] = np.resize(self.index[m], (grow, m))
            self.singular[m] = np.resize(self.singular[m], grow)
        self.blocks[m][first:need] = inverses
        self.index[m][first:need] = index
        self.singular[m][first:need] = bad
        self.used[m] = need
        return first

    def _register(self, keys: np.ndarray, free: np.ndarray) -> None:
        """Invert the free blocks of new ``keys`` (distinct), batched by their size."""
        sizes = free.sum(axis=1)
        slots = np.empty(len(keys), dtype=np.intp)
        for m in np.unique(sizes).tolist():
            these = np.flatnonzero(sizes == m)
            index = np.nonzero(free[these])[1].reshape(len(these), m)
            systems = self.gram[index[:, :, None], index[:, None, :]]
            bad = np.zeros(len(these), dtype=bool)
            try:
                inverses = np.linalg.inv(systems)
            except np.linalg.LinAlgError:
                inverses = np.zeros_like(systems)
                for j, system in enumerate(systems):
                    try:
                        inverses[j] = np.linalg.inv(system)
                    except np.linalg.LinAlgError:
                        bad[j] = True
            # a block singular up to rounding inverts without an error, into nonsense: an
            # inverse that does not give back the identity counts as singular
            off = np.abs(inverses @ systems - np.eye(m)).max(axis=(1, 2), initial=0.0)
            bad |= ~(off < 1e-6)
            inverses[bad] = 0.0
            slots[these] = self._store(m, inverses, index, bad) + np.arange(len(these))
        keys, slots = np.concatenate([self.keys, keys]), np.concatenate([self.slots, slots])
        order = np.argsort(keys)
        self.keys, self.slots = keys[order], slots[order]

    def lookup(self, keys: np.ndarray, free: np.ndarray) -> np.ndarray:
        """The slot of each of the distinct ``keys`` (with its ``free`` mask); new ones are inverted."""
        at = np.searchsorted(self.keys, keys)
        known = at < len(self.keys)
        known[known] = self.keys[at[known]] == keys[known]
        if not known.all():
            self._register(keys[~known], free[~known])
            at = np.searchsorted(self.keys, keys)
        return self.slots[at]


def _set_keys(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """One integer per row naming its pair of sets, in order of the number ``m`` of free weights.

    Weight ``j`` adds ``3^j`` when held at 0 and ``2 * 3^j`` when held at 1,
    and the row adds ``m * 3^k``, so that sorting the keys groups the rows by
    ``m`` (computed as one product per set; exact in float64, below 2^27).
    """
    k = low.shape[1]
    base, top = 3.0 ** np.arange(k), 3.0**k
    return (low @ (base - top) + high @ (2.0 * base - top) + k * top).astype(np.int64)


def _solve_sets(
    c: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    inverses: _Inverses,
    keys: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Solve every row with its low/high weights fixed and the rest free.

    Each distinct pair of sets needs one inverse of its free block
    (:class:`_Inverses` keeps them); every row is then one small product,
    done in batches of rows with the same number of free weights.
    ``keys`` are the rows' :func:`_set_keys` where the caller has them.
    Returns the weights and a mask of rows whose free sub-problem was singular.
    """
    n, k = c.shape
    # the fixed weights, the free ones filled in below (C order: written through ravel())
    solved = np.ascontiguousarray(high, dtype=np.float64)
    pinned = np.flatnonzero(high.any(axis=1))
    rhs = c.copy() if len(pinned) else np.ascontiguousarray(c)
    rhs[pinned] -= solved[pinned] @ inverses.gram  # weights fixed at 1 move to the right-hand side
    keys = _set_keys(low, high) if keys is None else keys
    order = np.argsort(keys)  # rows grouped by their number of free weights, then by sets
    ordered = keys[order]
    starts = np.flatnonzero(np.concatenate([[True], ordered[1:] != ordered[:-1]]))
    first = order[starts]
    slots = np.repeat(
        inverses.lookup(ordered[starts], ~(low[first] | high[first])), np.diff(starts, append=n)
    )
    # rows with m free weights: ends[m]:ends[m + 1] (their keys start at m * 3^k)
    ends = np.searchsorted(ordered, np.arange(k + 2) * 3**k)
    singular = np.zeros(n, dtype=bool)
    for m in range(1, k + 1):
        for lo in range(ends[m], ends[m + 1], _CHUNK):  # chunks keep the gathered blocks small
            at = slice(lo, min(lo + _CHUNK, ends[m + 1]))
            part, slot = order[at], slots[at]
            singular[part] = inverses.singular[m][slot]
            flat = (part[:, None] * k + inverses.index[m][slot]).ravel()  # the free entries
            right = rhs.ravel()[flat].reshape(-1, m)
            solved.ravel()[flat] = np.einsum("ni,nij->nj", right, inverses.blocks[m][slot]).ravel()
    return solved, singular


def _primal_active_set(
    gram: np.ndarray,
    c: np.ndarray,
    w: np.ndarray,
    tol: float,
    max_steps: int,
    inverses: _Inverses,
) -> tuple[np.ndarray, np.ndarray]:
    """Finish rows with the classic (primal, feasible, monotone) active-set method.

    Starting from a feasible ``w``, each step solves for the free weights, walks
    towards that solution until a weight hits a bound (which then joins the
    fixed set), or, at the sub-problem's optimum, frees the fixed weight whose
    gradient points most into the box. The objective never increases, so the
    method cannot cycle. Returns the weights and the rows still not optimal
    after ``max_steps`` (for the reference solver).
    """
    n = len(c)
    w = np.clip(w, 0.0, 1.0)
    low, high = w <= 0.0, w >= 1.0
    w[low], w[high] = 0.0, 1.0
    todo = np.arange(n)
    left = np.zeros(n, dtype=bool)
    for _ in range(max_steps):
        if len(todo) == 0:
            break
        wt, lo, hi = w[todo], low[todo], high[todo]
        target, singular = _solve_sets(c[todo], lo, hi, inverses)
        step = target - wt
        moving = np.abs(step).max(axis=1) > 1e-13
        # rows at their sub-problem optimum: optimal, or free the worst fixed weight
        g = wt @ gram - c[todo]
        pull = np.where(lo, -g, 0.0) + np.where(hi, g, 0.0)  # > 0: the bound holds the weight back
        worst = pull.argmax(axis=1)
        stalled = ~moving
        done = stalled & (pull.max(axis=1) <= tol)
        release = stalled & ~done
        r = np.flatnonzero(release)
        lo[r, worst[r]] = False
        hi[r, worst[r]] = False
        # moving rows: longest step that stays in the box
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(step < 0, -wt / step, np.where(step > 0, (1.0 - wt) / step, np.inf))
        room = np.where(lo | hi, np.inf, room)
        alpha = np.minimum(room.min(axis=1), 1.0)
        blocker = room.argmin(axis=1)
        m = np.flatnonzero(moving)
        wt[m] += alpha[m, None] * step[m]
        hit = m[alpha[m] < 1.0]
        wt[hit, blocker[hit]] = np.where(step[hit, blocker[hit]] < 0, 0.0, 1.0)
        lo[hit, blocker[hit]] = step[hit, blocker[hit]] < 0
        hi[hit, blocker[hit]] = step[hit, blocker[hit]] > 0
        w[todo], low[todo], high[todo] = np.clip(wt, 0.0, 1.0), lo, hi
        left[todo[singular]] = True
        todo = todo[~(done | singular)]
    left[todo] = True
    return w, left


def _start(
    gram: np.ndarray, c: np.ndarray, guess: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """The diagonal of ``G`` for the Newton steps (zeros as 1) and the first guess of the rounds.

    Without a ``guess``, the clipped unconstrained solution (zeros where ``G`` is singular).
    """
    diag = np.diag(gram).copy()
    diag[diag <= 0] = 1.0
    if guess is None:
        try:
            guess = np.clip(np.linalg.solve(gram, c.T).T, 0.0, 1.0)
        except np.linalg.LinAlgError:
            guess = np.zeros(c.shape)
    return diag, guess


def _box_qp_exact(
    gram: np.ndarray,
    c: np.ndarray,
    guess: np.ndarray | None = None,
    inverses: _Inverses | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Minimise ``w^T G w - 2 c^T w`` over [0, 1]^k for every row of ``c``.

    ``guess`` (``(n, k)`` weights, e.g. the solution of a nearby frame) gives
    the first sets of weights held at 0 and at 1; without it the first sets
    come from the clipped unconstrained solution. Returns the weights and a
    mask of rows that the active-set iterations could not settle (to be
    finished by a reference solver). ``inverses`` shares the inverted
    sub-problems between calls with the same ``G``.
    """
    n, k = c.shape
    inverses = _Inverses(gram) if inverses is None else inverses
    scale = max(1.0, float(np.abs(c).max(initial=0.0)), float(np.abs(gram).max()))
    tol = 1e-10 * scale
    diag, guess = _start(gram, c, guess)
    w = np.empty((n, k))
    unsettled = np.zeros(n, dtype=bool)
    # The state of the rows not yet settled, kept compact: their row numbers and sets.
    todo, ct, low, high = np.arange(n), c, guess <= 0.0, guess >= 1.0
    keys = _set_keys(low, high)
    for round_ in range(_PDAS_ROUNDS + 1):
        wt, singular = _solve_sets(ct, low, high, inverses, keys)
        w[todo] = wt  # the settled rows' answer; the others' start for the monotone method
        unsettled[todo[singular]] = True
        # A projected Newton step per coordinate gives the next sets. Sets that
        # stay the same are the optimality (KKT) conditions: free weights inside
        # the box, those at 0 with a gradient >= 0, those at 1 with one <= 0.
        z = wt - (wt @ gram - ct) / diag
        new_low, new_high = z <= _EDGE, z >= 1.0 - _EDGE
        new_keys = _set_keys(new_low, new_high)
        bad = (new_keys != keys) & ~singular
        if round_ == _PDAS_ROUNDS or not bad.any():
            unsettled[todo[bad]] = True  # the rows on which the rounds cycle
            break
        todo, ct, low, high, keys = todo[bad], ct[bad], new_low[bad], new_high[bad], new_keys[bad]
    rest = np.flatnonzero(unsettled)
    if len(rest):
        w[rest], left = _primal_active_set(gram, c[rest], w[rest], tol, _ACTIVE_SET_STEPS, inverses)
        unsettled[:] = False
        unsettled[rest[left]] = True
    return np.clip(w, 0.0, 1.0), unsettled


def _exact_with_warm_start(
    gram: np.ndarray, c: np.ndarray, stride: int = 8, inverses: _Inverses | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_box_qp_exact` (or :func:`_box_qp_dense`) for a sequence of frames, warm-started.

    Every ``stride``-th frame is solved first (recursively, warm-started the
    same way) and its sets of weights at 0 and at 1 seed the frames around
    it. Near-zero weights flicker from frame to frame, so on the synthetic
    session only about a quarter of the frames settle in the first round
    from a neighbour's sets, but that is far more than the fraction under
    1 % that settle from the clipped unconstrained solution. A rig of more
    than :data:`_CACHED_MAX` weights goes to :func:`_box_qp_dense`.
    """
    n = len(c)
    if len(gram) <= _CACHED_MAX:
        inverses = _Inverses(gram) if inverses is None else inverses

    def qp(rows: np.ndarray, guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        if inverses is None:
            return _box_qp_dense(gram, rows, guess)
        return _box_qp_exact(gram, rows, guess, inverses)

    if n < 4 * stride:
        return qp(c)
    pick = np.arange(0, n, stride)
    seed, _ = _exact_with_warm_start(gram, c[pick], stride, inverses)  # unsettled rows do no harm
    nearest = np.minimum(np.round(np.arange(n) / stride).astype(np.intp), len(pick) - 1)
    return qp(c, seed[nearest])


def _hill_climb(gram: np.ndarray, c: np.ndarray, start: float, stop: float) -> np.ndarray:
    """Best-improvement hill climbing on ``w^T G w - 2 c^T w`` over [0, 1]^k, all rows at once."""
    n, k = c.shape
    w = np.zeros((n, k))
    g = -c.copy()  # gradient / 2 of the objective at w
    step = np.full(n, start)
    diag = np.diag(gram)
    active = np.arange(n)
    while len(active):
        wa, ga, sa = w[active], g[active], step[active][:, None]
        up = np.minimum(sa, 1.0 - wa)
        down = -np.minimum(sa, wa)
        gain_up = 2.0 * up * ga + up**2 * diag
        gain_down = 2.0 * down * ga + down**2 * diag
        gains = np.concatenate([gain_up, gain_down], axis=1)
        best = gains.argmin(axis=1)
        improve = gains[np.arange(len(active)), best] < 0.0
        rows = active[improve]
        j = best[improve] % k
        d = np.where(best[improve] < k, up[improve, j], down[improve, j])
        w[rows, j] += d
        g[rows] += d[:, None] * gram[j]
        stuck = active[~improve]
        step[stuck] *= 0.5
        active = np.concatenate([rows, stuck[step[stuck] >= stop]])
        active.sort()
    return np.clip(w, 0.0, 1.0)


def _box_qp_dense(
    gram: np.ndarray, c: np.ndarray, guess: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_box_qp_exact`'s primal-dual rounds for rigs of many weights, without the cache.

    With dozens of weights nearly every frame has its own pair of sets, so
    keeping an inverse per pair would cost memory for nothing: each round
    solves every row's free block directly (:func:`_solve_free`). ``guess``
    gives the first sets as in :func:`_box_qp_exact`. Rows on which the
    rounds cycle, or whose block is singular, come back unsettled (for the
    reference solver).
    """
    n, k = c.shape
    diag, guess = _start(gram, c, guess)
    w = np.empty((n, k))
    unsettled = np.zeros(n, dtype=bool)
    todo, low, high = np.arange(n), guess <= 0.0, guess >= 1.0
    for round_ in range(_PDAS_ROUNDS + 1):
        wt, singular = _solve_free(gram, c[todo], low, high)
        w[todo] = wt
        unsettled[todo[singular]] = True
        z = wt - (wt @ gram - c[todo]) / diag
        new_low, new_high = z <= _EDGE, z >= 1.0 - _EDGE
        bad = ((new_low != low) | (new_high != high)).any(axis=1) & ~singular
        if round_ == _PDAS_ROUNDS or not bad.any():
            unsettled[todo[bad]] = True
            break
        todo, low, high = todo[bad], new_low[bad], new_high[bad]
    return np.clip(w, 0.0, 1.0), unsettled


def _solve_free(
    gram: np.ndarray, c: np.ndarray, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every row's weights with its ``low`` ones at 0, ``high`` ones at 1 and the rest solved.

    Rows are grouped by their number ``m`` of free weights, and each group's
    ``m x m`` blocks of ``G`` are gathered and solved in batches. Returns
    the weights and a mask of rows whose block is singular.
    """
    n = len(c)
    out = np.ascontiguousarray(high, dtype=np.float64)
    free = ~(low | high)
    rhs = c - out @ gram  # the weights held at 1 move to the right-hand side
    sizes = free.sum(axis=1)
    singular = np.zeros(n, dtype=bool)
    for m in np.unique(sizes[sizes > 0]).tolist():
        group = np.flatnonzero(sizes == m)
        for lo in range(0, len(group), _DENSE_CHUNK):
            rows = group[lo : lo + _DENSE_CHUNK]
            index = np.nonzero(free[rows])[1].reshape(len(rows), m)
            systems = gram[index[:, :, None], index[:, None, :]]
            right = np.take_along_axis(rhs[rows], index, axis=1)
            try:
                x = np.linalg.solve(systems, right[:, :, None])[:, :, 0]
            except np.linalg.LinAlgError:
                x = np.zeros_like(right)
                for j, (system, b) in enumerate(zip(systems, right, strict=True)):
                    try:
                        x[j] = np.linalg.solve(system, b)
                    except np.linalg.LinAlgError:
                        singular[rows[j]] = True
            out[rows[:, None], index] = x
    return out, singular


def _reference(frame: np.ndarray, rig: Rig, known: np.ndarray, ridge: float = 0.0) -> np.ndarray:
    """One frame by ``scipy.optimize.lsq_linear`` (BVLS) on its ``known`` coordinates.

    ``ridge`` adds ``ridge * |w|^2`` as rows ``sqrt(ridge) * I`` below the rig's.
    """
    a = rig.basis[known]
    b = (frame.reshape(-1) - rig.neutral.reshape(-1))[known]
    if ridge > 0:
        a = np.vstack([a, np.sqrt(ridge) * np.eye(a.shape[1])])
        b = np.concatenate([b, np.zeros(a.shape[1])])
    return np.clip(lsq_linear(a, b, bounds=(0.0, 1.0), method="bvls").x, 0.0, 1.0)  # BVLS: ±1e-18


def solve(
    frames: np.ndarray,
    rig: Rig,
    method: str = "exact",
    *,
    start: float = HILL_CLIMB_START,
    stop: float = HILL_CLIMB_STOP,
    ridge: float = 0.0,
) -> np.ndarray:
    """Blendshape weights ``(T, K)`` in [0, 1] for frames ``(T, 53, 3)`` of face markers.

    Args:
        frames: marker positions in mm, NaN where a coordinate is missing
            (left out of that frame's fit).
        rig: the marker-space rig to fit (the thesis's 14 shapes, or any other number).
        method: ``"exact"`` (the global optimum) or ``"hill_climb"`` (the thesis's method).
        start, stop: first and last step of the hill climber.
        ridge: ``lambda`` (mm^2) of a penalty ``lambda * |w|^2`` added to ``E(w)``
            (0, the thesis's solve, by default). A rig with shapes that the
            markers barely tell apart needs it: it keeps such weights small
            instead of letting marker noise choose between them.
    """
    if method not in METHODS:
        raise ValueError(f"solve: method must be one of {METHODS}, got {method!r}")
    if method == "hill_climb" and not 0 < stop <= start <= 1:
        raise ValueError(f"solve: need 0 < stop <= start <= 1, got start={start}, stop={stop}")
    if not (np.isfinite(ridge) and ridge >= 0):
        raise ValueError(f"solve: ridge must be a finite number >= 0, got {ridge}")
    frames, gaps = _check(frames, rig)
    k = rig.basis.shape[1]
    weights = np.full((len(frames), k), np.nan)  # a frame no group covered would show as NaN
    for rows, gram, c, known in _normal_equations(frames, gaps, rig):
        gram = gram + ridge * np.eye(k) if ridge else gram
        if method == "hill_climb":
            weights[rows] = _hill_climb(gram, c, start, stop)
            continue
        w, unsettled = _exact_with_warm_start(gram, c)
        for i in np.flatnonzero(unsettled):
            w[i] = _reference(frames[rows[i]], rig, known, ridge)
        weights[rows] = w
    return weights


def fit_cost(frames: np.ndarray, rig: Rig, weights: np.ndarray) -> np.ndarray:
    """``(T,)`` squared marker error ``E(w)`` (mm^2) of each frame's fit, missing coordinates left out."""
    frames, _ = _check(frames, rig)
    residual = frames - rig.reconstruct(weights)
    return np.nansum(residual.reshape(len(frames), 3 * N_FACE) ** 2, axis=1)
