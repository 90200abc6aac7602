"""The thesis's cost (sections 5 and 6.1): how far the rig's reconstruction lands from the capture.

Predicted weights are turned back into marker positions through the rig, and
the Euclidean distance from each reconstructed marker to the captured one is
summed, over the frames of a test sequence and over the markers of a region
(eyes, brows and mouth of Table 1) or of the whole face (all 53 markers, the
"total"). Lower is better; the unit is mm summed over marker-frames, so the
numbers grow with the length of the sequence. :func:`marker_distances` gives
the per-frame, per-marker distances, :func:`cost` their sums by region, and
:func:`cost_table` one row per expression plus the total row, the layout of
the thesis's Tables 3 and 6.

The cross-validation runner scores every fold with :func:`cost`, so a change
here that changes a cost must bump :data:`retarget_lib.experiments.RESULTS_VERSION`;
the other measures of :mod:`retarget_lib.evaluate` do not touch a record.
:mod:`retarget_lib.evaluate` re-exports everything here.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .markers import BLENDSHAPES, EXPRESSIONS, FACE_MARKERS, REGIONS, marker_index
from .rig import Rig

COST_REGIONS: tuple[str, ...] = ("eyes", "brows", "mouth", "total")
"""The columns of the thesis's cost tables: three regions of Table 1 and the whole face."""

_REGION_ROWS = {
    **{r: marker_index(REGIONS[r]) for r in COST_REGIONS[:-1]},
    "total": np.arange(len(FACE_MARKERS)),
}


def check_weights(
    weights: np.ndarray,
    name: str = "weights",
    *,
    finite: bool = False,
    shapes: int | None = len(BLENDSHAPES),
) -> np.ndarray:
    """``weights`` as a float64 ``(T, shapes)`` array; a clear error naming ``name`` otherwise.

    With ``finite``, rows holding NaN (a method's "no answer") or infinities
    are an error too, for the measures that would otherwise turn them into a
    NaN result without a word. ``shapes=None`` takes any number of columns
    (the face model's 53 controls, for one).
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2 or (shapes is not None and w.shape[1] != shapes):
        raise ValueError(f"{name} must have shape (T, {shapes or 'K'}), got {w.shape}")
    if finite:
        bad = np.flatnonzero(~np.isfinite(w).all(axis=1))
        if len(bad):
            raise ValueError(
                f"{name} has NaN or infinite values in {len(bad)} frames (first: {bad[0]}); "
                "keep the frames every method predicted (evaluate.common_frames) first"
            )
    return w


def marker_distances(weights: np.ndarray, frames: np.ndarray, rig: Rig) -> np.ndarray:
    """``(T, 53)``: the distance (mm) from each rig-reconstructed marker to the captured one.

    Args:
        weights: ``(T, 14)`` predicted blendshape weights.
        frames: ``(T, 53, 3)`` the captured (cleaned) face markers of the same frames.
        rig: the rig that turns weights back into marker positions.
    """
    w = check_weights(weights, finite=True)
    f = np.asarray(frames, dtype=np.float64)
    if f.shape != (len(w), len(FACE_MARKERS), 3):
        raise ValueError(
            f"frames must have shape ({len(w)}, {len(FACE_MARKERS)}, 3) to match the weights, "
            f"got {f.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(f).all(axis=(1, 2)))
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
