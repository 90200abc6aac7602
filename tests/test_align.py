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
    record = frame.as_dict()
    assert record["scale"] == pytest.approx(2.0) and np.shape(record["rotation"]) == (3, 3)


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
        assert "CH1/CH3, FH1/FH3, LC1/RC1" in message and "17 more pairs" in message
        assert "with the sides swapped it fits with a residual of" in message


def test_lost_markers_are_left_out_and_too_few_refused():
    capture = _other_face(5)
    capture[[3, 10, 40]] = np.nan
    frame = fit(capture, LAYOUT)
    assert frame.markers == 50 and np.isfinite(frame.rotation).all()
    capture[6:] = np.nan
    with pytest.raises(ValueError, match=r"share 5 known markers; at least 6 are needed"):
        fit(capture, LAYOUT)
    with pytest.raises(ValueError, match=r"fit: two faces of 53 markers \(M, 3\) expected"):
        fit(LAYOUT[:50], LAYOUT[:50])
