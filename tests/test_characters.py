"""The characters: meshes, blendshape deltas, marker maps and weight checks.

Most tests run on all four characters. Those that rely on how the procedural
ones are built (their part names such as ``lid_upper_l``, exact mirror
symmetry, the split mouth row) run on ``PROCEDURAL`` only; the scanned head
(``scan``, the ICT Face Model Light) has its own checks at the end.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from retarget_lib import characters
from retarget_lib.characters import CHARACTERS, Character, load_character, unity_weights
from retarget_lib.facekit import ARKIT_NAMES, CONTROL, load_face_model, thesis_mix_matrix
from retarget_lib.markers import (
    BLENDSHAPE_MARKERS,
    BLENDSHAPES,
    EYELID_RULE,
    FACE_MARKERS,
    mirror_index,
)

B = {name: i for i, name in enumerate(BLENDSHAPES)}
M = {name: i for i, name in enumerate(FACE_MARKERS)}
MIRROR = mirror_index()[: len(FACE_MARKERS)]
PROCEDURAL = ("human", "cartoon", "beast")
"""The characters built in code; the fourth, ``scan``, is a scanned head."""
MIRROR_ATOL = {"scan": 0.5}
"""How far (mm) a vertex may sit from its mirror vertex's reflection; 1e-6 for the others."""


@pytest.fixture(scope="module", params=CHARACTERS)
def ch(request) -> Character:
    return load_character(request.param)


@pytest.fixture(scope="module", params=PROCEDURAL)
def proc(request) -> Character:
    return load_character(request.param)


@pytest.fixture(scope="module")
def scan() -> Character:
    return load_character("scan")


def one(*names: str, value: float = 1.0) -> np.ndarray:
    w = np.zeros(len(BLENDSHAPES))
    for n in names:
        w[B[n]] = value
    return w


def vertex_mirror(c: Character) -> np.ndarray:
    m = c.mirror
    assert m is not None and m.shape == (c.n_vertices,)
    assert np.array_equal(m[m], np.arange(c.n_vertices))  # an involution
    atol = MIRROR_ATOL.get(c.name, 1e-6)
    assert np.allclose(c.vertices[m] * [-1.0, 1.0, 1.0], c.vertices, atol=atol)
    return m


# ------------------------------------------------------------------ mesh


def test_counts_types_and_shapes(ch):
    v, f = ch.vertices, ch.faces
    # The procedural meshes are kept light; the scan is the model's 20,846 vertices.
    assert 3000 <= ch.n_vertices <= (20000 if ch.name in PROCEDURAL else 21000)
    assert v.shape == (ch.n_vertices, 3) and v.dtype == np.float64
    assert f.ndim == 2 and f.shape[1] == 3 and len(f) >= 5000
    assert np.issubdtype(f.dtype, np.integer) and f.min() >= 0 and f.max() < len(v)
    assert ch.deltas.shape == (len(BLENDSHAPES), len(v), 3)
    assert ch.colours.shape == (len(v), 4) and ch.colours.dtype == np.uint8
    assert np.all(ch.colours[:, 3] == 255)
    assert ch.marker_vertex.shape == (len(FACE_MARKERS),)
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(ch.deltas))
    # Every vertex is used by some triangle, and no triangle repeats a vertex.
    assert len(np.unique(f)) == len(v)
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))


def test_parts_cover_the_mesh(ch):
    idx = np.concatenate(list(ch.parts.values()))
    assert np.array_equal(np.sort(idx), np.arange(ch.n_vertices))
    own = ("lid_upper_l", "lid_upper_r", "brow") if ch.name in PROCEDURAL else ()
    for part in ("head", "eyeball", "mouth_inside", "teeth_upper", "teeth_lower", *own):
        assert len(ch.parts[part]) > 0, part


def test_load_is_cached_read_only_and_quick():
    for name in CHARACTERS:
        assert load_character(name) is load_character(name)
    c = load_character("human")
    with pytest.raises(ValueError):
        c.vertices[0, 0] = 1.0
    with pytest.raises(ValueError):
        c.deltas[0, 0, 0] = 1.0
    t0 = time.perf_counter()
    fresh = characters._from_design(characters._designs.human())
    assert time.perf_counter() - t0 < 2.0  # under 1 s on a normal machine; slack for CI
    # Deterministic: a second build is identical.
    assert np.array_equal(fresh.vertices, c.vertices)
    assert np.array_equal(fresh.deltas, c.deltas)
    assert np.array_equal(fresh.colours, c.colours)
    assert np.array_equal(fresh.marker_vertex, c.marker_vertex)


