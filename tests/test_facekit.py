"""The shipped scanned face model: conventions, the thesis mix, and clear errors for bad files."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from retarget_lib import facekit
from retarget_lib.facekit import ARKIT_NAMES, FaceModelError, read_face_model
from retarget_lib.markers import BLENDSHAPES

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import pack_facekit


@pytest.fixture(scope="module")
def model() -> facekit.FaceModel:
    return facekit.load_face_model()


def test_shipped_model_shapes_and_licence(model):
    n = len(model.neutral)
    assert model.neutral.shape == (n, 3) and n > 15_000
    assert model.expression_deltas.shape == (len(ARKIT_NAMES), n, 3)
    assert model.identity_deltas.shape == (facekit.N_IDENTITY, n, 3)
    assert set(model.regions) == set(facekit.KEPT_REGIONS)
    licence = (facekit.ASSET.parent / "LICENSE").read_text()
    assert "MIT License" in licence and "USC Institute for Creative Technologies" in licence


def test_model_is_in_motion_capture_conventions(model):
    lm = model.head()[model.landmarks]
    np.testing.assert_allclose(lm[facekit.NOSE_TIP_LANDMARK], 0.0, atol=1e-9)
    assert lm[45, 0] > 30 and lm[36, 0] < -30  # the subject's left eye at +x
    assert lm[19, 2] > 40 and lm[8, 2] < -60  # brows up (+z), chin down, in mm
    face = model.neutral[model.region("face")]
    assert face[:, 1].min() > -1.0  # nothing in front of the nose tip: the face looks to -y
    jaw = model.expression_deltas[ARKIT_NAMES.index("jawOpen")][model.landmarks[8]]
    assert jaw[2] < -20  # the jaw opens downwards by a few centimetres


def test_identity_changes_the_head(model):
    w = np.zeros(facekit.N_IDENTITY)
    np.testing.assert_array_equal(model.head(w), model.neutral)
    w[0] = 1.0
    assert np.abs(model.head(w) - model.neutral).max() > 2.0
    with pytest.raises(ValueError, match="identity must have shape"):
        model.head(np.zeros(3))


def test_thesis_mix_names_real_controls_and_mirrors():
    mix = facekit.thesis_mix_matrix()
    assert mix.shape == (len(BLENDSHAPES), len(ARKIT_NAMES))
    assert (mix.sum(axis=1) > 0).all() and (mix >= 0).all()
    left = mix[BLENDSHAPES.index("left_eye_closed")]
    assert left[ARKIT_NAMES.index("eyeBlink_L")] == 1 and left[ARKIT_NAMES.index("eyeBlink_R")] == 0
    for a, b in (("left_brow_up", "right_brow_up"), ("left_eye_squint", "right_eye_squint")):
        ra, rb = mix[BLENDSHAPES.index(a)], mix[BLENDSHAPES.index(b)]
        swapped = [ARKIT_NAMES.index(n[:-2] + {"_L": "_R", "_R": "_L"}[n[-2:]]) if n[-2:] in ("_L", "_R")
                   else i for i, n in enumerate(ARKIT_NAMES)]  # fmt: skip
        np.testing.assert_array_equal(ra[swapped], rb)


def _tiny_model(path: Path, **changes: np.ndarray) -> Path:
    """A small full-layout model (every region of the real file, a few vertices each)."""
    regions = [*facekit.KEPT_REGIONS, "gums_and_tongue", "eyelashes_left"]
    per = 30
    n = per * len(regions)
    rng = np.random.default_rng(0)
    arrays = {
        "neutral": rng.normal(size=(n, 3)).astype(np.float32),
        "triangles": np.array([[i, i + 1, i + 2] for i in range(0, n - 2, 3)], dtype=np.int32),
        "expression_names": np.array(ARKIT_NAMES),
        "expression_deltas": rng.normal(size=(53, n, 3)).astype(np.float32),
        "identity_deltas": rng.normal(size=(20, n, 3)).astype(np.float32),
        "landmarks68": np.arange(68, dtype=np.int32),
        "region_names": np.array(regions),
        "region_ranges": np.array(
            [[k * per, k * per + per - 1] for k in range(len(regions))], np.int32
        ),
    }
    arrays.update(changes)
    np.savez(path, **arrays)
    return path


def test_pack_keeps_the_regions_and_reindexes(tmp_path):
    source = _tiny_model(tmp_path / "full.npz")
    out = pack_facekit.pack(source, tmp_path / "light.npz")
    assert out.read_bytes() == pack_facekit.pack(source, tmp_path / "again.npz").read_bytes()
    light, full = read_face_model(out), read_face_model(source)
    with np.load(out) as z:
        keep = z["source_vertex"]
    assert len(keep) == 30 * len(facekit.KEPT_REGIONS)
    np.testing.assert_allclose(light.neutral - light.neutral[light.landmarks[30]],
                               full.neutral[keep] - full.neutral[keep][light.landmarks[30]], atol=1e-4)  # fmt: skip
    np.testing.assert_allclose(light.expression_deltas, full.expression_deltas[:, keep], atol=0.05)
    assert np.array_equal(
        keep[light.triangles], full.triangles[np.isin(full.triangles, keep).all(axis=1)]
    )


@pytest.mark.parametrize(
    ("changes", "array"),
    [
        ({"triangles": None}, "'triangles' is missing"),
        (
            {"expression_deltas": np.zeros((52, 240, 3), np.float32)},
            "'expression_deltas' has shape",
        ),
        ({"neutral": np.full((240, 3), np.nan, np.float32)}, "'neutral' holds NaN"),
        ({"triangles": np.array([[0, 1, 999]], np.int32)}, "'triangles' must be"),
        ({"expression_names": np.array(ARKIT_NAMES[::-1])}, "'expression_names' is not"),
        ({"landmarks68": np.arange(10, dtype=np.int32)}, "'landmarks68' must be"),
    ],
)
def test_a_damaged_model_names_the_file_and_the_array(tmp_path, changes, array):
    path = tmp_path / "bad.npz"
    _tiny_model(path, **{k: v for k, v in changes.items() if v is not None})
    if any(v is None for v in changes.values()):
        with np.load(path) as z:
            kept = {k: z[k] for k in z.files if k not in changes}
        np.savez(path, **kept)
    with pytest.raises(FaceModelError, match=array) as err:
        read_face_model(path)
    assert str(path) in str(err.value)


def test_an_unreadable_or_missing_file_is_named(tmp_path):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    with pytest.raises(FaceModelError, match=r"not a readable \.npz") as err:
        read_face_model(garbage)
    assert str(garbage) in str(err.value)
    with pytest.raises(FaceModelError, match="no such file"):
        read_face_model(tmp_path / "absent.npz")
