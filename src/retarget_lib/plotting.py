"""Small matplotlib figures for the book: faces, trajectories, timelines, weights.

Every function draws into the Axes given as ``ax`` (or a new, small figure
when ``ax`` is None) and returns that Axes; none calls ``plt.show()``.

Marker colours follow the thesis's Figure 1: the eyes red, the lower face (the
tip of the nose and everything below it) green, the upper face blue. Markers
in none of those groups (the head markers LHD and RHD) are grey.

Axes follow IEMOCAP: +x to the subject's left, +y backwards (depth behind the
nose tip), +z up, millimetres. Seen from the front the viewer looks along +y,
so the subject's left (+x) is already on the viewer's right: the front view
plots x as it is against z, with no mirroring needed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import pairwise
from typing import TYPE_CHECKING, Any, Literal, cast

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.legend import Legend

from .markers import (
    BLENDSHAPES,
    EXPRESSIONS,
    FACE_MARKERS,
    FIGURE1_COLOURS,
    MARKERS,
    OTHER_COLOUR,
    canonical_name,
    marker_colours,
    marker_group,
)

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d.art3d import Line3D, Text3D
    from mpl_toolkits.mplot3d.axes3d import Axes3D

    from .characters import Character

View = Literal["front", "side", "3d"]


GROUP_ORDER: tuple[str, ...] = ("eyes", "lower", "upper", "other")
"""Drawing order of the marker groups; ``"other"`` holds markers in no Figure 1 group."""

GROUP_LABELS: dict[str, str] = {
    "eyes": "eyes",
    "lower": "lower face",
    "upper": "upper face",
    "other": "head",
}
"""Legend text of each marker group."""

EXPRESSION_COLOURS: dict[str, str] = {
    "angry": "#d62728",
    "frustrated": "#ff7f0e",
    "happy": "#2ca02c",
    "neutral": "#9467bd",
    "sad": "#1f77b4",
    "other": "#dddddd",
}
"""The fixed colour of each of the thesis's five expressions, and of ``"other"``."""

_EXPRESSION_CODES = {"ang": "angry", "fru": "frustrated", "hap": "happy", "neu": "neutral"}
_AXES = "xyz"
_SMALL = 8.5  # font size of ticks, labels and legends


# --------------------------------------------------------------------- helpers


def _default_names(n_markers: int, names: Sequence[str] | None) -> tuple[str, ...]:
    """The marker names of an array with ``n_markers`` markers."""
    if names is not None:
        names = tuple(canonical_name(n) for n in names)
        if len(names) != n_markers:
            raise ValueError(f"{len(names)} marker names given for {n_markers} markers")
        return names
    if n_markers == len(MARKERS):
        return MARKERS
    if n_markers == len(FACE_MARKERS):
        return FACE_MARKERS
    raise ValueError(f"cannot guess the names of {n_markers} markers (only 55 or 53); pass names=")


def _group_colour(group: str) -> str:
    return FIGURE1_COLOURS.get(group, OTHER_COLOUR)


