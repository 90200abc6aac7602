"""Rendering the characters: pictures that change with the weights, Figure 1, videos.

pyrender is only reached through ``retarget_lib.render`` (which picks the
OpenGL platform before OpenGL loads), so these tests can share a process with
the others.
"""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from retarget_lib import render
from retarget_lib.characters import CHARACTERS, load_character
from retarget_lib.markers import BLENDSHAPES, FACE_MARKERS, MARKERS, neutral_layout

B = {name: i for i, name in enumerate(BLENDSHAPES)}
M = {name: i for i, name in enumerate(FACE_MARKERS)}
SIZE = (192, 192)

try:
    render.check((16, 16))
    HAVE_GL = True
except render.RenderUnavailableError:  # pragma: no cover - machines without OSMesa/EGL
    HAVE_GL = False
needs_gl = pytest.mark.skipif(not HAVE_GL, reason="no offscreen OpenGL on this machine")


def one(*names: str, value: float = 1.0) -> np.ndarray:
    w = np.zeros(len(BLENDSHAPES))
    for n in names:
        w[B[n]] = value
    return w


def box_around(character, names: list[str], size=SIZE, pad: int = 6, weights=None):
    """Pixel box (row0, row1, col0, col1) around some markers (neutral and posed)."""
    pts = [character.marker_positions()[[M[n] for n in names]]]
    if weights is not None:
        pts.append(character.marker_positions(weights)[[M[n] for n in names]])
    uv = render.project_points(character, np.concatenate(pts), size)
    c0, r0 = np.floor(uv.min(axis=0)).astype(int) - pad
    c1, r1 = np.ceil(uv.max(axis=0)).astype(int) + pad
    return max(r0, 0), min(r1, size[1]), max(c0, 0), min(c1, size[0])


def changed(a: np.ndarray, b: np.ndarray, box) -> float:
    """Fraction of pixels in ``box`` that differ noticeably."""
    r0, r1, c0, c1 = box
    diff = np.abs(a[r0:r1, c0:c1].astype(int) - b[r0:r1, c0:c1].astype(int)).max(axis=2)
    return float((diff > 12).mean())


@pytest.fixture(scope="module")
def neutral():
    if not HAVE_GL:
        pytest.skip("no offscreen OpenGL on this machine")
    return {name: render.render_character(name, None, SIZE) for name in CHARACTERS}


# ------------------------------------------------------------------ single frames


@needs_gl
def test_platform_was_chosen_before_opengl_loaded(neutral):
    assert os.environ["PYOPENGL_PLATFORM"] in render.PLATFORMS


@needs_gl
@pytest.mark.parametrize("name", CHARACTERS)
def test_render_shape_dtype_and_content(name, neutral):
    img = neutral[name]
    assert img.shape == (SIZE[1], SIZE[0], 3) and img.dtype == np.uint8
    bg = np.array(render.DEFAULT_BACKGROUND)
    assert np.array_equal(img[0, 0], bg)  # a corner shows the background
    covered = np.any(img != bg, axis=2).mean()
    assert 0.25 < covered < 0.95  # the head fills much of the frame, not all of it
    wide = render.render_character(name, None, (160, 96))
    assert wide.shape == (96, 160, 3)


@pytest.mark.slow
@needs_gl
def test_same_input_same_pixels(neutral):
    w = one("smile", "left_eye_closed", value=0.7)
    a = render.render_character("human", w, SIZE)
    b = render.render_character("human", w, SIZE)
    assert np.array_equal(a, b)
    render.clear_render_cache()  # a fresh renderer gives the same picture too
    c = render.render_character("human", w, SIZE)
    assert np.array_equal(a, c)
    assert np.array_equal(render.render_character("human", None, SIZE), neutral["human"])


