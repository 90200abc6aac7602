"""Frame scrubbers for marker sequences: a live widget player and a static HTML player.

Why two players
---------------
``live_player`` is an ipywidgets player (a Play button, a frame slider, the
face and the current values). Its redraw is Python code, so it only works
with a running kernel. A built Jupyter Book page has no kernel, and showing
even a frozen widget there would need the widget manager's JavaScript from a
CDN, so on the page it would be an empty box.

``static_player`` renders a subsample of the frames with matplotlib's
``FuncAnimation(...).to_jshtml()``: every frame is a PNG embedded in the HTML,
and the slider and buttons are plain JavaScript. It scrubs in the built book
with no kernel and no widget manager, at the price of a fixed set of frames.
(Its buttons use Font Awesome icons that matplotlib loads from a CDN; offline
the buttons may show no icon but still work, and the slider always works.)

``player`` keeps notebooks clean with one rule: it always returns the static
player, and shows the live one as well only when asked (``live=True``), which
a reader running the chapter in Jupyter can switch on. Chapters therefore
store only static HTML.

Determinism
-----------
matplotlib gives every jshtml animation a random id (``uuid4``), which would
change the cell's stored HTML on every run. ``static_player`` replaces it by
an id derived from the HTML itself (and a per-session counter for repeats of
an identical animation), so rebuilding the same data gives the same HTML with
the same matplotlib. Should a different matplotlib or font version change the
PNG bytes, the cell's output still changes: the book's tests treat these
cells as unstable output anyway. The live player's widget ids are random too
(nbval skips widget views when comparing).

Before the kernel runs
----------------------
Chapters are stored without their widgets (``scripts/chapters.py`` keeps only
the text of a live player's output, and no widget state), so a live player's
stored output is one line, its ``repr``, which says that it needs the cells
above it: JupyterLab shows it until they have run, and so does the built page.
With the widget stored, JupyterLab would instead draw a frozen copy of the
player that looks live and does nothing, or without its state "Error
displaying widget: model not found".

Playing in real time
--------------------
Playing moves the slider in the browser at the capture's own rate (times the
chosen speed), and every slider change redraws in the kernel. A redraw takes
tens of milliseconds, far longer than a frame of 120 fps, so each tick of the
play button skips ahead as many frames as the redraw time needs
(:func:`playback_timing`): the clock holds, and faster machines show more of
the frames.

Neither player draws through pyplot: each uses its own ``Figure``, so nothing
is left open for the inline backend to print as a stray static image.
"""

from __future__ import annotations

import base64
import hashlib
import html
import io
import math
import re
import tempfile
import time as _time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, cast

import ipywidgets as widgets
import numpy as np
from IPython.display import HTML, display
from matplotlib.animation import FuncAnimation, HTMLWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from .plotting import FaceArtists, View, _default_names

if TYPE_CHECKING:
    import numpy.typing as npt
    from mpl_toolkits.mplot3d.axes3d import Axes3D

IEMOCAP_FPS = 120.0
"""Frame rate of IEMOCAP motion capture, used for time when none is given."""

_ANIM_ID = re.compile(r'id="_anim_img([0-9a-f]+)"')
_ids_seen: dict[str, int] = {}


# --------------------------------------------------------------------- helpers


def _prepare(
    xyz: np.ndarray,
    names: Sequence[str] | None,
    values: Mapping[str, Sequence[float]] | None,
    time: Sequence[float] | None,
    fps: float,
) -> tuple[np.ndarray, tuple[str, ...], dict[str, np.ndarray], np.ndarray]:
    """Check shapes and fill in names, values and time."""
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 3 or xyz.shape[2] != 3 or xyz.shape[0] == 0:
        raise ValueError(f"xyz must have shape (T, M, 3) with T >= 1, not {xyz.shape}")
    n_frames = xyz.shape[0]
    names = _default_names(xyz.shape[1], names)
    series = {str(k): np.asarray(v) for k, v in (values or {}).items()}
    for key, v in series.items():
        if v.shape != (n_frames,):
            raise ValueError(f"values[{key!r}] has shape {v.shape}, expected ({n_frames},)")
    time_arr = np.arange(n_frames) / fps if time is None else np.asarray(time, dtype=float)
    if time_arr.shape != (n_frames,):
        raise ValueError(f"time has shape {time_arr.shape}, expected ({n_frames},)")
    return xyz, names, series, time_arr


