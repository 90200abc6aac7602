"""The scanned face: the ICT Face Model Light, as the library ships it.

The ICT Face Model (USC Institute for Creative Technologies, MIT licence; see
``assets/ict_face/LICENSE`` and ``README.md`` beside the data) is a linear
morphable head built from Light Stage scans on one topology:

    vertices = neutral + identity @ identity_deltas + controls @ expression_deltas

with identity weights drawn from a standard normal distribution (20 modes
here) and 53 expression controls in [0, 1], named and defined like Apple
ARKit's face blendshapes (``browDown_L`` ... ``noseSneer_R``).

:func:`load_face_model` reads the shipped subset (skin, mouth socket, teeth
and eyeballs; ``scripts/pack_facekit.py`` derives it from the full packed
model) and converts it once to the conventions of the motion capture:
millimetres, +x to the subject's **left**, +y **backwards**, +z **up**, and
the generic head's nose tip (landmark 30) at the origin. A damaged or
mismatched file raises :class:`FaceModelError` naming the file and the array.

:data:`THESIS_MIX` is the mapping this library states between the thesis's 14
blendshapes and the 53 controls: each thesis shape is a fixed combination of
controls. It builds the scanned character's 14 blendshapes and the 14
ground-truth weights of the scanned actor.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .errors import read_npz
from .markers import BLENDSHAPES

ASSET = Path(__file__).parent / "assets" / "ict_face" / "ict_face_light.npz"
"""The shipped subset of the model."""

KEPT_REGIONS: tuple[str, ...] = (
    "face", "head_and_neck", "mouth_socket", "teeth", "eyeball_left", "eyeball_right",
)  # fmt: skip
"""The regions of the full model that the shipped subset keeps, in its vertex order."""

N_IDENTITY = 20
NOSE_TIP_LANDMARK = 30
"""Index of the nose tip among the 68 Multi-PIE landmarks."""

ARKIT_NAMES: tuple[str, ...] = (
    "browDown_L", "browDown_R", "browInnerUp_L", "browInnerUp_R", "browOuterUp_L",
    "browOuterUp_R", "cheekPuff_L", "cheekPuff_R", "cheekSquint_L", "cheekSquint_R",
    "eyeBlink_L", "eyeBlink_R", "eyeLookDown_L", "eyeLookDown_R", "eyeLookIn_L", "eyeLookIn_R",
    "eyeLookOut_L", "eyeLookOut_R", "eyeLookUp_L", "eyeLookUp_R", "eyeSquint_L", "eyeSquint_R",
    "eyeWide_L", "eyeWide_R", "jawForward", "jawLeft", "jawOpen", "jawRight", "mouthClose",
    "mouthDimple_L", "mouthDimple_R", "mouthFrown_L", "mouthFrown_R", "mouthFunnel", "mouthLeft",
    "mouthLowerDown_L", "mouthLowerDown_R", "mouthPress_L", "mouthPress_R", "mouthPucker",
    "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthSmile_L", "mouthSmile_R", "mouthStretch_L", "mouthStretch_R", "mouthUpperUp_L",
    "mouthUpperUp_R", "noseSneer_L", "noseSneer_R",
)  # fmt: skip
"""The 53 expression controls, in the model's order (ARKit's 52 with ``browInnerUp`` split)."""

CONTROL = MappingProxyType({name: i for i, name in enumerate(ARKIT_NAMES)})
"""Control name -> index into ``ARKIT_NAMES``."""


def _both(stem: str, weight: float) -> dict[str, float]:
    return {f"{stem}_L": weight, f"{stem}_R": weight}


THESIS_MIX: MappingProxyType[str, MappingProxyType[str, float]] = MappingProxyType(
    {
        k: MappingProxyType(v)
        for k, v in {
            # Whole-face shapes: FACS-like combinations (AU4+5+7+9+23 for anger, ...).
            "angry": {**_both("browDown", 1.0), **_both("eyeSquint", 0.4), **_both("noseSneer", 0.6),
                      **_both("mouthPress", 0.6), **_both("eyeWide", 0.2)},
            "frown": {**_both("browDown", 0.6), **_both("browInnerUp", 0.3),
                      **_both("mouthFrown", 0.7), "mouthShrugLower": 0.5},
            "smile": {**_both("mouthSmile", 1.0), **_both("cheekSquint", 0.8),
                      **_both("eyeSquint", 0.4), "jawOpen": 0.1},
            "surprised": {**_both("browInnerUp", 1.0), **_both("browOuterUp", 1.0),
                          **_both("eyeWide", 1.0), "jawOpen": 0.35},
            "mouth_open": {"jawOpen": 0.8, **_both("mouthLowerDown", 0.3)},
            "mouth_narrow": {"mouthPucker": 0.8, "mouthFunnel": 0.4},
            "right_eye_squint": {"eyeSquint_R": 1.0, "cheekSquint_R": 0.5},
            "left_eye_squint": {"eyeSquint_L": 1.0, "cheekSquint_L": 0.5},
            "right_eye_closed": {"eyeBlink_R": 1.0},
            "left_eye_closed": {"eyeBlink_L": 1.0},
            "right_brow_up": {"browOuterUp_R": 1.0, "browInnerUp_R": 0.6},
            "left_brow_up": {"browOuterUp_L": 1.0, "browInnerUp_L": 0.6},
            "mouth_smile": {**_both("mouthSmile", 0.9)},
            "mouth_frown": {**_both("mouthFrown", 1.0), "mouthShrugLower": 0.2},
        }.items()
    }
)  # fmt: skip
"""Each thesis blendshape (``markers.BLENDSHAPES``) as a combination of the 53 controls.

