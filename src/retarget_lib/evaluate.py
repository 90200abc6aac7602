"""How good retargeted weights are: the thesis's cost, and what that cost cannot see.

**The cost** (sections 5 and 6.1 of the thesis): predicted weights are turned
back into marker positions through the rig, and the Euclidean distance from
each reconstructed marker to the captured one is summed, over the frames of a
test sequence and over the markers of a region (eyes, brows and mouth of
Table 1) or of the whole face (all 53 markers, the "total"). Lower is better;
the unit is mm summed over marker-frames, so the numbers grow with the length
of the sequence. :func:`marker_distances` gives the per-frame, per-marker
distances, :func:`cost` their sums by region, and :func:`cost_table` one row
per expression plus the total row, the layout of the thesis's Tables 3 and 6.

**Faults by eye.** The thesis noticed two faults by eye: solved weights *shake* (section 5.1,
eyelids, mouth and brows tremble from frame to frame) and the eyes close *out
of step* (one eye half closed while the other is open). Both are measured
here so that the solve, the RBFN and the RNN can be compared on them:

* :func:`jitter`: the mean absolute second difference of each weight,
  ``|w[t+1] - 2 w[t] + w[t-1]|``. Smooth motion has small second differences
  whatever its speed; frame-to-frame trembling has large ones.
* :func:`eye_asymmetry`: left minus right eye-closed weight, per frame.

:func:`plateau_length` and :func:`jump_share` describe the stepwise output of
a classifier (weights that sit still, then jump).

On synthetic data the true weights are known, so :func:`weight_error` compares
any estimate with them directly.

**Comparing settings.** :func:`paired_difference` compares the fold costs of
two settings run on the same folds (a paired t over the folds).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .markers import BLENDSHAPES, EXPRESSIONS, FACE_MARKERS, REGIONS, marker_index
from .rig import Rig

COST_REGIONS: tuple[str, ...] = ("eyes", "brows", "mouth", "total")
"""The columns of the thesis's cost tables: three regions of Table 1 and the whole face."""

_REGION_ROWS = {
    **{r: marker_index(REGIONS[r]) for r in COST_REGIONS[:-1]},
    "total": np.arange(len(FACE_MARKERS)),
}

_LEFT_EYE = BLENDSHAPES.index("left_eye_closed")
_RIGHT_EYE = BLENDSHAPES.index("right_eye_closed")


def _weights(weights: np.ndarray, name: str = "weights") -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != len(BLENDSHAPES):
        raise ValueError(f"{name} must have shape (T, {len(BLENDSHAPES)}), got {w.shape}")
    return w


def jitter(weights: np.ndarray) -> np.ndarray:
    """``(14,)``: the mean absolute second difference of each blendshape weight over time."""
    w = _weights(weights)
    if len(w) < 3:
        raise ValueError(f"jitter needs at least 3 frames, got {len(w)}")
    return np.abs(np.diff(w, n=2, axis=0)).mean(axis=0)


def eye_asymmetry(weights: np.ndarray) -> np.ndarray:
    """``(T,)``: left minus right eye-closed weight (0 when both eyes move together)."""
    w = _weights(weights)
    return w[:, _LEFT_EYE] - w[:, _RIGHT_EYE]


def weight_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``(14,)``: the mean absolute difference between estimated and true weights, per blendshape."""
    e, t = _weights(estimate, "estimate"), _weights(truth, "truth")
    if e.shape != t.shape:
        raise ValueError(
            f"estimate and truth must have the same shape, got {e.shape} and {t.shape}"
        )
    return np.abs(e - t).mean(axis=0)


def marker_distances(weights: np.ndarray, frames: np.ndarray, rig: Rig) -> np.ndarray:
    """``(T, 53)``: the distance (mm) from each rig-reconstructed marker to the captured one.

    Args:
        weights: ``(T, 14)`` predicted blendshape weights.
        frames: ``(T, 53, 3)`` the captured (cleaned) face markers of the same frames.
        rig: the rig that turns weights back into marker positions.
    """
    w = _weights(weights)
    f = np.asarray(frames, dtype=np.float64)
    if f.shape != (len(w), len(FACE_MARKERS), 3):
        raise ValueError(
            f"frames must have shape ({len(w)}, {len(FACE_MARKERS)}, 3) to match the weights, "
            f"got {f.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(f).reshape(len(f), -1).all(axis=1))
    if len(bad):
        raise ValueError(
            f"frames has missing or infinite coordinates in {len(bad)} frames (first: {bad[0]}); "
            "clean the motion capture before computing the cost"
        )
    return np.linalg.norm(rig.reconstruct(w) - f, axis=2)


def cost(weights: np.ndarray, frames: np.ndarray, rig: Rig) -> dict[str, float]:
    """The thesis's cost of one sequence: summed marker distances per region of ``COST_REGIONS``."""
    d = marker_distances(weights, frames, rig)
    return {r: float(d[:, rows].sum()) for r, rows in _REGION_ROWS.items()}