def _format(value: object) -> str:
    """A value for display: booleans as yes/no, numbers with three decimals, NaN as a dash."""
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return "–" if np.isnan(value) else f"{float(value):.3f}"
    return str(value)


def _frame_caption(frame: int, n_frames: int, t: float) -> str:
    return f"frame {frame + 1} of {n_frames}   t = {t:.3f} s"


def choose_frames(
    n_frames: int, frames: Sequence[int] | np.ndarray | None = None, max_frames: int = 80
) -> np.ndarray:
    """The frames a static player shows: at most ``max_frames``, evenly spaced.

    With ``frames`` given they are used in their order, thinned evenly when
    there are more than ``max_frames``.
    """
    if max_frames < 1:
        raise ValueError("max_frames must be at least 1")
    pool = np.arange(n_frames) if frames is None else np.asarray(frames, dtype=np.intp)
    if pool.ndim != 1 or len(pool) == 0:
        raise ValueError("frames must be a non-empty 1-D sequence of frame indices")
    if pool.min() < -n_frames or pool.max() >= n_frames:
        raise IndexError(f"frame indices must lie in [0, {n_frames - 1}]")
    pool = pool % n_frames
    if len(pool) <= max_frames:
        return pool
    picks = np.unique(np.round(np.linspace(0, len(pool) - 1, max_frames)).astype(np.intp))
    return pool[picks]


def _stable_ids(text: str) -> str:
    """Replace matplotlib's random jshtml id by one derived from the content."""
    match = _ANIM_ID.search(text)
    if match is None:  # a future matplotlib changed its template: leave it alone
        return text
    random_id = match.group(1)
    digest = hashlib.sha1(text.replace(random_id, "").encode()).hexdigest()[:16]
    repeat = _ids_seen.get(digest, 0)
    _ids_seen[digest] = repeat + 1
    return text.replace(random_id, digest if repeat == 0 else f"{digest}_{repeat}")


_FRAME = re.compile(r'(frames\[\d+\] = "data:image/png;base64,)([^"]*)(")')


