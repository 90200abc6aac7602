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
    Frames that share their sets of bound weights are solved together with
    one small matrix factorisation. Any frame that does not settle (this has
    not been seen, but the method gives no guarantee) or whose sub-problem is
    singular is handed to ``scipy.optimize.lsq_linear(method="bvls")``, so
    the answer is always the optimum.

Missing coordinates (NaN) are left out of the fit of their frame: such frames
get their own ``G`` and ``c`` built from the coordinates that are there.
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
_PDAS_ROUNDS = 8  # primal-dual rounds before the monotone method takes over
_ACTIVE_SET_STEPS = 200
_CHUNK = 8192  # rows per batched product in _solve_sets


def _check(frames: np.ndarray, rig: Rig) -> np.ndarray:
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim != 3 or frames.shape[1:] != (N_FACE, 3):
        hint = " (use mocap.face for the 53 face markers)" if frames.shape[1:2] == (55,) else ""
        raise ValueError(
            f"solve: frames must have shape (T, {N_FACE}, 3), got {frames.shape}{hint}"
        )
    empty = np.isnan(frames).reshape(len(frames), -1).all(axis=1)
    if empty.any():
        raise ValueError(
            f"solve: frame {int(np.flatnonzero(empty)[0])} has no known coordinate; nothing to fit"
        )
    return frames


def _normal_equations(
    frames: np.ndarray, rig: Rig
) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray]], np.ndarray, np.ndarray]:
    """Group frames by their pattern of known coordinates and build ``G`` and ``c`` for each group.

    Returns a list of ``(rows, G, C)`` (frame indices, ``(14, 14)``, ``(n, 14)``),
    the basis ``A`` and the offsets ``b`` ``(T, 159)`` with NaN kept.
    """
    a = rig.basis
    b = frames.reshape(len(frames), -1) - rig.neutral.reshape(-1)
    known = ~np.isnan(b)
    if known.all():
        return [(np.arange(len(b)), a.T @ a, b @ a)], a, b
    patterns, inverse = np.unique(known, axis=0, return_inverse=True)
    groups = []
    for p, mask in enumerate(patterns):
        rows = np.flatnonzero(inverse.ravel() == p)
        ak = a[mask]
        groups.append((rows, ak.T @ ak, b[np.ix_(rows, np.flatnonzero(mask))] @ ak))
    return groups, a, b


def _kkt_fails(w: np.ndarray, g: np.ndarray, tol: float) -> np.ndarray:
    """Per row: does ``w`` break the optimality (KKT) conditions on the box [0, 1]?

    A weight must lie in the box; one strictly inside needs a zero gradient
    ``g = G w - c``, one at 0 a gradient >= 0, one at 1 a gradient <= 0
    (all up to ``tol``).
    """
    outside = (w < -1e-12) | (w > 1.0 + 1e-12)
    at_low, at_high = np.abs(w) <= 1e-12, np.abs(w - 1.0) <= 1e-12
    inside = ~(at_low | at_high | outside)
    dual = (inside & (np.abs(g) > tol)) | (at_low & (g < -tol)) | (at_high & (g > tol))
    return (outside | dual).any(axis=1)


def _masked_systems(gram: np.ndarray, free: np.ndarray) -> np.ndarray:
    """``(u, k, k)``: ``G`` restricted to each row's free weights, identity on the fixed ones."""
    k = gram.shape[0]
    system = np.where(free[:, :, None] & free[:, None, :], gram, 0.0)
    return system + np.eye(k) * (~free)[:, :, None]


class _Inverses:
    """Inverses of the masked systems of one ``G``, one per pair of sets, kept across rounds.

    ``table[i]`` is the inverse for the pair of sets registered as ``i`` (zeros,
    with ``singular[i]`` set, when that sub-problem is singular).
    """

    def __init__(self, gram: np.ndarray) -> None:
        k = len(gram)
        self.gram = gram
        self.index: dict[int, int] = {}
        self.table = np.zeros((0, k, k))
        self.singular = np.zeros(0, dtype=bool)

    def lookup(self, keys: list[int], free: np.ndarray) -> np.ndarray:
        """Table rows for ``keys`` (with their ``free`` masks), inverting the new ones in one batch."""
        new = [u for u, key in enumerate(keys) if key not in self.index]
        if new:
            systems = _masked_systems(self.gram, free[new])
            bad = np.zeros(len(new), dtype=bool)
            try:
                inverses = np.linalg.inv(systems)
            except np.linalg.LinAlgError:
                inverses = np.zeros_like(systems)
                for j, system in enumerate(systems):
                    try:
                        inverses[j] = np.linalg.inv(system)
                    except np.linalg.LinAlgError:
                        bad[j] = True
            first = len(self.table)
            self.table = np.concatenate([self.table, inverses])
            self.singular = np.concatenate([self.singular, bad])
            self.index.update((keys[u], first + j) for j, u in enumerate(new))
        return np.array([self.index[key] for key in keys], dtype=np.intp)


