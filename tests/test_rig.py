"""The rig's own arithmetic: face size, its constructors' checks, names kept, its file
(the solve and the rig's round trip through it are tested in test_rig_solve.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget_lib.align import MirrorError, face_size, fit
from retarget_lib.iemocap import Mocap
from retarget_lib.markers import BLENDSHAPES
from retarget_lib.rig import Rig, read_rig, write_rig

TWO = ("jaw_open", "smile")


def _face(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, 40.0, size=(53, 3))


def test_a_rig_of_other_shapes_keeps_their_names():
    rig = Rig(_face(), np.ones((2, 53, 3)), TWO)
    assert rig.without_neutral().names == TWO and not rig.without_neutral().neutral.any()
    actor = 1.5 * _face(2) + 4.0  # the character's face, larger and elsewhere
    scaled = Rig.from_character(actor, np.ones((2, 53, 3)), _face(2), TWO)
    assert scaled.names == TWO
    np.testing.assert_allclose(scaled.deltas, face_size(actor) / face_size(_face(2)))


def test_from_character_turns_the_shapes_into_the_capture_s_frame():
    """A neutral turned and moved in the room gets the character's shapes turned with it."""
    character, deltas = _face(4), np.random.default_rng(5).normal(size=(2, 53, 3))
    actor = character + np.random.default_rng(6).normal(0.0, 2.0, size=character.shape)
    rig = Rig.from_character(actor, deltas, character, TWO)
    turn = Rotation.from_euler("xyz", [80.0, -20.0, 35.0], degrees=True).as_matrix()
    turned = Rig.from_character(actor @ turn.T + [900.0, 0.0, -300.0], deltas, character, TWO)
    weights = np.random.default_rng(7).random((5, 2))
    np.testing.assert_allclose(turned.reconstruct(weights),
                               rig.reconstruct(weights) @ turn.T + [900.0, 0.0, -300.0], atol=1e-9)  # fmt: skip
    with pytest.raises(MirrorError, match="only as its mirror image"):
        Rig.from_character(actor * [-1.0, 1.0, 1.0], deltas, character, TWO)
    made = fit(actor @ turn.T, character)  # a fit already made is used as it is
    kept = Rig.from_character(actor, deltas, character, TWO, made)
    np.testing.assert_allclose(kept.deltas, turned.deltas, atol=1e-12)


def test_from_character_names_the_frames_of_the_wrong_shape():
    for actor, ref in ((_face()[:52], _face()), (_face(), _face()[:52])):
        with pytest.raises(
            ValueError,
            match=rf"^from_character: neutral frames must be \(53, 3\), got \({len(actor)}, 3\) "
            rf"and \({len(ref)}, 3\)$",
        ):
            Rig.from_character(actor, np.ones((14, 53, 3)), ref)


def _take(frames: int) -> Mocap:
    xyz = np.random.default_rng(3).normal(0.0, 40.0, size=(frames, 55, 3))
    return Mocap(np.arange(frames), np.arange(frames) / 120, xyz)


def test_from_calibration_takes_poses_of_one_frame_and_names_an_empty_or_gappy_one():
    take = _take(15)
    poses = {name: np.array([k]) for k, name in enumerate(("neutral", *BLENDSHAPES))}
    rig = Rig.from_calibration(take, poses)  # one frame per pose is enough
    np.testing.assert_array_equal(rig.neutral, take.face[0])
    np.testing.assert_allclose(rig.deltas[0], take.face[1] - take.face[0])
    with pytest.raises(ValueError, match=r"^from_calibration: pose 'smile' has no frames$"):
        Rig.from_calibration(take, {**poses, "smile": np.array([], dtype=int)})
    gap = _take(15)
    gap.xyz[4, 7, 1] = np.nan
    with pytest.raises(
        ValueError,
        match=rf"^from_calibration: pose '{BLENDSHAPES[3]}' has missing markers; clean the take first$",
    ):
        Rig.from_calibration(gap, poses)


def test_the_rig_file_keeps_its_description_sorted(tmp_path):
    path = write_rig(tmp_path / "rig.npz", Rig(_face(), np.ones((14, 53, 3))), {"b": 1, "a": 2})
    with np.load(path) as z:
        assert str(z["about"]) == '{"a": 2, "b": 1}'
    assert read_rig(path)[1] == json.loads('{"a": 2, "b": 1}')


def test_a_rig_keeps_float64_copies_and_refuses_holes_and_deep_weights():
    rig = Rig(np.zeros((53, 3), dtype=int), np.ones((14, 53, 3), dtype=np.float32))
    assert rig.neutral.dtype == np.float64 and rig.deltas.dtype == np.float64
    holes = np.ones((14, 53, 3))
    holes[2, 5, 1] = np.nan
    with pytest.raises(
        ValueError, match=r"^Rig: neutral and deltas must be finite \(clean the poses first\)$"
    ):
        Rig(np.zeros((53, 3)), holes)
    with pytest.raises(ValueError, match=r"got \(2, 3, 14\)$"):
        rig.reconstruct(np.zeros((2, 3, 14)))