def _shrink_frames(page: str, colours: int) -> str:
    """Re-encode the embedded PNG frames with a palette of ``colours`` colours (no dithering).

    The frames are flat colours on white plus anti-aliased edges, so a small
    palette looks the same and is about a quarter of the size. The palette is
    PIL's fast octree and the PNG is not optimised (median cut and
    ``optimize=True`` make the files about 4 % smaller at several times the
    cost); ``benchmarks/bench_player.py`` times this encoding against
    matplotlib's usual one. ``colours=0`` keeps matplotlib's RGBA frames.
    """
    if colours <= 0:
        return page

    def recode(match: re.Match[str]) -> str:
        data = base64.b64decode(match.group(2).replace("\\\n", ""))
        image = Image.open(io.BytesIO(data)).convert("RGB")
        small = image.quantize(colours, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        buffer = io.BytesIO()
        small.save(buffer, format="png")
        return match.group(1) + base64.b64encode(buffer.getvalue()).decode("ascii") + match.group(3)

    return _FRAME.sub(recode, page)


_ICON_LINK = re.compile(r'<link rel="stylesheet"\s+href="[^"]*font-awesome[^"]*">\s*')
_ICONS = {  # characters that common fonts (DejaVu included) have
    "fa fa-fast-backward": "&#x21E4;",
    "fa fa-step-backward": "&#x25C2;",
    "fa fa-play fa-flip-horizontal": "&#x25C0;",
    "fa fa-pause": "&#x275A;&#x275A;",
    "fa fa-play": "&#x25B6;",
    "fa fa-step-forward": "&#x25B8;",
    "fa fa-fast-forward": "&#x21E5;",
    "fa fa-minus": "&minus;",
    "fa fa-plus": "+",
}


def _offline_icons(page: str) -> str:
    """Swap the player's Font Awesome icons for Unicode symbols and drop the CDN stylesheet.

    matplotlib's jshtml buttons are empty ``<i class="fa ...">`` elements styled
    by a stylesheet fetched from a CDN; offline, or when the CDN is blocked, the
    buttons would show nothing. Plain characters work everywhere.
    """
    page = _ICON_LINK.sub("", page)
    for css, symbol in _ICONS.items():
        page = page.replace(f'<i class="{css}"></i>', symbol)
    return page


# ------------------------------------------------------------------ live player


SPEEDS = (0.25, 0.5, 1.0)
"""The playback speeds the live players offer, as fractions of the capture's own rate."""


def playback_timing(
    rate: float, render_seconds: float, min_interval_ms: int = 40, least_step: int = 1
) -> tuple[int, int]:
    """``(frames per tick, ms per tick)`` that play ``rate`` frames a second on the real clock.

    A tick lasts at least ``min_interval_ms`` and a quarter longer than one
    redraw (``render_seconds``), so that the kernel keeps up; when that is
    longer than one frame at ``rate``, each tick skips ahead several frames.
    The tick is then set to the frames' own time, so that the clock holds.
    """
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"playback rate must be a positive number of frames a second, got {rate}")
    tick_ms = max(float(min_interval_ms), 1250.0 * max(render_seconds, 0.0))
    step = max(least_step, math.ceil(rate * tick_ms / 1000.0 - 1e-9))
    return step, max(1, round(1000.0 * step / rate))


class _LiveControls(widgets.VBox):
    """What both live players share: play, a frame slider and a speed, kept to the capture's clock.

    Playing moves the slider (through a link in the browser); each slider
    change redraws the frame in the kernel (``_draw``). After every redraw the
    play button's step and tick are set again from how long redraws take
    (:func:`playback_timing`), so that playing at speed 1x takes as long as
    the capture did, skipping frames where redrawing every one would be slower.
    """

    def __init__(
        self,
        n_frames: int,
        fps: float,
        below: Sequence[widgets.Widget],
        *,
        least_step: int = 1,
        min_interval_ms: int = 40,
    ) -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number of frames a second, got {fps}")
        self.fps, self.least_step, self.min_interval_ms = float(fps), least_step, min_interval_ms
        self.n_frames = n_frames
        self.render_seconds = 0.0
        """The redraw's duration, smoothed over the last few redraws."""
        self.play = widgets.Play(
            value=0, min=0, max=n_frames - 1, step=least_step, interval=min_interval_ms,
            description="play",
        )  # fmt: skip
        self.slider = widgets.IntSlider(
            value=0, min=0, max=n_frames - 1, step=1, description="frame",
            continuous_update=True, layout=widgets.Layout(width="420px"),
        )  # fmt: skip
        self.speed = widgets.Dropdown(
            options=[(f"{s:g}×", s) for s in SPEEDS], value=1.0, description="speed",
            layout=widgets.Layout(width="150px"),
        )  # fmt: skip
        self.pace = widgets.Label()
        self.link = widgets.jslink((self.play, "value"), (self.slider, "value"))
        super().__init__([widgets.HBox([self.play, self.slider, self.speed, self.pace]), *below])
        self.slider.observe(self._on_slider, names="value")
        self.speed.observe(lambda _: self._retime(), names="value")

    def __repr__(self) -> str:
        """The line a notebook shows in place of the widget before its kernel runs."""
        return (  # ipywidgets cuts the line at 110 characters
            f"{type(self).__name__} of {self.n_frames} frames: run the cells above it "
            "(Run All) in a running kernel to play it."
        )

    def _on_slider(self, change: dict) -> None:
        self.show_frame(int(change["new"]))

    def _draw(self, frame: int) -> None:
        raise NotImplementedError

    def show_frame(self, frame: int) -> None:
        """Draw ``frame`` and time the redraw for the playback pace."""
        start = _time.perf_counter()
        self._draw(frame)
        took = _time.perf_counter() - start
        self.render_seconds = (
            took if not self.render_seconds else 0.7 * self.render_seconds + 0.3 * took
        )
        self._retime()

    def _retime(self) -> None:
        """Set the play button's step and tick for the chosen speed and the redraw time."""
        rate = self.fps * self.speed.value
        step, interval = playback_timing(
            rate, self.render_seconds, self.min_interval_ms, self.least_step
        )
        if self.play.step != step:
            self.play.step = step
        if self.play.interval != interval:
            self.play.interval = interval
        frames = "every frame" if step == 1 else f"1 frame in {step}"
        self.pace.value = (
            f"{self.speed.value:g}× real time: {frames}, {1000 / interval:.0f} pictures a second"
        )


