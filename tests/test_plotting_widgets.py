"""Tests of retarget_lib.plotting and retarget_lib.widgets (Agg backend, no frontend)."""

from __future__ import annotations

import base64
import re

import matplotlib

matplotlib.use("Agg")

import ipywidgets
import matplotlib.pyplot as plt
import numpy as np
import pytest
from IPython.display import HTML
from ipywidgets.widgets.widget_link import Link
from matplotlib.colors import to_hex, to_rgba

from retarget_lib import markers, plotting, widgets
from retarget_lib.markers import (
    BLENDSHAPES,
    FACE_MARKERS,
    FIGURE1_GROUPS,
    MARKERS,
)

RED, GREEN, BLUE, GREY = (to_rgba(c) for c in ("red", "green", "blue", "grey"))

# A rough, left/right symmetric neutral face (mm, nose tip at the origin), after
# the placement table of the IEMOCAP format notes.
_LEFT = {
    "CH3": (26, 36, -60), "FH3": (25, 37, 97), "LLID": (33, 29, 44), "LNSTRL": (15, 18, 1),
    "LC1": (50, 61, -46), "LC2": (60, 60, -21), "LC3": (62, 53, 24), "LC4": (30, 31, -19),
    "LC5": (44, 33, -2), "LC6": (21, 27, 9), "LC7": (43, 35, 14), "LC8": (17, 30, 22),
    "LBM0": (27, 26, 65), "LBM1": (18, 29, 82), "LBM2": (38, 39, 80), "LBM3": (47, 38, 65),
    "LBRO1": (6, 19, 58), "LBRO2": (30, 27, 51), "LBRO3": (48, 33, 53), "LBRO4": (61, 51, 45),
    "Mou5": (28, 35, -35), "Mou4": (11, 19, -22), "Mou6": (13, 26, -51), "LHD": (50, 55, 126),
}  # fmt: skip
_MIDDLE = {
    "CH2": (0, 27, -65), "FH2": (0, 25, 80), "MH": (0, 19, 40), "MNOSE": (0, 12, 22),
    "TNOSE": (0, 0, 0), "Mou3": (0, 18, -22), "Mou7": (0, 25, -53),
}  # fmt: skip
_MIRROR = {
    "CH3": "CH1", "FH3": "FH1", "LLID": "RLID", "LNSTRL": "RNSTRL",
    "Mou5": "Mou1", "Mou4": "Mou2", "Mou6": "Mou8", "LHD": "RHD",
}  # fmt: skip


def neutral_face() -> np.ndarray:
    """The 55 markers of a neutral face, shape (55, 3)."""
    where = dict(_MIDDLE)
    for name, (x, y, z) in _LEFT.items():
        where[name] = (x, y, z)
        where[_MIRROR.get(name, "R" + name[1:])] = (-x, y, z)
    return np.array([where[m] for m in MARKERS], dtype=float)