@needs_gl
@pytest.mark.parametrize("name", CHARACTERS)
def test_closing_an_eye_changes_that_eye_only(name, neutral):
    c = load_character(name)
    eye_l = box_around(c, ["LLID", "LC8", "LC3"], pad=4)
    eye_r = box_around(c, ["RLID", "RC8", "RC3"], pad=4)
    mouth = box_around(c, ["Mou1", "Mou5", "Mou3", "Mou7"])
    closed = render.render_character(c, one("left_eye_closed"), SIZE)
    assert changed(neutral[name], closed, eye_l) > 0.08
    assert changed(neutral[name], closed, eye_r) < 0.01
    assert changed(neutral[name], closed, mouth) < 0.01
    # The white of the eye disappears under the lid.
    r0, r1, c0, c1 = eye_l

    def white(img: np.ndarray) -> int:
        """Bright, colourless pixels: the sclera (skin is bright too, but tinted)."""
        part = img[r0:r1, c0:c1].astype(int)
        return int(((part.min(axis=2) > 190) & (np.ptp(part, axis=2) < 22)).sum())

    if name != "beast":  # the beast's eyes are yellow
        assert white(neutral[name]) > 5 and white(closed) <= white(neutral[name]) // 4


@needs_gl
@pytest.mark.parametrize("name", CHARACTERS)
def test_opening_the_mouth_changes_the_mouth_region(name, neutral):
    c = load_character(name)
    w = one("mouth_open")
    mouth = box_around(c, ["Mou1", "Mou5", "Mou3", "Mou7"], weights=w)
    eyes = box_around(c, ["LLID", "RLID", "LC8", "RC8"])
    opened = render.render_character(c, w, SIZE)
    assert changed(neutral[name], opened, mouth) > 0.1
    assert changed(neutral[name], opened, eyes) < 0.01
    # The open mouth shows its dark inside.
    r0, r1, c0, c1 = mouth
    dark = lambda img: int((img[r0:r1, c0:c1].max(axis=2) < 90).sum())  # noqa: E731
    assert dark(opened) > dark(neutral[name]) + 10


@needs_gl
def test_brows_up_changes_the_brows(neutral):
    c = load_character("human")
    w = one("left_brow_up")
    brow = box_around(c, ["LBRO1", "LBRO2", "LBRO3", "LBRO4"], weights=w)
    img = render.render_character(c, w, SIZE)
    assert changed(neutral["human"], img, brow) > 0.05


@needs_gl
def test_camera_and_background(neutral):
    bg = (10, 200, 30)
    img = render.render_character("beast", None, SIZE, background=bg)
    assert np.array_equal(img[0, 0], bg)
    assert np.array_equal(render.render_character("beast", None, SIZE, background=(0.0, 0.5, 1.0))[0, 0],
                          [0, 128, 255])  # fmt: skip
    close = render.render_character("beast", None, SIZE, camera=render.Camera(zoom=2.0))
    turned = render.render_character("beast", None, SIZE, camera=render.Camera(azimuth_deg=40))
    bgd = np.array(render.DEFAULT_BACKGROUND)
    assert np.any(close != bgd, axis=2).mean() > np.any(neutral["beast"] != bgd, axis=2).mean()
    assert not np.array_equal(turned, neutral["beast"])
    # Back to the default view: the cached scene follows the camera.
    assert np.array_equal(render.render_character("beast", None, SIZE), neutral["beast"])


@needs_gl
def test_project_points_lands_markers_on_the_face():
    c = load_character("cartoon")
    uv = render.project_points(c, c.marker_positions(), SIZE)
    assert uv.shape == (len(FACE_MARKERS), 2)
    assert np.all((uv >= 0) & (uv < SIZE[0]))
    # The character's left (+x) is on the viewer's right; up is up.
    assert uv[M["LLID"], 0] > uv[M["RLID"], 0]
    assert uv[M["FH2"], 1] < uv[M["TNOSE"], 1] < uv[M["CH2"], 1]


@needs_gl
def test_naive_render_matches_the_cached_one():
    w = one("angry")
    assert np.array_equal(
        render.render_naive("human", w, SIZE), render.render_character("human", w, SIZE)
    )