class LivePlayer(_LiveControls):
    """A widget that plays and scrubs through the frames of ``xyz`` (T, M, 3) in a kernel.

    ``values`` maps names to per-frame arrays (T,) shown beside the face
    (blendshape weights, cleaning flags). ``time`` defaults to frame / ``fps``.
    The Play button keeps to the capture's clock at the chosen speed (0.25x,
    0.5x or 1x of ``fps``), advancing at least ``step`` frames per tick and
    ticking at most every ``min_interval_ms`` (default 40 ms); when redrawing
    is slower than that, it skips frames (:func:`playback_timing`).
    ``view`` is ``"3d"``, ``"front"`` or ``"side"``. Building it needs no
    frontend; the slider redraws only while a kernel runs.

    Parts: ``play`` (``ipywidgets.Play``, jslinked to ``slider``), ``slider``
    (``IntSlider`` over frames), ``speed`` (a ``Dropdown``), ``pace`` (a
    ``Label`` saying which frames playing shows), ``image``
    (``ipywidgets.Image`` holding the rendered face), ``info``
    (``ipywidgets.HTML`` with frame, time and values), ``figure`` and ``face``
    (the matplotlib ``Figure`` and its ``FaceArtists``). A slider change moves
    the existing artists and re-renders the PNG; there is no re-plotting and
    no Output widget, so it also builds headlessly.
    """

    def __init__(
        self,
        xyz: np.ndarray,
        names: Sequence[str] | None = None,
        values: Mapping[str, Sequence[float]] | None = None,
        time: Sequence[float] | None = None,
        fps: float = IEMOCAP_FPS,
        step: int = 1,
        view: View = "3d",
        title: str | None = None,
        *,
        figsize: tuple[float, float] = (3.6, 3.2),
        dpi: int = 90,
        min_interval_ms: int = 40,
    ) -> None:
        xyz, names, series, time_arr = _prepare(xyz, names, values, time, fps)
        self.xyz, self.time, self.values, self.title = xyz, time_arr, series, title

        # No layout engine (it would lay the figure out again on every redraw).
        self.figure = Figure(figsize=figsize, dpi=dpi)
        FigureCanvasAgg(self.figure)
        if view == "3d":
            ax = self.figure.add_axes((0.0, 0.0, 1.0, 1.0), projection="3d")
        else:
            ax = self.figure.add_axes((0.18, 0.12, 0.78, 0.84))
        self.face = FaceArtists(ax, names, view, markersize=3.5, legend=False)
        self.face.set_limits(xyz)

        self.image = widgets.Image(format="png")
        self.info = widgets.HTML()
        super().__init__(
            xyz.shape[0], fps, [widgets.HBox([self.image, self.info])],
            least_step=step, min_interval_ms=min_interval_ms,
        )  # fmt: skip
        self.show_frame(0)

    def _draw(self, frame: int) -> None:
        """Move the face to ``frame``, re-render it and refresh the text."""
        missing = self.face.set_frame(self.xyz[frame])
        buffer = io.BytesIO()
        self.figure.savefig(buffer, format="png")
        self.image.value = buffer.getvalue()
        self.info.value = self._info_html(frame, missing)

    def _info_html(self, frame: int, missing: int) -> str:
        lines = []
        if self.title:
            lines.append(f"<b>{html.escape(self.title)}</b>")
        lines.append(html.escape(_frame_caption(frame, len(self.time), self.time[frame])))
        if missing:
            lines.append(f"{missing} marker{'s' if missing > 1 else ''} missing")
        rows = "".join(
            f"<tr><td>{html.escape(k)}</td><td style='text-align:right'>"
            f"{html.escape(_format(v[frame]))}</td></tr>"
            for k, v in self.values.items()
        )
        table = f"<table style='font-size:11px'>{rows}</table>" if rows else ""
        return (
            "<div style='font-family:monospace;font-size:12px;padding-left:8px'>"
            + "<br>".join(lines)
            + table
            + "</div>"
        )