def test_unknown_character_is_refused():
    with pytest.raises(ValueError, match="unknown character 'robot'"):
        load_character("robot")


def test_axes_nose_tip_at_origin_face_towards_minus_y(ch):
    tip = ch.vertices[ch.marker_vertex[M["TNOSE"]]]
    assert np.allclose(tip, 0.0, atol=1e-6)
    head = ch.vertices[ch.parts["head"]]
    assert head[:, 1].max() > 100.0  # the back of the head is far behind the face
    front = head[(np.abs(head[:, 0]) < 15) & (np.abs(head[:, 2]) < 15)]
    assert front[:, 1].min() > -3.0  # nothing around the nose stands much in front of its tip
    # +x is the character's left: the left lids (the scan has no lid parts) and markers have x > 0.
    if ch.name in PROCEDURAL:
        assert np.all(ch.vertices[ch.parts["lid_upper_l"], 0] > 0)
        assert np.all(ch.vertices[ch.parts["lid_upper_r"], 0] < 0)
    assert ch.vertices[ch.marker_vertex[M["LLID"]], 0] > 0
    assert ch.vertices[ch.marker_vertex[M["RLID"]], 0] < 0


def test_mesh_is_left_right_symmetric(ch):
    mirror = vertex_mirror(ch)
    assert np.array_equal(ch.colours[mirror], ch.colours)


def test_frame_box_holds_the_face(ch):
    lo, hi = ch.frame
    face = ch.marker_positions()
    assert np.all(face >= lo - 1e-6) and np.all(face <= hi + 1e-6)


# ------------------------------------------------------------------ markers


def test_marker_vertices_are_valid_and_distinct(ch):
    mv = ch.marker_vertex
    assert np.issubdtype(mv.dtype, np.integer)
    assert mv.min() >= 0 and mv.max() < ch.n_vertices
    assert len(np.unique(mv)) == len(mv)
    head = set(ch.parts["head"].tolist())
    for name, v in zip(FACE_MARKERS, mv, strict=True):
        if name.endswith("LID") and ch.name in PROCEDURAL:  # the scan's lids are head skin
            side = "l" if name == "LLID" else "r"
            assert v in set(ch.parts[f"lid_upper_{side}"].tolist()), name
        else:
            assert v in head, name


def test_markers_are_anatomically_placed(ch):
    p = ch.marker_positions()
    x = dict(zip(FACE_MARKERS, p[:, 0], strict=True))
    z = dict(zip(FACE_MARKERS, p[:, 2], strict=True))
    for lid, cheek in EYELID_RULE:
        assert z[lid] > z[cheek] + 3.0, (lid, cheek)
    assert x["Mou1"] < -5.0 and x["Mou5"] > 5.0  # the right corner on the character's right
    mouth_chin = ["CH1", "CH2", "CH3", *(f"Mou{i}" for i in range(1, 9))]
    assert min(mouth_chin, key=z.get) == "CH2"
    midline = ["FH2", "MH", "MNOSE", "TNOSE", "Mou3", "Mou7", "CH2"]
    heights = [z[n] for n in midline]
    assert heights == sorted(heights, reverse=True), dict(zip(midline, heights, strict=True))
    for n in midline:
        assert abs(x[n]) < 1e-9, n
    for side in "LR":
        assert min(z[f"{side}BRO{i}"] for i in range(1, 5)) > z[f"{side}LID"] - 3.0
        assert z[f"{side}BM1"] > z[f"{side}BRO1"]  # forehead above the brow
    assert z["Mou3"] > z["Mou5"] > z["Mou7"]  # upper lip, corner, lower lip
    assert z["FH2"] > max(z[f"LBRO{i}"] for i in range(1, 5))


def test_markers_are_symmetric(ch):
    p = ch.marker_positions()
    assert np.allclose(p[MIRROR] * [-1.0, 1.0, 1.0], p, atol=1e-6)