# ------------------------------------------------------------------ sequences


@needs_gl
def test_render_sequence_matches_single_frames():
    w = np.stack([np.zeros(14), one("mouth_open"), one("smile", value=0.5)])
    frames = render.render_sequence("cartoon", w, SIZE, progress=False)
    assert frames.shape == (3, SIZE[1], SIZE[0], 3) and frames.dtype == np.uint8
    for t in range(3):
        assert np.array_equal(frames[t], render.render_character("cartoon", w[t], SIZE))
    assert not np.array_equal(frames[0], frames[1])


@needs_gl
def test_a_character_of_53_shapes_renders_its_controls():
    from retarget_lib.characters import scan_controls
    from retarget_lib.facekit import thesis_mix_matrix

    controls = scan_controls()
    smile = one("smile", value=0.6)
    frames = render.render_sequence(
        controls, np.stack([np.zeros(53), smile @ thesis_mix_matrix()]), SIZE, progress=False
    )
    assert np.array_equal(frames[0], render.render_character("scan", None, SIZE))
    assert np.abs(frames[1].astype(int) - render.render_character("scan", smile, SIZE)).max() <= 2
    with pytest.raises(ValueError, match=r"\(T, 53\)"):
        render.render_sequence(controls, np.zeros((2, 14)), SIZE)


@pytest.mark.slow
@needs_gl
def test_one_renderer_per_character_and_size():
    render.clear_render_cache()
    for _ in range(3):
        render.render_character("human", None, SIZE)
    render.render_sequence("human", np.zeros((2, 14)), SIZE)
    assert len(render.scene._STAGES) == 1
    render.render_character("human", None, (64, 64))
    assert len(render.scene._STAGES) == 2


# ------------------------------------------------------------------ markers and Figure 1


def test_render_markers_colours_by_region():
    xyz = neutral_layout()
    img = render.render_markers(xyz, (200, 200))
    assert img.shape == (200, 200, 3) and img.dtype == np.uint8
    px = img.reshape(-1, 3).astype(int)
    red = ((px[:, 0] > 180) & (px[:, 1] < 80) & (px[:, 2] < 80)).sum()
    green = ((px[:, 1] > 100) & (px[:, 0] < 80) & (px[:, 2] < 80)).sum()
    blue = ((px[:, 2] > 180) & (px[:, 0] < 80) & (px[:, 1] < 80)).sum()
    assert red > 20 and green > 20 and blue > 20
    assert blue > red  # more upper-face markers than eye markers
    face = render.render_markers(xyz[:53], (200, 200))
    assert not np.array_equal(face, img)  # the grey head markers are gone
    gaps = xyz.copy()
    gaps[:10] = np.nan  # missing markers are left out, not drawn
    assert (
        render.render_markers(gaps, (200, 200), bounds=render.marker_bounds(xyz)).shape == img.shape
    )
    with pytest.raises(ValueError, match="53 or 55"):
        render.render_markers(xyz[:40], (64, 64))
    with pytest.raises(ValueError, match="no finite"):
        render.render_markers(np.full((53, 3), np.nan), (64, 64))


def test_markers_front_view_is_not_mirrored():
    xyz = neutral_layout()
    img = render.render_markers(xyz, (300, 300), background=(0, 0, 0))
    x0, x1, z0, z1 = render.marker_bounds(xyz)
    col = lambda name: (xyz[MARKERS.index(name), 0] - x0) / (x1 - x0) * 300  # noqa: E731
    assert col("LC3") > 150 > col("RC3")  # the subject's left is on the viewer's right
    r = round((z1 - xyz[MARKERS.index("LC3"), 2]) / (z1 - z0) * 300)
    c = round(col("LC3"))
    assert img[r - 1 : r + 2, c - 1 : c + 2].max() > 0


