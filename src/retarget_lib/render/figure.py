"""Figure 1 of the thesis: method A | markers | method B, one row per character."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, cast

import numpy as np

from .markers import marker_bounds, render_markers
from .scene import Camera, _as_character, _check_size, _progress, _weights, render_character

if TYPE_CHECKING:
    pass


@lru_cache(maxsize=256)
def _text(text: str, width: int, height: int, size: float, rotate: bool = False) -> np.ndarray:
    """Dark text centred on white, (height, width) float 0..1 coverage of ink."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width / 100.0, height / 100.0), dpi=100)
    FigureCanvasAgg(fig)
    fig.text(
        0.5,
        0.5,
        text,
        ha="center",
        va="center",
        fontsize=size,
        rotation=90 if rotate else 0,
        color="black",
    )
    fig.canvas.draw()
    # fig.canvas is the FigureCanvasAgg made above; the stub types it as the base canvas.
    rgba = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float) / 255.0  # type: ignore[attr-defined]
    ink = 1.0 - rgba.mean(axis=2)
    ink.setflags(write=False)
    return ink


def _paste_text(canvas: np.ndarray, y: int, x: int, ink: np.ndarray) -> None:
    h, w = ink.shape
    region = canvas[y : y + h, x : x + w].astype(float)
    region *= 1.0 - ink[..., None] * 0.85
    canvas[y : y + h, x : x + w] = np.round(region).astype(np.uint8)


@dataclass(frozen=True)
class _Layout:
    n_rows: int
    w: int
    h: int
    pad: int = 8
    header: int = 28
    label: int = 26
    title: int = 0

    @property
    def width(self) -> int:
        return self.label + 3 * self.w + 4 * self.pad

    @property
    def height(self) -> int:
        return self.title + self.header + self.n_rows * (self.h + self.pad) + self.pad

    def cell(self, row: int, col: int) -> tuple[int, int]:
        return (
            self.title + self.header + row * (self.h + self.pad),
            self.label + self.pad + col * (self.w + self.pad),
        )


def _figure_frame(
    layout: _Layout,
    tiles: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    names: list[str],
    labels: tuple[str, ...],
    title: str | None,
) -> np.ndarray:
    canvas = np.full((layout.height, layout.width, 3), 255, dtype=np.uint8)
    fs = max(7.0, min(13.0, layout.w / 22.0))
    if title:
        _paste_text(canvas, 0, 0, _text(title, layout.width, layout.title, fs + 1.5))
    heads = (labels[0], "motion capture", labels[1])
    for col, text in enumerate(heads):
        y, x = layout.cell(0, col)
        _paste_text(canvas, layout.title, x, _text(text, layout.w, layout.header, fs))
    for row, (a, mk, b) in enumerate(tiles):
        for col, img in enumerate((a, mk, b)):
            y, x = layout.cell(row, col)
            canvas[y : y + layout.h, x : x + layout.w] = img
        y, _ = layout.cell(row, 0)
        _paste_text(
            canvas, y, 0, _text(names[row], layout.label + layout.pad, layout.h, fs, rotate=True)
        )
    return canvas


def _figure_inputs(characters, size) -> tuple[list, tuple[int, int]]:
    if isinstance(characters, str) or not hasattr(characters, "__iter__"):
        characters = [characters]
    chars = [_as_character(c) for c in characters]
    if not chars:
        raise ValueError("figure1 needs at least one character")
    return chars, _check_size(size)


def _tiles(chars, wa, markers: np.ndarray, wb, wh, camera, background) -> list[tuple]:
    """One row of Figure 1 per character: (method A, the markers, method B)."""
    return [
        (
            render_character(c, wa, wh, camera=camera, background=background),
            markers,
            render_character(c, wb, wh, camera=camera, background=background),
        )
        for c in chars
    ]


def figure1(
    characters,
    weights_a: object,
    xyz: np.ndarray,
    weights_b: object,
    labels: tuple[str, str] = ("RBFN", "RNN"),
    size: tuple[int, int] = (256, 256),
    *,
    title: str | None = None,
    camera: Camera | None = None,
    background: object = None,
    bounds: tuple[float, float, float, float] | None = None,
    clip: bool = False,
) -> np.ndarray:
    """The thesis's Figure 1 for one frame: per character, method A | markers | method B.

    Args:
        characters: Characters or names (one row each), e.g. ``("human", "cartoon", "beast")``.
        weights_a, weights_b: the two methods' 14 weights for this frame.
        xyz: the frame's motion capture, (53, 3) or (55, 3); drawn in the middle,
            coloured by region (eyes red, lower face green, upper face blue).
        labels: column titles of the two methods.
        size: (width, height) of each tile.
        title: optional line above everything.
        bounds: the marker panel's front-view box (see :func:`marker_bounds`);
            ``None`` fits this frame's markers.
        camera, background, clip: as in :func:`render_character`.

    Returns:
        (H, W, 3) uint8 image.
    """
    chars, wh = _figure_inputs(characters, size)
    if len(labels) != 2:
        raise ValueError(f"labels must be two strings, got {labels!r}")
    wa = _weights(weights_a, clip=clip, frames=False)
    wb = _weights(weights_b, clip=clip, frames=False)
    tiles = _tiles(chars, wa, render_markers(xyz, wh, bounds=bounds), wb, wh, camera, background)
    layout = _Layout(len(chars), *wh, title=34 if title else 0)
    return _figure_frame(layout, tiles, [c.name for c in chars], tuple(labels), title)


def figure1_sequence(
    characters,
    weights_a: object,
    xyz: np.ndarray,
    weights_b: object,
    labels: tuple[str, str] = ("RBFN", "RNN"),
    size: tuple[int, int] = (256, 256),
    *,
    title: str | None = None,
    camera: Camera | None = None,
    background: object = None,
    clip: bool = False,
    progress: bool | None = None,
) -> np.ndarray:
    """:func:`figure1` for every frame: weights (T, 14), xyz (T, 53|55, 3) -> (T, H, W, 3).

    The marker panel keeps one scale for the whole sequence.
    """
    chars, wh = _figure_inputs(characters, size)
    # No None check here: None weights fail in len() below, as they always have.
    wa = cast(np.ndarray, _weights(weights_a, clip=clip, frames=True))
    wb = cast(np.ndarray, _weights(weights_b, clip=clip, frames=True))
    pts = np.asarray(xyz, dtype=float)
    if pts.ndim != 3 or pts.shape[2] != 3:
        raise ValueError(f"xyz must be (T, 53 or 55, 3), got {pts.shape}")
    if not len(wa) == len(wb) == len(pts):
        raise ValueError(f"frame counts differ: {len(wa)}, {len(pts)} and {len(wb)}")
    bounds = marker_bounds(pts)
    layout = _Layout(len(chars), *wh, title=34 if title else 0)
    out = np.empty((len(pts), layout.height, layout.width, 3), dtype=np.uint8)
    names = [c.name for c in chars]
    with _progress(len(pts), progress, "figure 1") as bar:
        for t in range(len(pts)):
            markers = render_markers(pts[t], wh, bounds=bounds)
            tiles = _tiles(chars, wa[t], markers, wb[t], wh, camera, background)
            out[t] = _figure_frame(layout, tiles, names, tuple(labels), title)
            bar.update()
    return out