def test_marker_positions_and_deltas(ch):
    mv = ch.marker_vertex
    assert np.array_equal(ch.marker_positions(), ch.vertices[mv])
    w = one("smile", "left_eye_closed", value=0.6)
    assert np.allclose(ch.marker_positions(w), ch.pose(w)[mv])
    many = np.stack([w, one("mouth_open"), np.zeros(14)])
    got = ch.marker_positions(many)
    assert got.shape == (3, len(FACE_MARKERS), 3)
    assert np.allclose(got[1], ch.pose(many[1])[mv])
    md = ch.marker_deltas()
    assert md.shape == (len(BLENDSHAPES), len(FACE_MARKERS), 3)
    assert np.array_equal(md, ch.deltas[:, mv])


# ------------------------------------------------------------------ poses


def test_pose_zero_is_neutral_and_pose_is_linear(ch):
    assert np.array_equal(ch.pose(np.zeros(14)), ch.vertices)
    rng = np.random.default_rng(3)
    a, b = rng.random(14) * 0.5, rng.random(14) * 0.5
    lhs = ch.pose(a + b) - ch.vertices
    rhs = (ch.pose(a) - ch.vertices) + (ch.pose(b) - ch.vertices)
    assert np.allclose(lhs, rhs, atol=1e-9)
    assert np.allclose(ch.pose(one("mouth_open")), ch.vertices + ch.deltas[B["mouth_open"]])
    batch = ch.pose(np.stack([a, b]))
    assert batch.shape == (2, ch.n_vertices, 3)
    assert np.allclose(batch[1], ch.pose(b))


@pytest.mark.parametrize(
    "bad",
    [np.zeros(13), np.zeros((2, 3, 14)), one("smile", value=1.1), one("frown", value=-0.01),
     one("smile", value=np.nan), [[0.5] * 14, [0.5] * 13]],
)  # fmt: skip
@pytest.mark.parametrize("name", CHARACTERS)
def test_pose_rejects_bad_weights(name, bad):
    c = load_character(name)
    with pytest.raises(ValueError):
        c.pose(bad)
    with pytest.raises(ValueError):
        c.marker_positions(bad)


def test_pose_tolerates_rounding_at_the_ends():
    c = load_character("human")
    w = one("smile", value=1.0 + 1e-10)
    w[B["frown"]] = -1e-10
    assert np.allclose(c.pose(w), c.pose(one("smile")))


def test_each_blendshape_moves_its_own_region_most(ch):
    md = np.linalg.norm(ch.marker_deltas(), axis=2)
    for name, spec in BLENDSHAPE_MARKERS.items():
        own = {m for m, _ in spec}
        top = FACE_MARKERS[int(np.argmax(md[B[name]]))]
        assert top in own, (name, top, sorted(own))
    for name in BLENDSHAPES:
        assert md[B[name]].max() > 2.0, name  # every shape visibly moves some marker


def test_blendshapes_move_the_right_way(ch):
    d = {n: ch.marker_deltas()[B[n]] for n in BLENDSHAPES}
    assert d["mouth_open"][M["CH2"], 2] < -7.0  # the chin drops
    assert d["mouth_open"][M["Mou7"], 2] < -10.0  # and the lower lip more than enough to read
    assert d["mouth_open"][M["Mou3"], 2] > -2.0  # the upper lip stays
    assert d["left_eye_closed"][M["LLID"], 2] < -5.0  # the lid comes down
    # The other lid stays: exactly for the procedural ones, to scan noise for the scan.
    assert np.abs(d["left_eye_closed"][M["RLID"]]).max() <= (0.0 if ch.name in PROCEDURAL else 0.01)
    assert d["left_brow_up"][M["LBRO2"], 2] > 5.0
    assert d["left_brow_up"][M["RBRO2"], 2] < 0.3 * d["left_brow_up"][M["LBRO2"], 2]
    assert d["mouth_smile"][M["Mou5"], 2] > 3.0 and d["mouth_smile"][M["Mou5"], 0] > 0
    assert d["mouth_frown"][M["Mou5"], 2] < -3.0
    assert d["mouth_narrow"][M["Mou5"], 0] < -3.0 and d["mouth_narrow"][M["Mou1"], 0] > 3.0
    assert d["surprised"][M["LBRO2"], 2] > 5.0 and d["surprised"][M["CH2"], 2] < -3.0
    assert d["angry"][M["LBRO1"], 2] < -2.0  # inner brows pulled down