@needs_gl
def test_figure1_layout():
    xyz = neutral_layout()
    wa, wb = one("angry", value=0.8), one("angry", "mouth_open", value=0.5)
    size = (96, 96)
    fig1 = render.figure1(["human"], wa, xyz, wb, size=size)
    fig3 = render.figure1(("human", "cartoon", "beast"), wa, xyz, wb, size=size, title="Frame 400")
    assert fig1.dtype == np.uint8 and fig1.ndim == 3
    assert fig3.shape[1] == fig1.shape[1] > 3 * size[0]
    assert fig3.shape[0] - fig1.shape[0] > 2 * size[1]  # one row per character (and a title)
    assert fig3.shape[0] > 3 * size[1]
    # Method A's tile is the character render, the middle tile the markers.
    lay = render.figure._Layout(1, *size)
    y, x = lay.cell(0, 0)
    assert np.array_equal(fig1[y : y + size[1], x : x + size[0]],
                          render.render_character("human", wa, size))  # fmt: skip
    y, x = lay.cell(0, 1)
    assert np.array_equal(fig1[y : y + size[1], x : x + size[0]], render.render_markers(xyz, size))
    y, x = lay.cell(0, 2)
    assert np.array_equal(fig1[y : y + size[1], x : x + size[0]],
                          render.render_character("human", wb, size))  # fmt: skip
    with pytest.raises(ValueError, match="two strings"):
        render.figure1(["human"], wa, xyz, wb, labels=("only one",), size=size)


@needs_gl
def test_figure1_sequence():
    xyz = np.stack([neutral_layout()] * 3)
    xyz[1, :, 2] += 2.0
    w = np.stack([np.zeros(14), one("smile"), one("left_eye_closed")])
    frames = render.figure1_sequence(
        ["beast", "human"], w, xyz, w[::-1], size=(64, 64), progress=False
    )
    assert frames.shape[0] == 3 and frames.dtype == np.uint8
    still = render.figure1(["beast", "human"], w[2], xyz[2], w[0], size=(64, 64),
                           bounds=render.marker_bounds(xyz))  # fmt: skip
    assert np.array_equal(frames[2], still)
    with pytest.raises(ValueError, match="frame counts"):
        render.figure1_sequence(["beast"], w[:2], xyz, w, size=(64, 64))


# ------------------------------------------------------------------ files


def test_write_mp4_reads_back(tmp_path):
    import imageio.v2 as imageio

    rng = np.random.default_rng(0)
    frames = np.repeat(np.linspace(0, 255, 12).astype(np.uint8)[:, None, None, None], 3, axis=3)
    frames = np.broadcast_to(frames, (12, 48, 64, 3)) + rng.integers(
        0, 3, (12, 48, 64, 3), dtype=np.uint8
    )
    path = render.write_mp4(frames, tmp_path / "clip.mp4", fps=24)
    assert path.exists() and path.stat().st_size > 0
    with imageio.get_reader(path) as reader:
        back = [f for f in reader]
        assert reader.get_meta_data()["fps"] == pytest.approx(24, rel=0.01)
    assert len(back) == 12 and back[0].shape == (48, 64, 3)
    assert abs(float(back[-1].mean()) - float(frames[-1].mean())) < 12  # roughly the same picture
    odd = render.write_mp4(frames[:5, :47, :63], tmp_path / "odd.mp4")  # padded to even sizes
    with imageio.get_reader(odd) as reader:
        assert reader.count_frames() == 5


def test_write_frames(tmp_path):
    import imageio.v3 as iio

    frames = np.zeros((3, 20, 30, 3), dtype=np.uint8)
    frames[1, :, :, 0] = 255
    paths = render.write_frames(frames, tmp_path / "png")
    assert [p.name for p in paths] == ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    assert np.array_equal(iio.imread(paths[1]), frames[1])