live_player = LivePlayer
"""The live player under the name the chapters use: ``live_player(xyz, names, values, time, ...)``."""


# ---------------------------------------------------------------- static player


def _animation_page(
    fig: Figure,
    draw: Callable[[int], list],
    n_frames: int,
    fps_display: float,
    default_mode: str,
    colours: int,
) -> HTML:
    """Render ``draw(0 .. n_frames-1)`` on ``fig`` into a self-contained HTML player."""
    draw(0)
    animation = FuncAnimation(
        fig, draw, frames=n_frames, interval=1000 / fps_display, blit=False, repeat=False
    )
    # Animation.to_jshtml, but with a cheap first encoding of frames that are re-encoded anyway
    quick = {"pil_kwargs": {"compress_level": 1}} if colours > 0 else {}
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder, "player.html")
        # matplotlib's stub says int, but any frame rate works (it sets the interval).
        writer = HTMLWriter(fps=fps_display, embed_frames=True, default_mode=default_mode)  # type: ignore[arg-type]
        animation.save(str(path), writer=writer, savefig_kwargs=quick)
        page = path.read_text()
    del animation
    fig.clear()
    return HTML(_stable_ids(_offline_icons(_shrink_frames(page, colours))))


def static_player(
    xyz: np.ndarray,
    names: Sequence[str] | None = None,
    values: Mapping[str, Sequence[float]] | None = None,
    time: Sequence[float] | None = None,
    frames: Sequence[int] | np.ndarray | None = None,
    max_frames: int = 80,
    view: View = "front",
    fps_display: float = 10,
    *,
    fps: float = IEMOCAP_FPS,
    title: str | None = None,
    figsize: tuple[float, float] | None = None,
    dpi: int = 90,
    default_mode: str = "once",
    colours: int = 64,
) -> HTML:
    """A self-contained HTML player (matplotlib jshtml) over at most ``max_frames`` frames.

    The frames are evenly spaced over the sequence, or taken from ``frames``
    (thinned to ``max_frames`` if needed). Each frame shows the face and, when
    ``values`` is given, a bar per value with its number; the frame number and
    time are in the title. Plays at ``fps_display`` frames per second;
    ``default_mode`` is ``"once"``, ``"loop"`` or ``"reflect"``. Non-numeric
    values are printed without a bar. ``colours`` is the size of the palette the
    frames are stored with (0: matplotlib's own RGBA PNGs, about 3x larger).

    Size at the defaults (measured, matplotlib 3.11.2): 80 frames of 55 markers
    with the 14 blendshape weights take about 0.6 MB, without values about
    0.18 MB (matplotlib's own RGBA frames would be about 2.2 MB).
    """
    xyz, names, series, time_arr = _prepare(xyz, names, values, time, fps)
    n_frames = xyz.shape[0]
    chosen = choose_frames(n_frames, frames, max_frames)

    if figsize is None:
        figsize = (5.2, 3.0) if series else (2.8, 3.0)
    # A bare Figure keeps the base canvas, whose draw_idle is a no-op, so that
    # each frame is rendered once (by savefig) rather than twice.
    fig = Figure(figsize=figsize, dpi=dpi)
    # Fixed axes rectangles and no layout engine: with an engine, savefig lays
    # the figure out again for every frame, which doubles the drawing time.
    width, height = figsize
    top = 1 - 0.4 / height
    projection = "3d" if view == "3d" else None
    if series:
        face_ax = fig.add_axes((0.0, 0.02, 0.4, top - 0.02), projection=projection)
        bar_left = 0.4 + 1.0 / width
        bar_ax = fig.add_axes((bar_left, 0.08, 1 - bar_left - 0.4 / width, top - 0.1))
    else:
        face_ax = fig.add_axes((0.02, 0.02, 0.96, top - 0.02), projection=projection)
        bar_ax = None
    face = FaceArtists(face_ax, names, view, markersize=3.0, legend=False)
    face.set_limits(xyz)
    face_ax.set_axis_off()  # no mm ticks in a player: cleaner, and ticks dominate drawing time
    if view == "3d":
        # without its axes the cube can be larger
        cast("Axes3D", face_ax).set_box_aspect((1, 1, 1), zoom=1.4)
    heading = fig.suptitle("", fontsize=8)

    bars, numbers = [], []
    numeric = {k: v.dtype.kind in "biuf" for k, v in series.items()}
    if bar_ax is not None:
        keys = list(series)
        columns: list[npt.ArrayLike] = [series[k].astype(float) for k in keys if numeric[k]] or [[]]
        table = np.column_stack(columns)
        finite = table[np.isfinite(table)]
        lo = min(0.0, float(finite.min())) if finite.size else 0.0
        hi = max(1.0, float(finite.max())) if finite.size else 1.0
        rows = np.arange(len(keys))
        bars = list(bar_ax.barh(rows, np.zeros(len(keys)), color="#4c72b0", height=0.7))
        numbers = [
            bar_ax.text(
                1.02,
                r,  # type: ignore[arg-type]  # a numpy integer; the stub asks for a float
                "",
                fontsize=6,
                va="center",
                transform=bar_ax.get_yaxis_transform(),
            )
            for r in rows
        ]
        bar_ax.set_xlim(lo, hi)
        bar_ax.set_ylim(len(keys) - 0.5, -0.5)
        bar_ax.set_yticks(rows, keys, fontsize=6)
        bar_ax.set_xticks([lo, hi], [f"{lo:g}", f"{hi:g}"], fontsize=6)
        bar_ax.tick_params(length=2, pad=1)
        for side in ("top", "right"):
            bar_ax.spines[side].set_visible(False)

    def draw(i: int) -> list:
        frame = int(chosen[i])
        face.set_frame(xyz[frame])
        caption = _frame_caption(frame, n_frames, time_arr[frame])
        heading.set_text(f"{title}\n{caption}" if title else caption)
        for bar, text, key in zip(bars, numbers, series, strict=True):
            value = series[key][frame]
            length = float(value) if numeric[key] and np.isfinite(float(value)) else 0.0
            bar.set_width(length)
            text.set_text(_format(value))
        return []

    return _animation_page(fig, draw, len(chosen), fps_display, default_mode, colours)


