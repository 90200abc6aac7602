"""Markers: a frame of motion capture drawn in the colours of the thesis's Figure 1."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..markers import marker_colours
from .scene import _check_background, _check_size

if TYPE_CHECKING:
    pass


def marker_bounds(xyz: np.ndarray, pad: float = 0.12) -> tuple[float, float, float, float]:
    """Front-view box (xmin, xmax, zmin, zmax) around all finite markers, padded."""
    pts = np.asarray(xyz, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        raise ValueError("no finite marker positions to frame")
    (x0, z0), (x1, z1) = pts[:, [0, 2]].min(axis=0), pts[:, [0, 2]].max(axis=0)
    span = max(x1 - x0, z1 - z0, 1.0) * (1.0 + 2.0 * pad)
    cx, cz = 0.5 * (x0 + x1), 0.5 * (z0 + z1)
    return (cx - span / 2, cx + span / 2, cz - span / 2, cz + span / 2)


def _marker_names(n: int) -> tuple[str, ...]:
    from ..markers import FACE_MARKERS, MARKERS

    if n == len(MARKERS):
        return MARKERS
    if n == len(FACE_MARKERS):
        return FACE_MARKERS
    raise ValueError(f"xyz must hold 53 or 55 markers, got {n}")


def render_markers(
    xyz: np.ndarray,
    size: tuple[int, int] = (256, 256),
    *,
    bounds: tuple[float, float, float, float] | None = None,
    background: object = (24, 26, 30),
    radius: float | None = None,
) -> np.ndarray:
    """Draw the markers seen from the front as dots coloured by Figure 1's groups.

    ``xyz`` is (53, 3) or (55, 3) in mocap axes (x to the subject's left, which
    is the viewer's right from the front, so no mirroring). Eyes are red, the
    lower face green, the upper face blue, head markers grey. Markers with NaN
    (gaps) are left out. ``bounds`` fixes the front-view box (see
    :func:`marker_bounds`) so a sequence keeps one scale. Returns (h, w, 3) uint8.
    """
    from matplotlib.colors import to_rgb

    pts = np.asarray(xyz, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"xyz must be (53, 3) or (55, 3), got {pts.shape}")
    names = _marker_names(len(pts))
    w, h = _check_size(size)
    bg = _check_background(background)
    x0, x1, z0, z1 = bounds if bounds is not None else marker_bounds(pts)
    scale = min(w / (x1 - x0), h / (z1 - z0))
    cx, cz = 0.5 * (x0 + x1), 0.5 * (z0 + z1)
    r = radius if radius is not None else max(1.5, 0.011 * min(w, h))
    img = np.empty((h, w, 3))
    img[:] = bg
    colours = np.array([to_rgb(c) for c in marker_colours(names)])
    order = np.argsort(-pts[:, 1])  # far markers first, near ones on top
    yy, xx = np.mgrid[0:h, 0:w]
    for i in order:
        if not np.all(np.isfinite(pts[i])):
            continue
        px = w / 2 + (pts[i, 0] - cx) * scale
        pz = h / 2 - (pts[i, 2] - cz) * scale
        a0, a1 = int(max(0, np.floor(pz - r - 2))), int(min(h, np.ceil(pz + r + 2)))
        b0, b1 = int(max(0, np.floor(px - r - 2))), int(min(w, np.ceil(px + r + 2)))
        if a0 >= a1 or b0 >= b1:
            continue
        d = np.hypot(xx[a0:a1, b0:b1] + 0.5 - px, yy[a0:a1, b0:b1] + 0.5 - pz)
        alpha = np.clip(r + 0.5 - d, 0.0, 1.0)[..., None]
        img[a0:a1, b0:b1] = img[a0:a1, b0:b1] * (1 - alpha) + colours[i] * alpha
    return np.round(img * 255).astype(np.uint8)