@needs_gl
def test_rendered_clip_round_trip(tmp_path):
    import imageio.v2 as imageio

    w = np.linspace(0, 1, 6)[:, None] * one("mouth_open")[None, :]
    frames = render.render_sequence("human", w, (96, 96))
    with imageio.get_reader(render.write_mp4(frames, tmp_path / "open.mp4", fps=10)) as reader:
        assert reader.count_frames() == 6


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: render.render_character("human", np.zeros(13), SIZE), ValueError, "shape"),
        (lambda: render.render_character("human", np.zeros((2, 14)), SIZE), ValueError, "render_sequence"),
        (lambda: render.render_character("human", one("smile", value=1.5), SIZE), ValueError, r"\[0, 1\]"),
        (lambda: render.render_character("human", None, (4, 4)), ValueError, "size"),
        (lambda: render.render_character("human", None, "big"), ValueError, "size"),
        (lambda: render.render_character("human", None, SIZE, background=(1, 2)), ValueError, "RGB"),
        (lambda: render.render_character("human", None, SIZE, background=(300, 0, 0)), ValueError, "0..255"),
        (lambda: render.render_character(42, None, SIZE), TypeError, "Character"),
        (lambda: render.render_character("robot", None, SIZE), ValueError, "unknown character"),
        (lambda: render.render_sequence("human", np.zeros(14), SIZE), ValueError, r"\(T, 14\)"),
        (lambda: render.Camera(zoom=0), ValueError, "zoom"),
        (lambda: render.Camera(yfov_deg=200), ValueError, "yfov"),
        (lambda: render.write_mp4(np.zeros((2, 8, 8, 3)), "x.mp4"), ValueError, "uint8"),
        (lambda: render.write_mp4(np.zeros((2, 8, 8), np.uint8), "x.mp4"), ValueError, "frames"),
        (lambda: render.write_mp4(np.zeros((2, 8, 8, 3), np.uint8), "x.avi"), ValueError, "mp4"),
        (lambda: render.write_mp4(np.zeros((2, 8, 8, 3), np.uint8), "x.mp4", fps=0), ValueError, "fps"),
        (lambda: render.write_frames(np.zeros((0, 8, 8, 3), np.uint8), "x"), ValueError, "frames"),
    ],
)  # fmt: skip
def test_bad_arguments_are_refused_clearly(call, error, match):
    if not HAVE_GL and "render_" in repr(call.__code__.co_names):
        pytest.skip("no offscreen OpenGL on this machine")
    with pytest.raises(error, match=match):
        call()


@needs_gl
def test_clip_accepts_raw_predictions():
    raw = one("smile", value=1.3)
    raw[B["frown"]] = -0.2
    img = render.render_character("human", raw, SIZE, clip=True)
    assert np.array_equal(img, render.render_character("human", one("smile"), SIZE))


@needs_gl
def test_a_scanned_actor_wears_her_markers_on_her_own_head():
    from retarget_lib.characters import scanned_head
    from retarget_lib.plotting import plot_on_render
    from retarget_lib.synth import scan

    actor = scan.actor(1, "F")
    head = scanned_head(actor.identity)
    generic = load_character("scan")
    assert head.mirror is None and head.faces is generic.faces
    assert np.abs(head.vertices - generic.vertices).max() > 1.0  # her own face, not the generic one
    image = render.render_character(head, None, SIZE)
    uv = render.project_points(head, actor.neutral()[: len(FACE_MARKERS)], SIZE)
    rows, cols = np.round(uv[:, 1]).astype(int), np.round(uv[:, 0]).astype(int)
    inside = (rows >= 0) & (rows < SIZE[1]) & (cols >= 0) & (cols < SIZE[0])
    assert inside.all()
    background = np.array(render.DEFAULT_BACKGROUND)
    on_face = np.abs(image[rows, cols].astype(int) - background).sum(axis=1) > 30
    assert on_face.mean() > 0.95  # every face marker projects onto the rendered head
    fig, ax = plt.subplots()
    plot_on_render(head, actor.neutral(), ax=ax, size=SIZE, title="placed")
    assert (
        len(ax.collections[0].get_offsets()) == len(actor.neutral()) and ax.get_title() == "placed"
    )
    plt.close(fig)