def image_player(
    images: np.ndarray,
    *,
    frames: Sequence[int] | np.ndarray | None = None,
    max_frames: int = 80,
    fps_display: float = 10,
    title: str | None = None,
    dpi: int = 100,
    default_mode: str = "once",
    colours: int = 64,
) -> HTML:
    """A static HTML player (like :func:`static_player`) over already rendered images.

    ``images`` is ``(T, h, w, 3)`` uint8, e.g. from
    :func:`retarget_lib.render.render_sequence` or
    :func:`retarget_lib.render.figure1_sequence`; at most ``max_frames`` of
    them (evenly spaced, or those in ``frames``) are shown at their own pixel size.
    """
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[3] != 3 or images.dtype != np.uint8:
        raise ValueError(
            f"image_player: images must be (T, h, w, 3) uint8, got {images.shape} {images.dtype}"
        )
    n_images, height, width = images.shape[:3]
    chosen = choose_frames(n_images, frames, max_frames)
    band = 24 if title else 0  # pixels for the title line
    fig = Figure(figsize=(width / dpi, (height + band) / dpi), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, height / (height + band)))
    ax.set_axis_off()
    shown = ax.imshow(images[chosen[0]], interpolation="nearest")
    heading = fig.suptitle("", fontsize=8, y=1 - 0.25 * band / (height + band)) if title else None

    def draw(i: int) -> list:
        shown.set_data(images[chosen[i]])
        if heading is not None:
            heading.set_text(f"{title}   (frame {int(chosen[i]) + 1} of {n_images})")
        return []

    return _animation_page(fig, draw, len(chosen), fps_display, default_mode, colours)


