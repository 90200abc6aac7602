"""Aligning one face with another (:mod:`retarget_lib.align`): the fit, its report, its refusals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget_lib.align import MirrorError, face_size, fit, similarity, turn_angles
from retarget_lib.markers import FACE_MARKERS, mirror_index, neutral_layout

LAYOUT = neutral_layout()[: len(FACE_MARKERS)]


def _other_face(seed: int = 0) -> np.ndarray:
    """IEMOCAP's layout with every marker moved a few millimetres: another person's face."""
    return LAYOUT + np.random.default_rng(seed).normal(0.0, 3.0, size=LAYOUT.shape)


def test_face_size_is_the_rms_distance_from_the_centroid():
    square = np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]])
    assert face_size(square) == pytest.approx(np.sqrt(2.0))
    assert face_size(square * 3 + [10.0, 20.0, 30.0]) == pytest.approx(3 * np.sqrt(2.0))


def test_similarity_recovers_a_known_transform():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(7, 3))
    rot = Rotation.random(random_state=1).as_matrix()
    scale, r, t = similarity(src, 1.7 * src @ rot.T + [1.0, 2.0, 3.0])
    assert scale == pytest.approx(1.7)
    np.testing.assert_allclose(r, rot, atol=1e-9)
    np.testing.assert_allclose(t, [1.0, 2.0, 3.0], atol=1e-9)


def test_fit_recovers_a_turn_a_shift_and_a_size_and_says_so():
    turn = Rotation.from_euler("xz", [90.0, 30.0], degrees=True).as_matrix()
    capture = 0.5 * LAYOUT @ turn.T + [400.0, -900.0, 1200.0]  # a face half the size, turned
    frame = fit(capture, LAYOUT)
    np.testing.assert_allclose(frame.apply(capture), LAYOUT, atol=1e-9)
    np.testing.assert_allclose(frame.rotation, turn.T, atol=1e-12)
    assert frame.scale == pytest.approx(2.0) and frame.residual_mm < 1e-9 and frame.markers == 53
    assert frame.turn_deg == pytest.approx(np.degrees(Rotation.from_matrix(turn).magnitude()))
    assert frame.describe("the layout") == (
        "face turned 90.0° about x, 30.0° about z; aligned to the layout "
        "(scale 2.000, residual 0.0 mm over 53 markers)"
    )
    assert fit(LAYOUT, LAYOUT).describe("it").startswith("face not turned; aligned to it")
    back = frame.inverse()
    np.testing.assert_allclose(back.apply(LAYOUT), capture, atol=1e-9)
    step = np.random.default_rng(1).normal(size=(53, 3))  # a displacement in the layout's frame
    np.testing.assert_allclose(
        frame.apply(capture + frame.directions(step)) - frame.apply(capture), step, atol=1e-9
    )
    np.testing.assert_allclose(  # and one of the capture's frame, into the layout's
        frame.moves(step), frame.apply(capture + step) - frame.apply(capture), atol=1e-9
    )
    np.testing.assert_allclose(frame.moves(frame.directions(step)), step, atol=1e-9)
    assert frame.as_dict() == {
        "rotation": frame.rotation.tolist(), "scale": frame.scale,
        "source_centre": capture.mean(axis=0).tolist(), "target_centre": LAYOUT.mean(axis=0).tolist(),
        "residual_mm": frame.residual_mm, "markers": 53, "turn_deg": frame.turn_deg,
    }  # fmt: skip


def test_the_inverse_and_a_take_of_many_frames():
    capture, character = _other_face(6), _other_face(7)
    frame = fit(capture, character)
    back = frame.inverse()
    assert back.scale == pytest.approx(1.0 / frame.scale) and back.markers == 53
    assert back.residual_mm == pytest.approx(frame.residual_mm / frame.scale)
    assert back.residual_mm == pytest.approx(fit(character, capture).residual_mm, rel=0.05)
    take = capture + np.random.default_rng(8).normal(0.0, 2.0, size=(4, 53, 3))  # four frames
    moved = frame.apply(take)
    assert moved.shape == take.shape
    np.testing.assert_allclose(moved[2], frame.apply(take[2]), atol=1e-12)
    np.testing.assert_allclose(back.apply(moved), take, atol=1e-9)


def test_float32_and_integer_input_is_computed_in_float64():
    """Points read as float32 (a C3D file's) give the float64 answer for the same values."""
    face = _other_face(9).astype(np.float32)
    wide = face.astype(np.float64)
    frame = fit(face, LAYOUT.astype(np.float32))
    exact = fit(wide, LAYOUT.astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(frame.rotation, exact.rotation, rtol=0, atol=1e-13)
    assert frame.residual_mm == pytest.approx(exact.residual_mm, rel=1e-12)
    np.testing.assert_allclose(frame.apply(face), exact.apply(wide), rtol=1e-13)
    np.testing.assert_allclose(frame.directions(face), exact.directions(wide), rtol=1e-13)
    assert frame.apply(face).dtype == frame.directions(face).dtype == np.float64
    assert face_size(face) == pytest.approx(face_size(wide), rel=1e-13)
    turn = Rotation.random(random_state=2).as_matrix()
    np.testing.assert_allclose(turn_angles(turn.astype(np.float32)),
                               turn_angles(turn.astype(np.float32).astype(np.float64)), rtol=1e-13)  # fmt: skip
    scale, rot, _ = similarity(face, wide * 2)
    assert scale == pytest.approx(2.0, rel=1e-12)
    np.testing.assert_allclose(rot, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(similarity(wide, face * 2)[1], np.eye(3), atol=1e-12)


def test_similarity_refuses_what_is_not_two_point_sets():
    three = np.eye(3)
    assert similarity(three, 2.0 * three)[0] == pytest.approx(2.0)  # three points suffice
    for src, dst in ((three, np.eye(3)[:2]), (three[:2], three[:2]), (three[:, :2], three[:, :2]),
                     (three[None], three[None])):  # fmt: skip
        with pytest.raises(ValueError, match=r"^similarity: need two \(N, 3\) arrays, N >= 3; got"):
            similarity(src, dst)


def test_turn_angles_are_extrinsic_x_then_y_then_z():
    for seed in range(20):
        r = Rotation.random(random_state=seed)
        np.testing.assert_allclose(turn_angles(r.as_matrix()), r.as_euler("xyz", degrees=True),
                                   atol=1e-9)  # fmt: skip
    locked = Rotation.from_euler("xyz", [20.0, 90.0, 0.0], degrees=True).as_matrix()
    x, y, z = turn_angles(locked)
    assert y == pytest.approx(90.0) and z == 0.0
    np.testing.assert_allclose(Rotation.from_euler("xyz", [x, y, z], degrees=True).as_matrix(),
                               locked, atol=1e-9)  # fmt: skip
    with pytest.raises(ValueError, match=r"turn_angles: a \(3, 3\) rotation expected"):
        turn_angles(np.eye(2))


def test_the_fit_of_two_faces_turns_with_either_of_them():
    """Two different faces do not fit exactly, but the fit follows any turn and shift of either."""
    capture, character = _other_face(1), _other_face(2)
    frame = fit(capture, character)
    assert frame.residual_mm > 1.0
    for seed in range(5):
        turn = Rotation.random(random_state=seed).as_matrix()
        shift = np.random.default_rng(seed).uniform(-1000.0, 1000.0, 3)
        turned = fit(capture @ turn.T + shift, character)
        np.testing.assert_allclose(turned.rotation, frame.rotation @ turn.T, atol=1e-9)
        np.testing.assert_allclose(turned.apply(capture @ turn.T + shift), frame.apply(capture),
                                   atol=1e-9)  # fmt: skip
        assert turned.residual_mm == pytest.approx(frame.residual_mm)


def test_a_mirrored_face_is_refused_naming_the_swapped_markers():
    flipped = _other_face(3) * [-1.0, 1.0, 1.0]  # one axis of the file flipped
    relabelled = _other_face(3)[mirror_index()[: len(FACE_MARKERS)]]  # left and right names swapped
    for face in (flipped, relabelled):
        with pytest.raises(MirrorError) as refused:
            fit(face @ Rotation.random(random_state=4).as_matrix().T, LAYOUT, what="take.c3d")
        message = str(refused.value)
        assert message.startswith("take.c3d fits the character's markers only as its mirror image")
        assert "(CH1/CH3, FH1/FH3, LC1/RC1, LC2/RC2, LC3/RC3, LC4/RC4 and 17 more pairs;" in message
        assert message.endswith("fix the file or the --mapping")
    flipped[[0, 20]] = np.nan  # lost markers are left out of the swapped fit, too
    swapped = fit(flipped[mirror_index()[: len(FACE_MARKERS)]], LAYOUT)
    assert 1.0 < swapped.residual_mm and swapped.markers == 51
    with pytest.raises(MirrorError) as refused:
        fit(flipped, LAYOUT)
    assert str(refused.value).startswith(
        "the capture's neutral face fits the character's markers only as its mirror image"
    )
    assert (
        f"with the sides swapped it fits with a residual of {swapped.residual_mm:.1f} mm)"
        in str(refused.value)
    )


def test_lost_markers_are_left_out_and_too_few_refused():
    capture = _other_face(5)
    capture[[3, 10, 40]] = np.nan
    frame = fit(capture, LAYOUT)
    assert frame.markers == 50 and np.isfinite(frame.rotation).all()
    target = LAYOUT.copy()
    target[7] = np.nan  # a marker the target lacks is left out too
    assert fit(capture, target).markers == 49
    known = np.isfinite(capture).all(axis=1)
    moved = frame.apply(capture)[known]
    assert frame.residual_mm == pytest.approx(
        np.sqrt(((moved - LAYOUT[known]) ** 2).sum(axis=1).mean())
    )
    capture[7:] = np.nan  # six left (3 was lost): enough
    assert fit(capture, LAYOUT).markers == 6
    capture[6:] = np.nan
    with pytest.raises(ValueError, match=r"share 5 known markers; at least 6 are needed"):
        fit(capture, LAYOUT)
    with pytest.raises(ValueError, match=r"fit: two faces of 53 markers \(M, 3\) expected"):
        fit(LAYOUT[:50], LAYOUT[:50])


def test_the_refusal_gives_the_best_proper_fit_with_the_sides_swapped():
    """However bad the swapped face, the message gives the residual of its best rotation."""
    swap = mirror_index()[: len(FACE_MARKERS)]
    refused = 0
    for seed in range(40):
        cloud, other = np.random.default_rng(seed).normal(0.0, 40.0, size=(2, *LAYOUT.shape))
        try:  # two clouds, not faces: swapping the sides of one need not undo the mirror
            fit(cloud, other)
        except MirrorError as e:
            a = cloud[swap] - cloud[swap].mean(axis=0)
            b = other - other.mean(axis=0)
            best, _ = Rotation.align_vectors(b, a)  # scipy's best proper rotation of a onto b
            moved = face_size(b) / face_size(a) * best.apply(a)
            gap = np.sqrt(((moved - b) ** 2).sum(axis=1).mean())
            assert f"it fits with a residual of {gap:.1f} mm)" in str(e)
            refused += 1
    assert refused >= 10