def _runs(keys: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges ``[start, stop)`` over which ``keys`` stays the same."""
    if len(keys) == 0:
        return []
    change = np.flatnonzero(keys[1:] != keys[:-1]) + 1
    bounds = np.concatenate([[0], change, [len(keys)]])
    return [(int(a), int(b)) for a, b in pairwise(bounds)]


def _time_edges(time: np.ndarray) -> np.ndarray:
    """``T + 1`` edges: each frame lasts until the next one; the last lasts one typical step."""
    time = np.asarray(time, dtype=float)
    step = float(np.median(np.diff(time))) if len(time) > 1 else 1.0
    return np.append(time, time[-1] + step if len(time) else 0.0)


def _new_axes(figsize: tuple[float, float], projection: str | None = None) -> Axes:
    fig = plt.figure(figsize=figsize, layout="constrained")
    return fig.add_subplot(projection=projection)


def _style(ax: Axes) -> None:
    ax.tick_params(labelsize=_SMALL)
    for side in ("top", "right"):
        if side in ax.spines:
            ax.spines[side].set_visible(False)


def normalise_expression(label: object) -> str:
    """An expression label as one of ``EXPRESSIONS`` or ``"other"`` (IEMOCAP codes accepted)."""
    text = str(label).strip().lower()
    text = _EXPRESSION_CODES.get(text, text)
    return text if text in EXPRESSIONS else "other"


# ------------------------------------------------------------------ the face


class FaceArtists:
    """The artists of one face drawing, which can be moved to another frame in place.

    One marker-only line per Figure 1 group (so the legend has one entry per
    group), optional name labels, and a small note counting missing markers.
    ``set_frame`` moves them all without re-plotting, which is what the frame
    players rely on. Groups are in ``self.lines`` keyed by ``GROUP_ORDER``.
    """

    def __init__(
        self,
        ax: Axes,
        names: Sequence[str],
        view: View = "front",
        *,
        labels: bool = False,
        markersize: float = 4.0,
        legend: bool = True,
    ) -> None:
        if view not in ("front", "side", "3d"):
            raise ValueError(f"view must be 'front', 'side' or '3d', not {view!r}")
        is_3d = getattr(ax, "name", "") == "3d"
        if (view == "3d") != is_3d:
            raise ValueError(
                f"view={view!r} needs {'a 3-D' if view == '3d' else 'a 2-D'} Axes; "
                "create it with projection='3d' for the 3-D view"
            )
        self.ax = ax
        self.names = tuple(names)
        self.view = view
        groups = np.array([marker_group(n) for n in self.names])
        self.members: dict[str, np.ndarray] = {
            g: np.flatnonzero(groups == g) for g in GROUP_ORDER if np.any(groups == g)
        }
        self.lines = {}
        for group in self.members:
            empty: list[list[float]] = [[], [], []] if is_3d else [[], []]
            (line,) = ax.plot(
                *empty,
                linestyle="none",
                marker="o",
                markersize=markersize,
                markeredgewidth=0.0,
                color=_group_colour(group),
                label=GROUP_LABELS[group],
            )
            line.set_gid(group)
            self.lines[group] = line
        self.texts = []
        if labels:
            for name in self.names:
                kw: dict[str, Any] = {
                    "fontsize": 6.5,
                    "color": "0.25",
                    "ha": "left",
                    "va": "bottom",
                }
                text = (
                    cast("Axes3D", ax).text(0.0, 0.0, 0.0, name, **kw)
                    if is_3d
                    else ax.text(0, 0, name, **kw)
                )
                self.texts.append(text)
        place: dict[str, Any] = {"fontsize": _SMALL - 1, "color": "0.4", "transform": ax.transAxes}
        if is_3d:
            self.note = cast("Axes3D", ax).text2D(0.02, 0.02, "", **place)
        else:
            self.note = ax.text(0.01, 0.01, "", **place)
        if legend:
            ax.legend(
                fontsize=_SMALL - 1,
                frameon=False,
                loc="upper left",
                bbox_to_anchor=(1.0, 1.0),
                handletextpad=0.2,
                borderaxespad=0.0,
            )
        self._label_axes()

    def _label_axes(self) -> None:
        ax = self.ax
        _style(ax)
        if self.view == "3d":
            ax3d = cast("Axes3D", ax)
            ax3d.set_xlabel("x (mm)", fontsize=_SMALL, labelpad=-8)
            ax3d.set_ylabel("y (mm)", fontsize=_SMALL, labelpad=-8)
            ax3d.set_zlabel("z (mm)", fontsize=_SMALL, labelpad=-8)
            ax3d.tick_params(labelsize=_SMALL - 2, pad=-2)
            ax3d.view_init(elev=12, azim=-70)
        else:
            horizontal = "x (mm, subject's left →)" if self.view == "front" else "y (mm, back →)"
            ax.set_xlabel(horizontal, fontsize=_SMALL)
            ax.set_ylabel("z (mm, up)", fontsize=_SMALL)
            ax.set_aspect("equal", adjustable="box")

    def _coords(self, points: np.ndarray) -> list[np.ndarray]:
        """The plotted coordinates of ``points`` (N, 3) in this view."""
        if self.view == "front":
            return [points[:, 0], points[:, 2]]
        if self.view == "side":
            return [points[:, 1], points[:, 2]]
        return [points[:, 0], points[:, 1], points[:, 2]]

    def set_limits(self, xyz: np.ndarray, margin: float = 0.08) -> None:
        """Fix the axis limits to hold every marker of ``xyz`` (a frame or a sequence)."""
        points = np.asarray(xyz, dtype=float).reshape(-1, 3)
        points = points[np.isfinite(points).all(axis=1)]
        if len(points) == 0:
            return
        lo, hi = points.min(axis=0), points.max(axis=0)
        if self.view == "3d":
            centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1.0) * (1 + margin)
            ax3d = cast("Axes3D", self.ax)
            ax3d.set_xlim(centre[0] - half, centre[0] + half)
            ax3d.set_ylim(centre[1] - half, centre[1] + half)
            ax3d.set_zlim(centre[2] - half, centre[2] + half)
            ax3d.set_box_aspect((1, 1, 1))
            return
        h, v = (0, 2) if self.view == "front" else (1, 2)
        pad = margin * max(float((hi - lo)[[h, v]].max()), 1.0)
        self.ax.set_xlim(lo[h] - pad, hi[h] + pad)
        self.ax.set_ylim(lo[v] - pad, hi[v] + pad)

    def set_frame(self, frame: np.ndarray) -> int:
        """Show the markers of ``frame`` (M, 3); markers with any NaN are hidden. Returns their count."""
        frame = np.asarray(frame, dtype=float)
        if frame.shape != (len(self.names), 3):
            raise ValueError(f"frame has shape {frame.shape}, expected ({len(self.names)}, 3)")
        visible = np.isfinite(frame).all(axis=1)
        for group, idx in self.members.items():
            coords = self._coords(frame[idx[visible[idx]]])
            if self.view == "3d":
                cast("Line3D", self.lines[group]).set_data_3d(*coords)
            else:
                self.lines[group].set_data(*coords)
        for text, point, shown in zip(self.texts, frame, visible, strict=False):
            text.set_visible(bool(shown))
            if shown:
                if self.view == "3d":
                    cast("Text3D", text).set_position_3d(tuple(point))
                else:
                    text.set_position(tuple(c[0] for c in self._coords(point[None])))
        missing = int((~visible).sum())
        self.note.set_text(f"{missing} of {len(self.names)} markers missing" if missing else "")
        return missing


def plot_face(
    frame: np.ndarray,
    names: Sequence[str] | None = None,
    ax: Axes | None = None,
    view: View = "front",
    labels: bool = False,
    *,
    title: str | None = None,
    markersize: float = 4.0,
    legend: bool = True,
) -> Axes:
    """Draw the markers of one frame (M, 3), coloured by Figure 1 group.

    ``view`` is ``"front"`` (x against z, as seen facing the subject),
    ``"side"`` (y against z) or ``"3d"`` (needs a 3-D Axes; one is made when
    ``ax`` is None). Markers with a NaN coordinate are not drawn and a small
    note counts them. ``labels=True`` writes each marker's name beside it.
    """
    frame = np.asarray(frame, dtype=float)
    if frame.ndim != 2 or frame.shape[1] != 3:
        raise ValueError(f"frame must have shape (M, 3), not {frame.shape}")
    names = _default_names(frame.shape[0], names)
    if ax is None:
        ax = _new_axes((3.6, 3.4), projection="3d" if view == "3d" else None)
    face = FaceArtists(ax, names, view, labels=labels, markersize=markersize, legend=legend)
    face.set_frame(frame)
    face.set_limits(frame)
    if title is not None:
        ax.set_title(title, fontsize=_SMALL + 2)
    return ax


def plot_on_render(
    character: Character,
    frame: np.ndarray,
    ax: Axes | None = None,
    *,
    title: str | None = None,
    size: tuple[int, int] = (512, 512),
    markersize: float = 4.0,
) -> Axes:
    """Draw markers ``(M, 3)`` (mm, the character's frame) over a front render of ``character``.

    Markers are coloured by Figure 1 group; the render is
    :func:`retarget_lib.render.render_character` at neutral.
    """
    from .render import project_points, render_character

    frame = np.asarray(frame, dtype=float)
    if frame.ndim != 2 or frame.shape[1] != 3:
        raise ValueError(f"frame must have shape (M, 3), not {frame.shape}")
    names = _default_names(frame.shape[0], None)
    if ax is None:
        ax = _new_axes((4.0, 4.0))
    ax.imshow(render_character(character, size=size, background=(1.0, 1.0, 1.0)))
    px = project_points(character, frame, size)
    ax.scatter(px[:, 0], px[:, 1], s=markersize**2, c=marker_colours(names), edgecolors="black",
               linewidths=0.4, zorder=3)  # fmt: skip
    ax.set_axis_off()
    if title is not None:
        ax.set_title(title, fontsize=_SMALL + 2)
    return ax


# ------------------------------------------------------------ time series


def plot_trajectories(
    time: np.ndarray,
    xyz: np.ndarray,
    names: Sequence[str] | None = None,
    markers: Sequence[str] = ("LLID", "RLID", "Mou3", "Mou7"),
    axis: Literal["x", "y", "z"] = "z",
    ax: Axes | None = None,
    *,
    mark_gaps: bool = True,
) -> Axes:
    """One coordinate (``axis``) of the chosen markers over time, one line each.

    Frames where a marker is NaN leave gaps in its line; with ``mark_gaps``
    each gap is also shaded faintly in the line's colour, so that gaps of a
    frame or two stay visible on a long time axis.
    """
    time = np.asarray(time, dtype=float)
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 3 or xyz.shape[2] != 3 or xyz.shape[0] != len(time):
        raise ValueError(f"xyz must have shape (T={len(time)}, M, 3), not {xyz.shape}")
    if axis not in _AXES:
        raise ValueError(f"axis must be 'x', 'y' or 'z', not {axis!r}")
    names = _default_names(xyz.shape[1], names)
    if ax is None:
        ax = _new_axes((6.0, 2.4))
    edges = _time_edges(time)
    for marker in markers:
        marker = canonical_name(marker)
        if marker not in names:
            raise ValueError(f"marker {marker!r} is not among the names given")
        values = xyz[:, names.index(marker), _AXES.index(axis)]
        (line,) = ax.plot(time, values, linewidth=1.0, label=marker)
        if mark_gaps:
            missing = np.isnan(values)
            for start, stop in _runs(missing):
                if missing[start]:
                    ax.axvspan(edges[start], edges[stop], color=line.get_color(), alpha=0.15, lw=0)
    ax.set_xlabel("time (s)", fontsize=_SMALL)
    ax.set_ylabel(f"{axis} (mm)", fontsize=_SMALL)
    ax.legend(fontsize=_SMALL - 1, frameon=False, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    _style(ax)
    return ax


def plot_timeline(
    time: np.ndarray,
    labels: Sequence[str] | np.ndarray,
    ax: Axes | None = None,
    *,
    legend: bool = True,
) -> Axes:
    """The expression of every frame as coloured spans (one fixed colour per expression).

    Labels outside the thesis's five expressions (``EXPRESSIONS``) are shown as
    ``"other"`` in light grey; IEMOCAP's codes (``ang``, ``neu`` ...) are
    accepted too. The legend lists the expressions present, in a fixed order.
    """
    time = np.asarray(time, dtype=float)
    keys = np.array([normalise_expression(label) for label in labels], dtype=object)
    if len(keys) != len(time):
        raise ValueError(f"{len(keys)} labels for {len(time)} frames")
    if ax is None:
        ax = _new_axes((6.0, 0.9))
    edges = _time_edges(time)
    spans: dict[str, list[tuple[float, float]]] = {}
    for start, stop in _runs(keys):
        spans.setdefault(keys[start], []).append((edges[start], edges[stop] - edges[start]))
    for expression in (*EXPRESSIONS, "other"):
        if expression in spans:
            ax.broken_barh(
                spans[expression],
                (0.0, 1.0),
                facecolors=EXPRESSION_COLOURS[expression],
                label=expression,
                gid=expression,
            )
    if len(time):
        ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(0.0, 1.0)
    ax.set_yticks([])
    ax.set_xlabel("time (s)", fontsize=_SMALL)
    _style(ax)
    ax.spines["left"].set_visible(False)
    if legend and spans:
        ax.legend(
            fontsize=_SMALL - 1,
            frameon=False,
            loc="upper left",
            bbox_to_anchor=(1.0, 1.1),
            handlelength=1.0,
        )
    return ax


def expression_legend(ax: Axes, **kwargs: object) -> Legend:
    """A legend of every expression colour (the five and ``"other"``), e.g. for a stack of timelines."""
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=EXPRESSION_COLOURS[e], label=e) for e in (*EXPRESSIONS, "other")]
    options: dict[str, Any] = {
        "fontsize": _SMALL - 1,
        "frameon": False,
        "loc": "upper left",
        "bbox_to_anchor": (1.0, 1.1),
    }
    options.update(kwargs)
    return ax.legend(handles=handles, **options)


def plot_weights(
    time: np.ndarray,
    weights: np.ndarray,
    names: Sequence[str] = BLENDSHAPES,
    ax: Axes | None = None,
    *,
    kind: Literal["heatmap", "lines"] = "heatmap",
    vmin: float = 0.0,
    vmax: float = 1.0,
    cmap: str = "viridis",
    colorbar: bool = True,
) -> Axes:
    """Blendshape weights (T, K) over time, one row per blendshape.

    ``kind="heatmap"`` (the default, easiest to read for 14 rows) shows the
    weights as colour between ``vmin`` and ``vmax`` (the thesis's weights lie
    in [0, 1]); NaN is light grey. ``kind="lines"`` stacks one small curve per
    blendshape, each scaled into its own row.
    """
    time = np.asarray(time, dtype=float)
    weights = np.asarray(weights, dtype=float)
    names = tuple(names)
    if weights.ndim != 2 or weights.shape != (len(time), len(names)):
        raise ValueError(
            f"weights must have shape (T={len(time)}, {len(names)}), not {weights.shape}"
        )
    if ax is None:
        ax = _new_axes((6.0, 2.8))
    edges = _time_edges(time)
    rows = np.arange(len(names))
    if kind == "heatmap":
        colours = plt.get_cmap(cmap).with_extremes(bad="0.9")
        image = ax.imshow(
            np.ma.masked_invalid(weights.T),
            aspect="auto",
            interpolation="nearest",
            extent=(edges[0], edges[-1], len(names) - 0.5, -0.5),
            vmin=vmin,
            vmax=vmax,
            cmap=colours,
        )
        if colorbar:
            bar = ax.figure.colorbar(image, ax=ax, fraction=0.04, pad=0.01)
            bar.set_label("weight", fontsize=_SMALL)
            bar.ax.tick_params(labelsize=_SMALL - 1)
    elif kind == "lines":
        scale = 0.85 / (vmax - vmin)
        for row, name in zip(rows, names, strict=True):
            baseline = row + 0.425
            ax.plot(time, baseline - (weights[:, row] - vmin) * scale, linewidth=0.9, label=name)
            ax.axhline(baseline, color="0.85", linewidth=0.5, zorder=0)
        ax.set_ylim(len(names) - 0.5, -0.5)
        ax.set_xlim(edges[0], edges[-1])
    else:
        raise ValueError(f"kind must be 'heatmap' or 'lines', not {kind!r}")
    ax.set_yticks(rows, names, fontsize=_SMALL - 1)
    ax.set_xlabel("time (s)", fontsize=_SMALL)
    _style(ax)
    return ax


def plot_fold_costs(
    columns: Mapping[str, Sequence[float]],
    ax: Axes | None = None,
    *,
    x: Sequence[float] | None = None,
    reference: str | None = None,
    title: str | None = None,
) -> Axes:
    """Cross-validation results in the manner of the thesis's Figures 5 to 14.

    ``columns`` maps each setting to its fold costs (5 values, or the 6 of a
    table column; a total at the end is ignored). Each fold is a grey line
    across the settings, their mean a coloured one, all divided by the mean
    fold cost of ``reference`` (default: the first setting). ``x`` places the
    settings (default: evenly); the ticks carry the settings' names.
    """
    names = list(columns)
    if not names:
        raise ValueError("plot_fold_costs: no settings given")
    folds = np.array([np.asarray(columns[n], dtype=float)[:5] for n in names])  # (settings, 5)
    ref = names[0] if reference is None else reference
    if ref not in names:
        raise ValueError(f"plot_fold_costs: reference {ref!r} is not one of the settings {names}")
    base = folds[names.index(ref)].mean()
    pos = np.arange(len(names)) if x is None else np.asarray(x, dtype=float)
    if len(pos) != len(names):
        raise ValueError(f"plot_fold_costs: {len(pos)} positions for {len(names)} settings")
    if ax is None:
        ax = _new_axes((5.0, 3.2))
    for k in range(folds.shape[1]):
        ax.plot(pos, folds[:, k] / base, "o-", color="0.75", lw=0.8, ms=3)
    ax.plot(pos, folds.mean(axis=1) / base, "o-", lw=2, label="mean of the folds")
    ax.set_xticks(pos, names, fontsize=8)
    ax.set_ylabel(f"fold cost / mean fold cost of {ref}", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return ax