class LiveImagePlayer(_LiveControls):
    """A play button, slider and speed that show ``render(frame)`` for each frame, in a kernel.

    ``render`` returns an ``(h, w, 3)`` uint8 image; ``caption`` returns the
    text shown under it (by default the frame and its time at ``fps``).
    Rendering happens on demand, so long sequences cost nothing until they are
    watched; playing keeps to the capture's clock as :class:`LivePlayer` does.
    """

    def __init__(
        self,
        render: Callable[[int], np.ndarray],
        n_frames: int,
        *,
        caption: Callable[[int], str] | None = None,
        fps: float = IEMOCAP_FPS,
        step: int = 1,
        min_interval_ms: int = 40,
    ) -> None:
        if n_frames < 1:
            raise ValueError(f"LiveImagePlayer: n_frames must be at least 1, got {n_frames}")
        self.render, self.caption = render, caption
        self.image = widgets.Image(format="png")
        self.info = widgets.HTML()
        super().__init__(
            n_frames, fps, [self.image, self.info], least_step=step,
            min_interval_ms=min_interval_ms,
        )  # fmt: skip
        self.show_frame(0)

    def _draw(self, frame: int) -> None:
        """Render ``frame`` and show it, with its caption (or its frame and time)."""
        buffer = io.BytesIO()
        Image.fromarray(np.asarray(self.render(frame), dtype=np.uint8)).save(buffer, format="png")
        self.image.value = buffer.getvalue()
        text = (
            self.caption(frame)
            if self.caption
            else _frame_caption(frame, self.n_frames, frame / self.fps)
        )
        self.info.value = html.escape(text)


def player(
    xyz: np.ndarray,
    names: Sequence[str] | None = None,
    values: Mapping[str, Sequence[float]] | None = None,
    time: Sequence[float] | None = None,
    *,
    title: str | None = None,
    live: bool = False,
    live_view: View = "3d",
    static_view: View = "front",
    fps: float = IEMOCAP_FPS,
    frames: Sequence[int] | np.ndarray | None = None,
    max_frames: int = 80,
    fps_display: float = 10,
) -> HTML:
    """The static player, always; with ``live=True`` the live player is displayed too.

    Leave ``live`` False in stored chapters (the built page cannot run the
    widget); set it True when working in Jupyter to get every frame. For
    other options call ``static_player`` and ``live_player`` directly.
    """
    if live:
        display(live_player(xyz, names, values, time, fps=fps, view=live_view, title=title))
    return static_player(
        xyz,
        names,
        values,
        time,
        frames,
        max_frames,
        static_view,
        fps_display,
        fps=fps,
        title=title,
    )