def cost_table(
    weights: Mapping[str, np.ndarray], frames: Mapping[str, np.ndarray], rig: Rig
) -> dict[str, dict[str, float]]:
    """The cost of each expression's sequence and their sum, as ``table[row][region]``.

    ``weights`` and ``frames`` map each expression (in ``EXPRESSIONS`` order when
    present, then any others as given) to its predicted weights and captured
    frames; the rows are those expressions and ``"total"``, the columns
    ``COST_REGIONS``.
    """
    if set(weights) != set(frames):
        raise ValueError(
            f"weights and frames must cover the same sequences, got {sorted(weights)} and {sorted(frames)}"
        )
    order = [e for e in EXPRESSIONS if e in weights] + [e for e in weights if e not in EXPRESSIONS]
    if "total" in order:
        raise ValueError("'total' is the name of the sum row; name the sequences otherwise")
    table = {e: cost(weights[e], frames[e], rig) for e in order}
    table["total"] = {r: sum(table[e][r] for e in order) for r in COST_REGIONS}
    return table


def plateau_length(weights: np.ndarray) -> np.ndarray:
    """``(14,)``: the mean length, in frames, of runs over which a weight does not change at all.

    Section 4.2 of the thesis describes RNN output that "is the same for a
    couple of frames" and then jumps; this measures the first half of that.
    Continuous estimates (the solve, the RBFN) give runs of about 1 frame.
    """
    w = _weights(weights)
    if len(w) < 2:
        raise ValueError(f"plateau_length needs at least 2 frames, got {len(w)}")
    changes = (np.diff(w, axis=0) != 0).sum(axis=0)
    return len(w) / (changes + 1)


def jump_share(weights: np.ndarray, threshold: float = 0.1) -> np.ndarray:
    """``(14,)``: the share of frame-to-frame steps larger than ``threshold`` (the other half)."""
    w = _weights(weights)
    if len(w) < 2:
        raise ValueError(f"jump_share needs at least 2 frames, got {len(w)}")
    return (np.abs(np.diff(w, axis=0)) > threshold).mean(axis=0)


@dataclass(frozen=True)
class PairedDifference:
    """Fold-by-fold comparison of two settings run on the same folds.

    Attributes:
        mean: mean over the folds of ``a - b`` (negative: ``a`` costs less).
        t: the paired t statistic, ``mean / (sd / sqrt(n))``; about 2.8 or more
            in size is significant at 5 % (two-sided) for five folds.
        wins: in how many folds ``a`` costs less than ``b``.
        n: number of folds.
    """

    mean: float
    t: float
    wins: int
    n: int


def paired_difference(a: Sequence[float], b: Sequence[float]) -> PairedDifference:
    """Compare per-fold costs ``a`` and ``b`` (same folds, same order)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1 or len(x) < 2:
        raise ValueError(
            f"paired_difference: need two equal-length lists of >= 2 folds, got {x.shape} and {y.shape}"
        )
    d = x - y
    sd = d.std(ddof=1)
    if sd == 0:  # every fold differs by the same amount: no spread to divide by
        t = 0.0 if d.mean() == 0 else float(np.copysign(np.inf, d.mean()))
    else:
        t = d.mean() / (sd / np.sqrt(len(d)))
    return PairedDifference(float(d.mean()), float(t), int((d < 0).sum()), len(d))