def talking_face(n_frames: int = 120, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(time, xyz) of a face whose jaw opens and closes once a second, with a little noise."""
    rng = np.random.default_rng(seed)
    time = np.arange(n_frames) / 120.0
    xyz = neutral_face()[None] + rng.normal(0.0, 0.2, (n_frames, 55, 3))
    jaw = 10.0 * (0.5 - 0.5 * np.cos(2 * np.pi * time))
    for name in ("CH1", "CH2", "CH3", "Mou6", "Mou7", "Mou8"):
        xyz[:, MARKERS.index(name), 2] -= jaw
    return time, xyz


def jshtml_frames(page: str) -> list[bytes]:
    """The PNG images embedded in a jshtml page, in frame order."""
    found = re.findall(r'frames\[(\d+)\] = "data:image/png;base64,([^"]*)"', page)
    assert [int(i) for i, _ in found] == list(range(len(found)))
    return [base64.b64decode(data) for _, data in found]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# ----------------------------------------------------------------- plotting


def test_marker_colours_follow_figure_1():
    colours = [to_rgba(c) for c in markers.marker_colours(MARKERS)]
    assert len(colours) == 55
    expected = {"eyes": RED, "lower": GREEN, "upper": BLUE}
    for group, names in FIGURE1_GROUPS.items():
        for name in names:
            assert colours[MARKERS.index(name)] == expected[group], name
    assert colours[MARKERS.index("LHD")] == GREY
    assert colours[MARKERS.index("RHD")] == GREY
    # the 53 face markers are all in a group; spelling variants are accepted
    assert GREY not in [to_rgba(c) for c in markers.marker_colours(FACE_MARKERS)]
    assert to_rgba(markers.marker_colours(["MOU1", "LBR01"])[0]) == GREEN


def test_plot_face_front_colours_points_and_orientation():
    frame = neutral_face()
    ax = plotting.plot_face(frame)
    assert isinstance(ax, plt.Axes)
    lines = {line.get_gid(): line for line in ax.lines}
    assert set(lines) == {"eyes", "lower", "upper", "other"}
    assert to_rgba(lines["eyes"].get_color()) == RED
    assert to_rgba(lines["lower"].get_color()) == GREEN
    assert to_rgba(lines["upper"].get_color()) == BLUE
    assert to_rgba(lines["other"].get_color()) == GREY
    assert sum(len(line.get_xdata()) for line in lines.values()) == 55
    # eyes: the eight eye markers, drawn at their x (horizontal) and z (vertical)
    eyes = sorted(MARKERS.index(n) for n in FIGURE1_GROUPS["eyes"])
    np.testing.assert_array_equal(lines["eyes"].get_xdata(), frame[eyes, 0])
    np.testing.assert_array_equal(lines["eyes"].get_ydata(), frame[eyes, 2])
    # the subject's left (LLID, +x) appears on the viewer's right
    assert not ax.xaxis_inverted()
    left, right = frame[MARKERS.index("LLID"), 0], frame[MARKERS.index("RLID"), 0]
    assert left > right
    assert "missing" not in ax.texts[-1].get_text()


def test_plot_face_skips_nan_markers_and_counts_them():
    frame = neutral_face()
    frame[MARKERS.index("LLID")] = np.nan
    frame[MARKERS.index("Mou3"), 1] = np.nan  # one coordinate is enough to drop a marker
    ax = plotting.plot_face(frame, view="side", labels=True)
    lines = {line.get_gid(): line for line in ax.lines}
    assert len(lines["eyes"].get_xdata()) == len(FIGURE1_GROUPS["eyes"]) - 1
    assert len(lines["lower"].get_xdata()) == len(FIGURE1_GROUPS["lower"]) - 1
    assert sum(len(line.get_xdata()) for line in lines.values()) == 53
    for line in lines.values():
        assert np.isfinite(line.get_xydata()).all()
    # side view: y horizontal
    upper = sorted(MARKERS.index(n) for n in FIGURE1_GROUPS["upper"])
    np.testing.assert_array_equal(lines["upper"].get_xdata(), frame[upper, 1])
    texts = {t.get_text(): t for t in ax.texts}
    assert "2 of 55 markers missing" in texts
    assert texts["MH"].get_visible() and not texts["LLID"].get_visible()


def test_plot_face_3d_equal_aspect_and_view_checks():
    frame = neutral_face()[:53]
    ax = plotting.plot_face(frame, view="3d")
    assert ax.name == "3d"
    lines = {line.get_gid(): line for line in ax.lines}
    assert "other" not in lines  # 53 face markers: no head markers
    assert all(len(c) == 8 for c in lines["eyes"].get_data_3d())
    spans = [np.diff(lim)[0] for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    assert np.allclose(spans, spans[0])
    with pytest.raises(ValueError, match="3-D"):
        plotting.plot_face(frame, ax=plt.figure().add_subplot(), view="3d")
    with pytest.raises(ValueError, match="view"):
        plotting.plot_face(frame, view="top")
    with pytest.raises(ValueError, match="names"):
        plotting.plot_face(frame[:10])


def test_plot_trajectories_keeps_gaps():
    time, xyz = talking_face(240)
    llid = MARKERS.index("LLID")
    xyz[50:70, llid] = np.nan
    xyz[100, llid] = np.nan
    _, ax = plt.subplots()
    out = plotting.plot_trajectories(time, xyz, MARKERS, markers=["LLID", "Mou7", "CH2"], ax=ax)
    assert out is ax
    assert [line.get_label() for line in ax.lines] == ["LLID", "Mou7", "CH2"]
    y = np.asarray(ax.lines[0].get_ydata(), dtype=float)
    assert np.isnan(y[50:70]).all() and np.isnan(y[100]) and np.isfinite(y[:50]).all()
    np.testing.assert_allclose(ax.lines[1].get_ydata(), xyz[:, MARKERS.index("Mou7"), 2])
    assert len(ax.patches) == 2  # one shaded span per gap
    x_ax = plotting.plot_trajectories(time, xyz, markers=["Mou1"], axis="x")
    np.testing.assert_allclose(x_ax.lines[0].get_ydata(), xyz[:, MARKERS.index("Mou1"), 0])
    with pytest.raises(ValueError):
        plotting.plot_trajectories(time, xyz, markers=["Mou1"], axis="w")


def test_plot_timeline_spans_and_colours():
    time = np.arange(10) / 10
    labels = ["neu", "neu", "angry", "angry", "exc", "exc", "angry", "sad", "sad", "sad"]
    ax = plotting.plot_timeline(time, labels)
    bars = {c.get_gid(): c for c in ax.collections}
    assert set(bars) == {"neutral", "angry", "other", "sad"}
    assert len(bars["angry"].get_paths()) == 2  # two separate angry runs
    assert len(bars["sad"].get_paths()) == 1
    for name, bars_of in bars.items():
        assert to_rgba(bars_of.get_facecolor()[0]) == to_rgba(plotting.EXPRESSION_COLOURS[name])
    assert ax.get_xlim() == pytest.approx((0.0, 1.0))
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["angry", "neutral", "sad", "other"]  # fixed order, present ones only
    with pytest.raises(ValueError):
        plotting.plot_timeline(time, labels[:5])


def test_plot_weights_heatmap_and_lines():
    time = np.arange(50) / 120
    weights = np.random.default_rng(1).random((50, 14))
    ax = plotting.plot_weights(time, weights)
    (image,) = ax.images
    assert image.get_array().shape == (14, 50)
    np.testing.assert_allclose(image.get_array()[3], weights[:, 3])
    assert image.get_clim() == (0.0, 1.0)
    assert [t.get_text() for t in ax.get_yticklabels()] == list(BLENDSHAPES)
    lines_ax = plotting.plot_weights(time, weights, kind="lines")
    assert len(lines_ax.lines) == 14 + 14  # a curve and a baseline per blendshape
    with pytest.raises(ValueError):
        plotting.plot_weights(time, weights[:, :13])


# ------------------------------------------------------------------- widgets


def test_choose_frames():
    assert widgets.choose_frames(10, max_frames=80).tolist() == list(range(10))
    picked = widgets.choose_frames(1000, max_frames=80)
    assert len(picked) == 80 and picked[0] == 0 and picked[-1] == 999
    assert np.ptp(np.diff(picked)) <= 1  # evenly spaced
    assert widgets.choose_frames(1000, frames=[5, 7, 9]).tolist() == [5, 7, 9]
    assert len(widgets.choose_frames(1000, frames=np.arange(0, 1000, 2), max_frames=7)) == 7
    with pytest.raises(IndexError):
        widgets.choose_frames(10, frames=[3, 10])


def test_static_player_frames_and_subsampling():
    time, xyz = talking_face(300)
    open_figures = plt.get_fignums()
    html = widgets.static_player(xyz, time=time, max_frames=12)
    assert isinstance(html, HTML)
    page = html.data
    assert '<div class="animation">' in page and "new Animation(frames" in page
    frames = jshtml_frames(page)
    assert len(frames) == 12 and "new Array(12)" in page
    assert frames[0] != frames[6]  # the jaw has moved: frames are really redrawn
    assert all(f.startswith(b"\x89PNG") for f in frames)
    assert plt.get_fignums() == open_figures  # nothing left for the inline backend
    assert len(jshtml_frames(widgets.static_player(xyz, frames=[0, 150, 299]).data)) == 3
    assert len(jshtml_frames(widgets.static_player(xyz[:5], max_frames=80).data)) == 5


def test_static_player_ids_are_deterministic(monkeypatch):
    monkeypatch.setattr(widgets, "_ids_seen", {})
    _, xyz = talking_face(40)
    first = widgets.static_player(xyz, max_frames=3).data
    second = widgets.static_player(xyz, max_frames=3).data
    id1 = re.search(r'id="_anim_img(\w+)"', first).group(1)
    id2 = re.search(r'id="_anim_img(\w+)"', second).group(1)
    assert re.fullmatch(r"[0-9a-f]{16}", id1)  # derived from the content, not a uuid4
    assert id2 == id1 + "_1"  # an identical second player on the page gets its own id
    assert second.replace(id2, id1) == first
    assert f"anim{id1}.play_animation()" in first


@pytest.mark.slow
def test_static_player_size_for_80_frames_with_weights():
    """80 frames of 55 markers plus the 14 blendshape bars stay under 1 MB (measured 0.59 MB)."""
    time, xyz = talking_face(960)
    weights = {b: np.linspace(0, 1, 960) ** (k + 1) for k, b in enumerate(BLENDSHAPES)}
    page = widgets.static_player(xyz, values=weights, time=time).data
    assert len(jshtml_frames(page)) == 80
    assert len(page.encode()) < 1_000_000


def test_live_player_slider_redraws_in_place():
    time, xyz = talking_face(120)
    xyz[30, MARKERS.index("LLID")] = np.nan
    flags = np.zeros(120, dtype=bool)
    flags[30] = True
    player = widgets.live_player(xyz, values={"mouth_open": time, "LLID dropped": flags})
    assert isinstance(player, ipywidgets.Widget)
    assert player.slider.max == 119 and player.slider.min == 0 and player.play.max == 119
    assert isinstance(player.link, Link)
    assert (player.link.source, player.link.target) == (
        (player.play, "value"),
        (player.slider, "value"),
    )
    lower = player.face.lines["lower"]
    chin_before = np.array(lower.get_data_3d()[2])
    image_before, info_before = player.image.value, player.info.value
    assert "frame 1 of 120" in info_before and "no" in info_before
    player.slider.value = 60  # half a second: jaw wide open
    assert lower is player.face.lines["lower"]  # same artist, moved
    assert np.array(lower.get_data_3d()[2]).min() < chin_before.min() - 5
    assert player.image.value != image_before
    assert "frame 61 of 120" in player.info.value and "0.500" in player.info.value
    player.slider.value = 30
    assert len(player.face.lines["eyes"].get_data_3d()[0]) == 7
    assert "1 marker missing" in player.info.value and "yes" in player.info.value
    with pytest.raises(ValueError):
        widgets.live_player(xyz, values={"short": np.zeros(5)})


def test_live_player_front_view():
    _, xyz = talking_face(20)
    player = widgets.live_player(xyz[:, :53], view="front", fps=120, step=4)
    assert player.play.step >= 4  # at least the step asked for ...
    assert player.play.interval == round(1000 * player.play.step / 120)  # ... on the real clock
    eyes = player.face.lines["eyes"]
    before = np.array(eyes.get_xdata())
    player.slider.value = 19
    assert not np.array_equal(before, eyes.get_xdata())


def test_player_is_static_unless_asked(monkeypatch):
    _, xyz = talking_face(20)
    shown = []
    monkeypatch.setattr(widgets, "display", shown.append)
    html = widgets.player(xyz, max_frames=3)
    assert isinstance(html, HTML) and shown == []
    html = widgets.player(xyz, max_frames=3, live=True)
    assert isinstance(html, HTML) and len(jshtml_frames(html.data)) == 3
    assert len(shown) == 1 and isinstance(shown[0], widgets.LivePlayer)


def test_expression_legend_lists_every_expression():
    from retarget_lib.markers import EXPRESSIONS
    from retarget_lib.plotting import EXPRESSION_COLOURS, expression_legend

    fig, ax = plt.subplots()
    legend = expression_legend(ax)
    assert [t.get_text() for t in legend.get_texts()] == [*EXPRESSIONS, "other"]
    colours = [to_hex(h.get_facecolor()) for h in legend.legend_handles]
    assert colours == [EXPRESSION_COLOURS[e] for e in (*EXPRESSIONS, "other")]
    plt.close(fig)


def test_static_player_needs_no_cdn():
    page = widgets.static_player(
        np.zeros((3, 55, 3)) + np.arange(55)[None, :, None], max_frames=3
    ).data
    assert "font-awesome" not in page and 'class="fa ' not in page
    assert "&#x25B6;" in page  # the play button is a plain character
    assert "http://" not in page and "https://" not in page


def test_image_player_embeds_the_chosen_images():
    images = np.zeros((30, 40, 60, 3), dtype=np.uint8)
    images[:, :, :, 0] = np.arange(30)[:, None, None] * 8  # every image a different red
    page = widgets.image_player(images, max_frames=10, title="test").data
    assert len(re.findall(r"frames\[\d+\] = ", page)) == 10
    assert "font-awesome" not in page
    with pytest.raises(ValueError, match=r"\(T, h, w, 3\) uint8"):
        widgets.image_player(images.astype(float))


def test_live_image_player_renders_on_demand():
    calls = []

    def render(i):
        calls.append(i)
        return np.full((8, 8, 3), i, dtype=np.uint8)

    player = widgets.LiveImagePlayer(render, 5, caption=lambda i: f"frame {i}")
    first = player.image.value
    player.slider.value = 3
    assert calls == [0, 3] and player.image.value != first and player.info.value == "frame 3"
    assert player.slider.max == 4
    plain = widgets.LiveImagePlayer(render, 5, fps=60)
    plain.slider.value = 3
    assert plain.info.value == "frame 4 of 5   t = 0.050 s"
    with pytest.raises(ValueError, match="at least 1"):
        widgets.LiveImagePlayer(render, 0)


def test_plot_fold_costs_draws_one_line_per_fold_and_the_mean():
    from retarget_lib.plotting import plot_fold_costs

    fig, ax = plt.subplots()
    plot_fold_costs({"a": [2, 2, 2, 2, 2, 10], "b": [1, 1, 1, 1, 3, 7]}, ax, title="t")
    lines = ax.get_lines()
    assert len(lines) == 6
    np.testing.assert_allclose(lines[-1].get_ydata(), [1.0, 0.7])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["a", "b"]
    with pytest.raises(ValueError, match="positions"):
        plot_fold_costs({"a": [1] * 5}, ax, x=[1, 2])
    plt.close(fig)


def test_playback_keeps_to_the_capture_clock_by_skipping_frames():
    # fast redraws: one frame a tick at the 40 ms floor would be slow motion, so 5 frames a tick
    assert widgets.playback_timing(120, 0.001) == (5, 42)
    assert widgets.playback_timing(30, 0.001) == (2, 67)  # 2 frames in 66.7 ms
    assert widgets.playback_timing(10, 0.001) == (1, 100)  # every frame, at its own time
    # slow redraws (80 ms): ticks of at least 100 ms, 12 frames of 120 fps each
    assert widgets.playback_timing(120, 0.080) == (12, 100)
    assert widgets.playback_timing(30, 0.080) == (3, 100)  # quarter speed: 1 in 3
    assert widgets.playback_timing(120, 0.001, least_step=8) == (8, 67)
    for rate in (7.5, 30.0, 60.0, 120.0):
        for render in (0.0, 0.013, 0.05, 0.3):
            step, interval = widgets.playback_timing(rate, render)
            assert interval >= 40 and interval >= 1250 * render - 1000 / rate
            assert abs(1000 * step / interval - rate) / rate < 0.02  # real time, to rounding
    with pytest.raises(ValueError, match="positive number of frames a second, got 0"):
        widgets.playback_timing(0, 0.01)


def test_live_players_set_their_pace_from_the_speed_and_the_redraw_time():
    _, xyz = talking_face(240)
    player = widgets.live_player(xyz)
    assert [value for _, value in player.speed.options] == [0.25, 0.5, 1.0]
    assert player.speed.value == 1.0 and player.render_seconds > 0
    rate = 1000 * player.play.step / player.play.interval
    assert abs(rate - 120) / 120 < 0.02 and "1× real time" in player.pace.value
    player.speed.value = 0.25
    rate = 1000 * player.play.step / player.play.interval
    assert abs(rate - 30) / 30 < 0.02 and "0.25× real time" in player.pace.value
    player.render_seconds = 0.2  # as if redraws took 200 ms: 250 ms ticks of 7.5 frames
    player.speed.value = 1.0
    assert (player.play.step, player.play.interval) == (30, 250)
    assert player.pace.value == "1× real time: 1 frame in 30, 4 pictures a second"


def test_a_live_player_says_in_one_line_what_it_needs_before_its_kernel_runs():
    _, xyz = talking_face(20)
    for player in (
        widgets.live_player(xyz),
        widgets.LiveImagePlayer(lambda i: np.zeros((4, 4, 3), np.uint8), 2399),
    ):
        text = player._repr_mimebundle_()["text/plain"]
        assert "run the cells above it" in text and "\n" not in text
        assert text.endswith("to play it.") and len(text) <= 110  # not cut by ipywidgets


def test_chapters_are_stored_with_each_live_players_line_and_no_widget():
    """scripts/chapters.py stores a live player's text line only; every stored chapter does."""
    import json
    import sys
    from pathlib import Path

    import nbformat

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "scripts"))
    from chapters import WIDGET_VIEW, toc_chapters, without_widgets

    _, xyz = talking_face(20)
    bundle = widgets.live_player(xyz)._repr_mimebundle_()
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(outputs=[nbformat.v4.new_output("display_data", bundle)])]
    nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {}}}
    without_widgets(nb)
    assert "widgets" not in nb.metadata
    assert dict(nb.cells[0].outputs[0].data) == {"text/plain": bundle["text/plain"]}
    for path in toc_chapters():
        stored = json.loads(path.read_text(encoding="utf-8"))
        assert "widgets" not in stored["metadata"], path.name
        views = [
            o
            for c in stored["cells"]
            for o in c.get("outputs", [])
            if WIDGET_VIEW in o.get("data", {})
        ]
        assert not views, f"{path.name}: a widget view is stored; run bash scripts/execute.sh on it"