This is a reading, not something the thesis gives: its Unity characters
(section 5) were made by hand. The combinations follow the usual FACS
descriptions (anger: brows lowered, lids tightened, nose wrinkled, lips
pressed; surprise: brows raised, eyes widened, jaw dropped; and so on).
"""


def thesis_mix_matrix() -> np.ndarray:
    """:data:`THESIS_MIX` as a ``(14, 53)`` matrix, rows in ``markers.BLENDSHAPES`` order."""
    out = np.zeros((len(BLENDSHAPES), len(ARKIT_NAMES)))
    for i, shape in enumerate(BLENDSHAPES):
        for control, w in THESIS_MIX[shape].items():
            out[i, CONTROL[control]] = w
    return out


class FaceModelError(ValueError):
    """A face-model file that is missing, damaged or not the layout this library expects."""


@dataclass(frozen=True, eq=False)
class FaceModel:
    """The scanned head in motion-capture conventions (mm, +x left, +y back, +z up).

    Attributes:
        neutral: ``(V, 3)`` the generic neutral head, nose tip (landmark 30) at the origin.
        triangles: ``(F, 3)`` int vertex indices.
        expression_deltas: ``(53, V, 3)`` each control's offset at weight 1, ``ARKIT_NAMES`` order.
        identity_deltas: ``(20, V, 3)`` the identity modes (one standard deviation each).
        landmarks: ``(68,)`` vertices of the Multi-PIE face landmarks.
        regions: region name -> ``(first, last)`` inclusive vertex range.
        path: the file it was read from.
    """

    neutral: np.ndarray
    triangles: np.ndarray
    expression_deltas: np.ndarray
    identity_deltas: np.ndarray
    landmarks: np.ndarray
    regions: MappingProxyType[str, tuple[int, int]]
    path: Path

    def region(self, *names: str) -> np.ndarray:
        """The vertex indices of the named regions, in order."""
        unknown = [n for n in names if n not in self.regions]
        if unknown:
            raise ValueError(f"unknown region {unknown[0]!r}; the model has {tuple(self.regions)}")
        return np.concatenate([np.arange(a, b + 1) for a, b in (self.regions[n] for n in names)])

    def head(self, identity: np.ndarray | None = None) -> np.ndarray:
        """The neutral head of ``identity`` (``(20,)`` standard-normal weights; None: generic)."""
        if identity is None:
            return self.neutral.copy()
        w = np.asarray(identity, dtype=np.float64)
        if w.shape != (len(self.identity_deltas),):
            raise ValueError(
                f"identity must have shape ({len(self.identity_deltas)},), got {w.shape}"
            )
        flat = self.identity_deltas.reshape(len(w), -1)
        return self.neutral + (w @ flat).reshape(self.neutral.shape)


_ARRAYS: dict[str, tuple[str, int]] = {
    "neutral": ("f", 2),
    "triangles": ("i", 2),
    "expression_names": ("U", 1),
    "expression_deltas": ("f", 3),
    "identity_deltas": ("f", 3),
    "landmarks68": ("i", 1),
    "region_names": ("U", 1),
    "region_ranges": ("i", 2),
}


def _check(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Raise :class:`FaceModelError` naming ``path`` and the first array that is wrong."""

    def fail(key: str, what: str) -> None:
        raise FaceModelError(f"{path}: array {key!r} {what}")

    for key, (kind, ndim) in _ARRAYS.items():
        if key not in arrays:
            fail(key, "is missing")
        a = arrays[key]
        if a.dtype.kind != kind and not (kind == "i" and a.dtype.kind == "u"):
            fail(key, f"has dtype {a.dtype}, expected kind {kind!r}")
        if a.ndim != ndim:
            fail(key, f"has shape {a.shape}, expected {ndim} dimensions")
        if kind == "f" and not np.isfinite(a).all():
            fail(key, "holds NaN or infinite values")
    n = len(arrays["neutral"])
    if arrays["neutral"].shape != (n, 3):
        fail("neutral", f"has shape {arrays['neutral'].shape}, expected (V, 3)")
    if tuple(arrays["expression_names"].tolist()) != ARKIT_NAMES:
        fail("expression_names", f"is not the 53 ARKit-style names in order ({ARKIT_NAMES[0]} ...)")
    for key, first in (("expression_deltas", len(ARKIT_NAMES)), ("identity_deltas", N_IDENTITY)):
        if arrays[key].shape != (first, n, 3):
            fail(key, f"has shape {arrays[key].shape}, expected ({first}, {n}, 3)")
    tris = arrays["triangles"]
    if tris.shape[1] != 3 or tris.min() < 0 or tris.max() >= n:
        fail("triangles", f"must be (F, 3) indices of the {n} vertices")
    lm = arrays["landmarks68"]
    if lm.shape != (68,) or lm.min() < 0 or lm.max() >= n:
        fail("landmarks68", f"must be 68 indices of the {n} vertices")
    ranges = arrays["region_ranges"]
    if ranges.shape != (len(arrays["region_names"]), 2) or ranges.min() < 0 or ranges.max() >= n:
        fail("region_ranges", "must be one (first, last) pair of vertex indices per region")
    if "face" not in arrays["region_names"].tolist():
        fail("region_names", "lacks the 'face' region")