def test_eye_closed_moves_only_that_eyes_lids(proc):
    ch = proc
    for side in ("l", "r"):
        name = "left_eye_closed" if side == "l" else "right_eye_closed"
        moved = np.flatnonzero(np.abs(ch.deltas[B[name]]).max(axis=1) > 0)
        lids = set(ch.parts[f"lid_upper_{side}"].tolist()) | set(
            ch.parts[f"lid_lower_{side}"].tolist()
        )
        assert set(moved.tolist()) <= lids
        assert len(moved) > 100


def test_left_and_right_shapes_mirror_each_other(proc):
    ch = proc
    mirror = vertex_mirror(ch)
    flip = np.array([-1.0, 1.0, 1.0])
    for left, right in (("left_eye_closed", "right_eye_closed"),
                        ("left_eye_squint", "right_eye_squint"),
                        ("left_brow_up", "right_brow_up")):  # fmt: skip
        assert np.allclose(ch.deltas[B[right]][mirror], ch.deltas[B[left]] * flip, atol=1e-9)
    for sym in ("smile", "mouth_open", "mouth_narrow", "angry"):
        assert np.allclose(ch.deltas[B[sym]][mirror], ch.deltas[B[sym]] * flip, atol=1e-9)


def _eye_weights(rng: np.random.Generator) -> np.ndarray:
    """Random mixes plus every 0/1 corner of the shapes that move the left lids."""
    rand = rng.random((400, 14))
    names = ("angry", "frown", "smile", "surprised", "left_eye_squint", "left_eye_closed")
    corners = np.array(list(itertools.product([0.0, 1.0], repeat=len(names))))
    grid = np.zeros((len(corners) * 5, 14))
    for k, t in enumerate(np.linspace(0.2, 1.0, 5)):
        block = grid[k * len(corners) : (k + 1) * len(corners)]
        block[:, [B[n] for n in names]] = corners
        block[:, B["left_eye_closed"]] *= t
    return np.concatenate([rand, grid])


def test_lids_never_dip_into_the_eyeball(proc):
    ch = proc
    w = _eye_weights(np.random.default_rng(5))
    ball = ch.vertices[ch.parts["eyeball"]]
    left = ball[ball[:, 0] > 0]
    centre = 0.5 * (left.min(axis=0) + left.max(axis=0))
    radius = 0.5 * (left[:, 0].max() - left[:, 0].min())
    for part in ("lid_upper_l", "lid_lower_l"):
        idx = ch.parts[part]
        pos = ch.vertices[idx] + np.einsum("tk,kvj->tvj", w, ch.deltas[:, idx])
        clearance = np.linalg.norm(pos - centre, axis=2).min() - radius
        assert clearance > 0.1, (part, clearance)