def _solve_sets(
    c: np.ndarray, low: np.ndarray, high: np.ndarray, inverses: _Inverses
) -> tuple[np.ndarray, np.ndarray]:
    """Solve every row with its low/high weights fixed and the rest free.

    Each distinct pair of sets needs one inverse of its masked system
    (:class:`_Inverses` keeps them); every row is then one small product.
    Returns the weights and a mask of rows whose free sub-problem was singular.
    """
    n, k = c.shape
    fixed = np.where(high, 1.0, 0.0)
    free = ~(low | high)
    rhs = np.where(free, c - fixed @ inverses.gram, 0.0)  # weights fixed at 1 move to the right
    bits = 1 << np.arange(k, dtype=np.int64)
    keys = (low.astype(np.int64) @ bits) | ((high.astype(np.int64) @ bits) << k)
    unique, first, group = np.unique(keys, return_index=True, return_inverse=True)
    rows_of = inverses.lookup(unique.tolist(), free[first])[group.ravel()]
    solved = np.empty((n, k))
    for lo in range(0, n, _CHUNK):  # chunks keep the gathered inverses small
        part = slice(lo, lo + _CHUNK)
        solved[part] = np.matmul(rhs[part][:, None, :], inverses.table[rows_of[part]])[:, 0]
    return np.where(free, solved, fixed), inverses.singular[rows_of]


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
    diag = np.diag(gram).copy()
    diag[diag <= 0] = 1.0
    if guess is None:
        try:
            guess = np.clip(np.linalg.solve(gram, c.T).T, 0.0, 1.0)
        except np.linalg.LinAlgError:
            guess = np.zeros((n, k))
    low, high = guess <= 0.0, guess >= 1.0
    w, singular = _solve_sets(c, low, high, inverses)
    unsettled = singular.copy()
    pending = np.flatnonzero(~singular)
    for _ in range(_PDAS_ROUNDS):
        wp = w[pending]
        g = wp @ gram - c[pending]
        bad = _kkt_fails(wp, g, tol)
        pending, g, wp = pending[bad], g[bad], wp[bad]
        if len(pending) == 0:
            break
        # A projected Newton step per coordinate decides the next sets.
        z = wp - g / diag
        new_low, new_high = z <= 0.0, z >= 1.0
        # sets that repeat yet still fail: leave those rows to the monotone method
        same = (new_low == low[pending]).all(axis=1) & (new_high == high[pending]).all(axis=1)
        unsettled[pending[same]] = True
        pending, new_low, new_high = pending[~same], new_low[~same], new_high[~same]
        low[pending], high[pending] = new_low, new_high
        solved, singular = _solve_sets(c[pending], new_low, new_high, inverses)
        w[pending] = solved
        unsettled[pending[singular]] = True
        pending = pending[~singular]
    else:
        unsettled[pending] = True
    rest = np.flatnonzero(unsettled)
    if len(rest):
        w[rest], left = _primal_active_set(gram, c[rest], w[rest], tol, _ACTIVE_SET_STEPS, inverses)
        unsettled[:] = False
        unsettled[rest[left]] = True
    return np.clip(w, 0.0, 1.0), unsettled


def _exact_with_warm_start(
    gram: np.ndarray, c: np.ndarray, stride: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_box_qp_exact` for a sequence of frames, warm-started from a subsample.

    Neighbouring frames of a performance mostly hold the same weights at 0
    and at 1, so every ``stride``-th frame is solved first and its sets seed
    the frames around it; most then settle in the first round.
    """
    n = len(c)
    if n < 4 * stride:
        return _box_qp_exact(gram, c)
    pick = np.arange(0, n, stride)
    inverses = _Inverses(gram)
    seed, _ = _box_qp_exact(gram, c[pick], inverses=inverses)  # a guess: unsettled rows do no harm
    nearest = np.minimum(np.round(np.arange(n) / stride).astype(np.intp), len(pick) - 1)
    return _box_qp_exact(gram, c, guess=seed[nearest], inverses=inverses)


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


def _reference(a: np.ndarray, b_row: np.ndarray) -> np.ndarray:
    """One frame by ``scipy.optimize.lsq_linear`` (BVLS), leaving out missing coordinates."""
    known = ~np.isnan(b_row)
    return lsq_linear(a[known], b_row[known], bounds=(0.0, 1.0), method="bvls").x


def solve(
    frames: np.ndarray,
    rig: Rig,
    method: str = "exact",
    *,
    start: float = HILL_CLIMB_START,
    stop: float = HILL_CLIMB_STOP,
) -> np.ndarray:
    """Blendshape weights ``(T, 14)`` in [0, 1] for frames ``(T, 53, 3)`` of face markers.

    Args:
        frames: marker positions in mm, NaN where a coordinate is missing
            (left out of that frame's fit).
        rig: the marker-space rig to fit.
        method: ``"exact"`` (the global optimum) or ``"hill_climb"`` (the thesis's method).
        start, stop: first and last step of the hill climber.
    """
    if method not in METHODS:
        raise ValueError(f"solve: method must be one of {METHODS}, got {method!r}")
    if method == "hill_climb" and not 0 < stop <= start <= 1:
        raise ValueError(f"solve: need 0 < stop <= start <= 1, got start={start}, stop={stop}")
    frames = _check(frames, rig)
    groups, a, b = _normal_equations(frames, rig)
    weights = np.empty((len(frames), a.shape[1]))
    for rows, gram, c in groups:
        if method == "hill_climb":
            weights[rows] = _hill_climb(gram, c, start, stop)
            continue
        w, unsettled = _exact_with_warm_start(gram, c)
        for i in np.flatnonzero(unsettled):
            w[i] = _reference(a, b[rows[i]])
        weights[rows] = w
    return weights


def fit_cost(frames: np.ndarray, rig: Rig, weights: np.ndarray) -> np.ndarray:
    """``(T,)`` squared marker error ``E(w)`` (mm^2) of each frame's fit, missing coordinates left out."""
    frames = _check(frames, rig)
    residual = frames - rig.reconstruct(weights)
    return np.nansum(residual.reshape(len(frames), -1) ** 2, axis=1)