def read_face_model(path: str | Path) -> FaceModel:
    """Read and check a face-model ``.npz`` (the shipped subset or the full packed model)."""
    path = Path(path)
    arrays = read_npz(path, FaceModelError, "a readable .npz file")
    _check(path, arrays)

    def to_mocap(a: np.ndarray) -> np.ndarray:
        # (x, y up, z forward) cm -> (x left, y back, z up) mm
        a = a.astype(np.float64) * 10.0
        return np.stack([a[..., 0], -a[..., 2], a[..., 1]], axis=-1)

    landmarks = arrays["landmarks68"].astype(np.intp)
    neutral = to_mocap(arrays["neutral"])
    neutral -= neutral[landmarks[NOSE_TIP_LANDMARK]]
    names = arrays["region_names"].tolist()
    ranges = [tuple(int(v) for v in r) for r in arrays["region_ranges"]]
    return FaceModel(
        neutral=neutral,
        triangles=arrays["triangles"].astype(np.intp),
        expression_deltas=to_mocap(arrays["expression_deltas"]),
        identity_deltas=to_mocap(arrays["identity_deltas"][:N_IDENTITY]),
        landmarks=landmarks,
        regions=MappingProxyType(dict(zip(names, ranges, strict=True))),  # type: ignore[arg-type]
        path=path,
    )


@cache
def load_face_model() -> FaceModel:
    """The shipped model (:data:`ASSET`), read once per process."""
    return read_face_model(ASSET)
