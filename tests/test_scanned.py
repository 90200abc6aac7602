"""The scanned actor: marker placement, motion, IEMOCAP's dialog statistics and written sessions."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

from retarget_lib import data, facekit
from retarget_lib.align import face_size
from retarget_lib.facekit import ARKIT_NAMES, CONTROL
from retarget_lib.iemocap import open_session, read_mocap
from retarget_lib.markers import EYELID_RULE, MARKERS, mirror_index
from retarget_lib.synth import controls, load_ground_truth, scan, scanned

M = {name: i for i, name in enumerate(MARKERS)}


@pytest.fixture(scope="module")
def actor() -> scan.ScannedActor:
    return scan.actor(1, "F")


def one(name: str, value: float = 1.0) -> np.ndarray:
    c = np.zeros((1, len(ARKIT_NAMES)))
    c[0, CONTROL[name]] = value
    return c


def test_markers_sit_on_the_skin_at_their_places(actor):
    model = facekit.load_face_model()
    head = model.head(actor.identity)
    rest = actor.neutral()
    np.testing.assert_array_equal(rest[M["TNOSE"]], 0.0)
    feet = actor.placement.on_skin(model, head)
    # each face marker's foot is on the face region's skin, near the landmark-aligned layout
    face = model.neutral[model.region("face")]
    assert np.linalg.norm(feet[0] - face, axis=1).min() < 5
    # anatomy: lids above their cheek markers, brows above lids, chin below mouth, left at +x
    for lid, cheek in EYELID_RULE:
        assert rest[M[lid], 2] > rest[M[cheek], 2] + 5
    assert rest[M["LBRO2"], 2] > rest[M["LLID"], 2] > rest[M["Mou3"], 2] > rest[M["CH2"], 2]
    assert rest[M["Mou5"], 0] > 15 and rest[M["Mou1"], 0] < -15
    # the layout's left/right pairs land as mirror images, to within the face's own asymmetry
    mirror = mirror_index()
    gap = np.linalg.norm(rest[mirror] * [-1.0, 1.0, 1.0] - rest, axis=1)
    assert np.median(gap) < 4.0


def test_closest_triangle_resolves_ties_the_same_way_everywhere():
    # 12 and 7 tie on distance to within rounding; 7's centroid is nearer; 3 is farther
    dist = np.array([0.5, 0.5 + 1e-13, 0.50001])
    assert scan._closest_triangle(np.array([12, 7, 3]), dist, np.array([2.0, 1.0, 0.0])) == 7
    # ... and when the centroids tie too, the lower number
    assert scan._closest_triangle(np.array([12, 7, 3]), dist, np.array([1.0, 1.0, 0.0])) == 7
    assert scan._closest_triangle(np.array([7, 12, 3]), dist, np.array([1.0, 1.0, 0.0])) == 7
    assert scan._closest_triangle(np.array([12, 7, 3]), dist[::-1].copy(), np.zeros(3)) == 3


@pytest.mark.slow
def test_placement_does_not_hang_on_the_last_bits_of_the_head():
    # Another BLAS kernel computes the head in another order, which moves its vertices by
    # an ulp or so. Session 1's male nose tip projects onto an edge that two triangles
    # share, so a plain argmin picked one or the other by those bits (and every marker of
    # the head-fixed frame moved with TNOSE).
    model = facekit.load_face_model()
    rng = np.random.default_rng(0)
    for who in [(1, "M"), (1, "F"), (2, "F")]:
        head = model.head(scan.actor_identity(*who))
        base = scan.place_markers(model, head)
        for _ in range(4):
            shaken = head * (1 + 4e-16 * rng.standard_normal(head.shape))
            np.testing.assert_array_equal(scan.place_markers(model, shaken).triangle, base.triangle)
    assert scan.actor(1, "M").placement.triangle[M["TNOSE"]] == 9379


def test_markers_are_lifted_along_the_normal(actor):
    model = facekit.load_face_model()
    feet = actor.placement.on_skin(model, model.head(actor.identity))
    free = actor.positions(np.zeros((1, 53)), head_fixed=False)[0]
    np.testing.assert_allclose(
        np.linalg.norm(free - feet, axis=1), scan.MARKER_OFFSET_MM, atol=1e-9
    )
    assert ((free - feet)[:, 1] < 0.5).mean() > 0.9  # outwards: mostly towards the camera (-y)
    np.testing.assert_allclose(actor.neutral(), free - free[M["TNOSE"]])


def test_controls_move_the_right_markers(actor):
    rest = actor.neutral()
    blink = actor.positions(one("eyeBlink_L"))[0] - rest
    assert blink[M["LLID"], 2] < -5 and np.linalg.norm(blink[M["RLID"]]) < 0.5
    jaw = actor.positions(one("jawOpen"))[0] - rest
    assert jaw[M["CH2"], 2] < -15 and np.linalg.norm(jaw[M["FH2"]]) < 1.0  # TNOSE dips a little
    smile = actor.positions(one("mouthSmile_L"))[0] - rest
    assert smile[M["Mou5"], 2] > 2 and np.linalg.norm(smile[M["Mou1"]]) < 1.0
    np.testing.assert_allclose(actor.positions(np.zeros((5, 53)))[:, M["TNOSE"]], 0.0)
    with pytest.raises(ValueError, match=r"controls must have shape \(T, 53\)"):
        actor.positions(np.zeros((3, 14)))


def test_positions_do_not_depend_on_the_block_size(actor):
    c = np.random.default_rng(1).random((scan._CHUNK + 77, 53)) * 0.5
    whole = actor.positions(c)
    parts = np.concatenate([actor.positions(c[:100]), actor.positions(c[100:])])
    np.testing.assert_allclose(whole, parts, rtol=0, atol=1e-9)


def test_ten_distinct_actors_with_the_larger_face_male():
    identities = {(s, g): scan.actor_identity(s, g) for s in scan.SESSIONS for g in scan.GENDERS}
    assert len({w.tobytes() for w in identities.values()}) == 10
    np.testing.assert_array_equal(scan.actor_identity(3, "M"), identities[3, "M"])
    model = facekit.load_face_model()
    for s in scan.SESSIONS:
        size = {g: face_size(model.head(identities[s, g])[model.landmarks]) for g in "FM"}
        assert size["M"] > size["F"]
    with pytest.raises(ValueError, match="session must be one of"):
        scan.actor_identity(6, "F")
    with pytest.raises(ValueError, match="gender must be one of"):
        scan.actor_identity(1, "X")


def test_dialog_plans_have_iemocap_statistics():
    labels, durations = Counter(), []
    for s in scan.SESSIONS:
        for g in scan.GENDERS:
            for plan in scanned.session_plans(s, g, scanned.PAPER_DIALOGS):
                labels.update(t.label for t in plan.turns)
                durations += [t.end - t.start for t in plan.turns]
    total = sum(labels.values())
    for label, share in controls.IEMOCAP_LABEL_SHARES.items():
        assert abs(labels[label] / total - share) < 0.025, label
    d = np.array(durations)
    assert abs(d.mean() - controls.TURN_MEAN_S) < 0.3
    assert abs(d.std() - controls.TURN_SD_S) < 0.4
    assert d.max() <= controls.TURN_MAX_S
    hours = sum(p.duration for p in scanned.session_plans(1, "F")) / 3600
    assert 0.85 < hours < 1.2  # the thesis's actor: 14 dialogs, about an hour


def test_control_curves_behave_like_a_face():
    rng = np.random.default_rng(5)
    plan = controls.plan_iemocap_dialog("Ses01F_impro01", rng, 120.0)
    style = scanned.style(1, "F")
    c = controls.performance_controls(plan, np.random.default_rng(6), style)
    again = controls.performance_controls(plan, np.random.default_rng(6), style)
    np.testing.assert_array_equal(c, again)
    assert c.shape == (round(plan.duration * 120), 53) and c.min() >= 0 and c.max() <= 1
    assert (c[:, CONTROL["mouthClose"]] <= c[:, CONTROL["jawOpen"]]).all()
    own = np.zeros(len(c), bool)
    for t in plan.turns:
        if t.speaker == "F":
            own[int(t.start * 120) : int(t.end * 120)] = True
    jaw = c[:, CONTROL["jawOpen"]]
    assert np.std(np.diff(jaw[own])) > 3 * np.std(np.diff(jaw[~own]))  # she talks in her own turns
    closed = c[:, CONTROL["eyeBlink_L"]] > 0.9
    blinks = np.count_nonzero(closed[1:] & ~closed[:-1])
    assert 15 < blinks < 70  # one every 2-8 s over two minutes
    pairs = [(CONTROL[n], CONTROL[n[:-2] + "_R"]) for n in ARKIT_NAMES if n.endswith("_L")]
    ratio = np.array([style.gain[a] / style.gain[b] for a, b in pairs])
    assert np.abs(np.log(ratio)).mean() > 0.02 and np.abs(np.log(ratio)).max() < 0.35


def test_ground_truth_weights_explain_the_clean_markers(actor):
    plan = controls.plan_iemocap_dialog("Ses01F_impro01", np.random.default_rng(2), 60.0)
    mocap, truth, turns = scanned.simulate_dialog(plan)
    n = len(mocap)
    assert truth.controls.shape == (n, 53) and truth.weights.shape == (n, 14)
    assert truth.weights.min() >= 0 and truth.weights.max() <= 1
    assert len(turns) == len(plan.turns)
    face = truth.xyz[:, :53]
    fit = scanned.true_rig(actor).reconstruct(truth.weights)
    moved = face - actor.neutral()[:53]
    explained = 1 - ((face - fit) ** 2).sum() / (moved**2).sum()
    # the 14 shapes explain most of the 53 controls' motion, not all of it
    assert 0.5 < explained < 0.995
    assert np.isnan(mocap.xyz).any()  # sensor faults happened


def test_a_written_session_reads_back_exactly(tmp_path, monkeypatch):
    monkeypatch.setattr(scanned, "DIALOG_S", (20.0, 25.0))
    which = scanned.ScannedSession(2, "M", dialogs=2, seed=3)
    root = scanned.generate(tmp_path / "s", which)
    assert json.loads((root / "actor.json").read_text())["gender"] == "M"
    assert data.is_scanned(root) and data.is_synthetic(root)
    session = open_session(root, sessions=(2,))
    names = [d.name for d in session]
    assert names == list(scanned.dialog_names(2, "M", 2)) == ["Ses02M_impro01", "Ses02M_script01_1"]
    plan = scanned.session_plans(2, "M", 2, 3)[1]
    mocap, truth, _ = scanned.simulate_dialog(plan, 2, "M", 3, 1)
    back = read_mocap(root / "Session2" / "dialog" / "MOCAP_rotated" / f"{names[1]}.txt")
    np.testing.assert_array_equal(back.xyz, np.round(mocap.xyz, 4))
    stored = load_ground_truth(root, names[1])
    np.testing.assert_array_equal(stored.weights, truth.weights)
    np.testing.assert_allclose(stored.xyz, truth.xyz, atol=1e-4)
    np.testing.assert_array_equal(stored.controls, truth.controls.astype(np.float32))
    for kind, mask in truth.masks.items():
        np.testing.assert_array_equal(stored.masks[kind], mask)
    assert (root / "calibration" / "calibration.txt").is_file()
    assert which.name.startswith(scanned.name_prefix()) and "Ses02M-2d-seed3" in which.name