def _front_column(pos: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Lid vertices in a thin vertical slice through the eye centre, on its front half."""
    return pos[(np.abs(pos[:, 0] - centre[0]) < 2.0) & (pos[:, 1] < centre[1] - 2.0)]


def test_upper_lid_comes_down_past_the_lower_lid(proc):
    """Open at rest; at eye_closed = 1 the upper lid's edge reaches the lower lid's edge."""
    ch = proc
    up, low = ch.parts["lid_upper_l"], ch.parts["lid_lower_l"]
    ball = ch.vertices[ch.parts["eyeball"]]
    left = ball[ball[:, 0] > 0]
    centre = 0.5 * (left.min(axis=0) + left.max(axis=0))
    for w, open_ in ((np.zeros(14), True), (one("left_eye_closed"), False)):
        pos = ch.pose(w)
        upper_edge = _front_column(pos[up], centre)[:, 2].min()
        lower_edge = _front_column(pos[low], centre)[:, 2].max()
        if open_:
            assert upper_edge - lower_edge > 0.5 * (centre[2] - ball[:, 2].min())
        else:
            assert upper_edge <= lower_edge + 1e-6


def test_lips_never_cross(proc):
    ch = proc
    head = ch.parts["head"]
    pos = ch.vertices[head]
    key = np.round(pos, 9)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    dup = np.flatnonzero(counts[inverse.ravel()] == 2)
    groups = {}
    for i in dup:
        groups.setdefault(int(inverse.ravel()[i]), []).append(int(head[i]))
    pairs = np.array(list(groups.values()))
    assert len(pairs) >= 10  # the split mouth row
    drop = ch.deltas[B["mouth_open"], :, 2]
    upper = np.where(drop[pairs[:, 0]] > drop[pairs[:, 1]], pairs[:, 0], pairs[:, 1])
    lower = np.where(drop[pairs[:, 0]] > drop[pairs[:, 1]], pairs[:, 1], pairs[:, 0])
    rng = np.random.default_rng(9)
    w = np.concatenate([rng.random((500, 14)), (rng.random((300, 14)) > 0.5).astype(float)])
    zu = ch.vertices[upper, 2] + w @ ch.deltas[:, upper, 2]
    zl = ch.vertices[lower, 2] + w @ ch.deltas[:, lower, 2]
    assert np.all(zl <= zu + 1e-9)
    assert (zu - zl).max() > 10.0  # and they do part


# ------------------------------------------------------------------ unity, trimesh


def test_unity_weights_are_times_100():
    w = np.linspace(0.0, 1.0, 14)
    assert np.allclose(unity_weights(w), w * 100.0)
    c = load_character("beast")
    many = np.stack([w, w[::-1]])
    assert np.allclose(c.unity_weights(many), many * 100.0)
    assert unity_weights(np.ones(14)).max() == 100.0
    with pytest.raises(ValueError):
        unity_weights(np.full(14, 1.5))
    with pytest.raises(ValueError):
        unity_weights(np.zeros(12))


def test_to_trimesh(ch):
    mesh = ch.to_trimesh()
    assert len(mesh.vertices) == ch.n_vertices and len(mesh.faces) == len(ch.faces)
    assert np.array_equal(mesh.visual.vertex_colors, ch.colours)
    posed = ch.to_trimesh(one("mouth_open"))
    assert np.allclose(posed.vertices, ch.pose(one("mouth_open")))
    with pytest.raises(ValueError):
        ch.to_trimesh(np.zeros((2, 14)))


def test_character_validates_its_arrays():
    c = load_character("cartoon")
    with pytest.raises(ValueError, match="deltas"):
        Character(c.name, c.vertices, c.faces, c.deltas[:, :10], c.colours, c.marker_vertex)
    with pytest.raises(ValueError, match="colours"):
        Character(c.name, c.vertices, c.faces, c.deltas, c.colours[:, :3], c.marker_vertex)
    assert "cartoon" in repr(c) and str(c.n_vertices) in repr(c)


# ------------------------------------------------------------------ the scanned head


def test_scan_is_the_generic_ict_head_with_the_thesis_mix(scan):
    model = load_face_model()
    assert np.array_equal(scan.vertices, model.neutral)  # no identity
    assert np.array_equal(scan.faces, model.triangles)  # already wound outwards, not flipped
    mix = thesis_mix_matrix()
    want = np.einsum("kc,cvj->kvj", mix, model.expression_deltas)
    assert np.allclose(scan.deltas, want, atol=1e-9)
    k = B["mouth_open"]
    assert np.allclose(scan.deltas[k], np.tensordot(mix[k], model.expression_deltas, 1))
    assert scan.shading == "soft" and "ICT Face Model Light" in scan.description
    assert "MIT" in scan.description
    for arr in (scan.vertices, scan.deltas, scan.colours, scan.marker_vertex, scan.frame):
        assert not arr.flags.writeable


def test_scan_faces_point_outwards(scan):
    face = np.zeros(scan.n_vertices, bool)
    face[load_face_model().region("face")] = True
    tri = scan.vertices[scan.faces[face[scan.faces].all(axis=1)]]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    out = np.einsum("ij,ij->i", normal, tri.mean(axis=1) - [0.0, 90.0, 10.0]) > 0
    assert out.mean() > 0.75


def test_scan_marker_vertices_sit_on_the_face_at_the_marker_feet(scan):
    from retarget_lib.synth.scan import place_markers

    model = load_face_model()
    feet = place_markers(model, model.neutral).on_skin(model, model.neutral)[: len(FACE_MARKERS)]
    assert np.all(np.isin(scan.marker_vertex, model.region("face")))
    gap = np.linalg.norm(scan.vertices[scan.marker_vertex] - feet, axis=1)
    assert gap.max() < 3.0, dict(zip(FACE_MARKERS, gap.round(2), strict=True))


def test_scan_left_eye_closed_moves_the_left_lid_only(scan):
    d = scan.deltas[B["left_eye_closed"]]
    assert d[scan.marker_vertex[M["LLID"]], 2] < -5.0  # several mm down
    assert np.abs(d[scan.marker_vertex[M["RLID"]]]).max() < 0.05  # barely at all
    moved = np.linalg.norm(d, axis=1) > 0.1  # scanned shapes carry sub-0.1 mm noise elsewhere
    assert moved.sum() > 100 and np.all(scan.vertices[moved, 0] > 0)


def test_scan_mouth_open_drops_the_chin(scan):
    d = scan.marker_deltas()[B["mouth_open"]]
    for name in ("CH1", "CH2", "CH3"):
        assert d[M[name], 2] < -10.0, name
    assert d[M["CH2"], 2] < d[M["Mou3"], 2] - 10.0  # the jaw, not the upper lip


def test_scan_left_and_right_shapes_nearly_mirror_each_other(scan):
    """Scanned shapes are not exactly symmetric: within 5 % (root-mean-square) of their size."""
    mirror = vertex_mirror(scan)
    flip = np.array([-1.0, 1.0, 1.0])

    def rel(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(a - b) / np.linalg.norm(b))

    for left, right in (("left_eye_closed", "right_eye_closed"),
                        ("left_eye_squint", "right_eye_squint"),
                        ("left_brow_up", "right_brow_up")):  # fmt: skip
        assert rel(scan.deltas[B[right]][mirror], scan.deltas[B[left]] * flip) < 0.05, left
    for sym in ("smile", "mouth_open", "mouth_narrow", "angry"):
        assert rel(scan.deltas[B[sym]][mirror], scan.deltas[B[sym]] * flip) < 0.05, sym


def test_scan_colours(scan):
    model = load_face_model()
    rgb = scan.colours[:, :3].astype(int)
    skin = rgb[model.region("face", "head_and_neck")]
    assert len(np.unique(skin, axis=0)) == 1  # one plain skin tone
    r, g, b = skin[0]
    assert r > g > b > 100
    mouth = rgb[model.region("mouth_socket")]
    assert np.all((mouth[:, 0] > 2 * mouth[:, 1]) & (mouth.max(axis=1) < 140))  # dark red
    assert np.all(rgb[model.region("teeth")].min(axis=1) > 200)  # off-white
    for eye in ("eyeball_left", "eyeball_right"):
        idx = model.region(eye)
        p = scan.vertices[idx]
        centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
        front = idx[np.argmin(p[:, 1])]  # the front of the cornea
        back = idx[np.argmax(p[:, 1])]
        assert rgb[front].max() < 60 and rgb[back].min() > 200, eye
        side = idx[np.argmax(np.abs(p[:, 0] - centre[0]))]
        assert rgb[side].min() > 200  # white at the side


def test_the_scan_controls_character_has_the_models_53_shapes():
    scan, controls = load_character("scan"), characters.scan_controls()
    model = load_face_model()
    assert controls.names == ARKIT_NAMES and controls.deltas.shape == (53, scan.n_vertices, 3)
    assert repr(controls).endswith("53 blendshapes)") and characters.scan_controls() is controls
    np.testing.assert_array_equal(controls.vertices, scan.vertices)
    w = np.zeros(53)
    w[CONTROL["jawOpen"]] = 1.0
    np.testing.assert_allclose(
        controls.pose(w) - scan.vertices, model.expression_deltas[CONTROL["jawOpen"]], atol=1e-6
    )
    # the thesis's 14 are the fixed mixes of the controls: the same face either way
    mix = np.random.default_rng(0).random(14) * 0.5
    np.testing.assert_allclose(controls.pose(mix @ thesis_mix_matrix()), scan.pose(mix), atol=1e-4)
    assert controls.marker_deltas().shape == (53, 53, 3)
    with pytest.raises(ValueError, match=r"shape \(53,\) or \(T, 53\)"):
        controls.pose(np.zeros(14))
    assert controls.unity_weights(w).max() == 100.0
