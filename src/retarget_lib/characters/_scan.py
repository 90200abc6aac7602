"""The scanned character: the ICT Face Model Light's generic head with the thesis's 14 shapes.

Unlike the three procedural characters this one is a real scan
(:mod:`retarget_lib.facekit`): the generic neutral head (no identity), its 14
blendshapes the thesis mix of the model's 53 ARKit-style controls
(:data:`retarget_lib.facekit.THESIS_MIX`), and its marker vertices where
:func:`retarget_lib.synth.scan.place_markers` glues the scanned actors'
markers.

Decisions, checked when the character is built:

* **Winding.** The model's triangles are wound consistently and
  counter-clockwise seen from outside (87 % of the face region's normals point
  away from a point inside the head), so they are used as they are; the build
  flips them only if that ever stops being true.
* **Mirror.** The generic head is left/right symmetric to 0.05 mm, so
  ``mirror`` maps each vertex to its mirror image (nearest neighbour of the
  reflected vertex within the mirrored region); it would be ``None`` if any
  vertex were more than :data:`MIRROR_TOLERANCE_MM` off. The 14 shapes are
  *not* exactly symmetric: they come from scanned expressions.
* **Parts.** ``head`` (face and head/neck skin), ``eyeball`` (both eyes, each
  an outer shell with the cornea and an inner one), ``mouth_inside`` (the
  mouth socket) and the teeth split into ``teeth_upper`` and ``teeth_lower``
  (the latter move with the jaw), the names the renderer gives gloss to.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np
from scipy.spatial import cKDTree

from ..facekit import ARKIT_NAMES, CONTROL, FaceModel, load_face_model, thesis_mix_matrix
from ..markers import FACE_MARKERS
from . import Character
from ._mesh import smoothstep

MIRROR_TOLERANCE_MM = 0.5
"""Largest distance from a reflected vertex to its mirror vertex for ``mirror`` to be given."""

INSIDE_HEAD = np.array([0.0, 90.0, 10.0])
"""A point well inside the head (mm), to tell outward normals from inward ones."""

IRIS_DEG = 25.0
PUPIL_DEG = 10.0
VIEW_Z = (-110.0, 150.0)
"""The heights (mm) the front camera frames: from below the chin to above the crown."""

SKIN = (0.87, 0.68, 0.56)
MOUTH = ((0.42, 0.1, 0.11), (0.12, 0.02, 0.03))
"""The mouth socket's dark red near the lips and deep inside (a cheap stand-in for shadow)."""
MOUTH_DEPTH_MM = (30.0, 60.0)
"""Behind the nose tip (y), where the mouth's colour goes from the first to the second."""
TEETH = (0.93, 0.91, 0.84)
SCLERA = (0.93, 0.92, 0.9)
IRIS = (0.35, 0.22, 0.12)
PUPIL = (0.03, 0.03, 0.04)

DESCRIPTION = (
    "the ICT Face Model Light's generic scanned head (USC ICT, MIT licence) with the thesis mix"
)


def _outward(model: FaceModel) -> np.ndarray:
    """The triangles, flipped if most of the face region's normals point into the head."""
    tris = model.triangles
    face = np.zeros(len(model.neutral), dtype=bool)
    face[model.region("face")] = True
    on_face = tris[face[tris].all(axis=1)]
    corners = model.neutral[on_face]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    out = np.einsum("ij,ij->i", normal, corners.mean(axis=1) - INSIDE_HEAD) > 0
    faces = tris if out.mean() >= 0.5 else tris[:, ::-1]
    return np.array(faces, dtype=np.int64, order="C")  # a copy: the model's stay writeable


def _mirror(model: FaceModel) -> np.ndarray | None:
    """Each vertex's mirror image across x = 0 (region by region), or None if not symmetric."""
    verts = model.neutral
    out = np.full(len(verts), -1, dtype=np.int64)
    flip = np.array([-1.0, 1.0, 1.0])
    swap = {"eyeball_left": "eyeball_right", "eyeball_right": "eyeball_left"}
    for name in model.regions:
        src, dst = model.region(name), model.region(swap.get(name, name))
        dist, near = cKDTree(verts[dst]).query(verts[src] * flip)
        if dist.max() > MIRROR_TOLERANCE_MM:
            return None
        out[src] = dst[near]
    if not np.array_equal(out[out], np.arange(len(verts))):
        return None
    return out


def _eye_colours(verts: np.ndarray) -> np.ndarray:
    """White eyeball with a brown iris and a dark pupil where it faces forward (-y)."""
    centre = _sphere_centre(verts)
    d = verts - centre
    cos = -d[:, 1] / np.linalg.norm(d, axis=1)
    col = np.tile(np.array(SCLERA), (len(verts), 1))
    col[cos > np.cos(np.radians(IRIS_DEG))] = IRIS
    col[cos > np.cos(np.radians(PUPIL_DEG))] = PUPIL
    return col


def _sphere_centre(p: np.ndarray) -> np.ndarray:
    """The centre of the least-squares sphere through the points ``p`` (N, 3)."""
    a = np.c_[2.0 * p, np.ones(len(p))]
    sol = np.linalg.lstsq(a, (p**2).sum(axis=1), rcond=None)[0]
    return sol[:3]


def _colours(model: FaceModel, lower_teeth: np.ndarray) -> np.ndarray:
    rgb = np.zeros((len(model.neutral), 3))
    rgb[model.region("face", "head_and_neck")] = SKIN
    mouth = model.region("mouth_socket")
    t = smoothstep(*MOUTH_DEPTH_MM, model.neutral[mouth, 1])[:, None]
    rgb[mouth] = (1.0 - t) * np.array(MOUTH[0]) + t * np.array(MOUTH[1])
    rgb[model.region("teeth")] = TEETH
    rgb[lower_teeth] = np.array(TEETH) * 0.96
    for eye in ("eyeball_left", "eyeball_right"):
        idx = model.region(eye)
        rgb[idx] = _eye_colours(model.neutral[idx])
    return np.concatenate(
        [
            np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8),
            np.full((len(rgb), 1), 255, np.uint8),
        ],
        axis=1,
    )


def _marker_vertices(model: FaceModel) -> np.ndarray:
    """The face-region vertex nearest each face marker's foot on the neutral skin."""
    from ..synth.scan import place_markers

    feet = place_markers(model, model.neutral).on_skin(model, model.neutral)[: len(FACE_MARKERS)]
    face = model.region("face")
    _, near = cKDTree(model.neutral[face]).query(feet)
    return face[near].astype(np.int64)


def scan() -> Character:
    """The ICT generic head as a :class:`~retarget_lib.characters.Character` called ``"scan"``.

    20,846 vertices and 41,412 triangles of the model as they are (the
    winding is already outward); ``deltas = thesis_mix_matrix() @
    expression_deltas``; ``mirror`` is given (the neutral is symmetric to
    within :data:`MIRROR_TOLERANCE_MM`; see the module). The eyes do not move
    (the thesis mix uses no gaze control).
    """
    model = load_face_model()
    verts = np.array(model.neutral, dtype=np.float64)
    faces = _outward(model)
    deltas = np.einsum("kc,cvj->kvj", thesis_mix_matrix(), model.expression_deltas)
    teeth = model.region("teeth")
    jaw = np.linalg.norm(model.expression_deltas[CONTROL["jawOpen"], teeth], axis=1)
    lower = teeth[jaw > 1.0]
    upper = teeth[jaw <= 1.0]
    parts = {
        "head": model.region("face", "head_and_neck"),
        "eyeball": model.region("eyeball_left", "eyeball_right"),
        "mouth_inside": model.region("mouth_socket"),
        "teeth_upper": upper,
        "teeth_lower": lower,
    }
    colours = _colours(model, lower)
    markers = _marker_vertices(model)
    mirror = _mirror(model)
    framed = verts[model.region("face", "head_and_neck", "eyeball_left", "eyeball_right")]
    framed = framed[(framed[:, 2] >= VIEW_Z[0]) & (framed[:, 2] <= VIEW_Z[1])]
    box = np.array([framed.min(axis=0), framed.max(axis=0)])
    box[:, 2] = VIEW_Z
    arrays = [verts, faces, deltas, colours, markers, box, *parts.values()]
    for arr in arrays if mirror is None else [*arrays, mirror]:
        arr.setflags(write=False)
    return Character(
        name="scan",
        vertices=verts,
        faces=faces,
        deltas=deltas,
        colours=colours,
        marker_vertex=markers,
        parts=MappingProxyType(parts),
        mirror=mirror,
        frame=box,
        shading="soft",
        description=DESCRIPTION,
    )


def scanned_head(identity: np.ndarray, name: str = "scanned actor") -> Character:
    """The scan character with the head of ``identity`` (``(20,)``): how a scanned actor looks.

    Same topology, colours, parts and 14 shapes as :func:`scan`; only the
    neutral vertices differ, so ``mirror`` is ``None`` (an identity is not
    symmetric). Used to show where an actor's markers sit.
    """
    from dataclasses import replace

    from . import load_character

    base = load_character("scan")
    verts = load_face_model().head(identity)
    verts.setflags(write=False)
    return replace(base, name=name, vertices=verts, mirror=None)


def scan_controls() -> Character:
    """The scan character with the model's 53 expression controls as its blendshapes.

    Same mesh, colours, parts and markers as :func:`scan`; ``deltas`` are
    the ``expression_deltas`` themselves and ``names`` the controls' ARKit
    names (:data:`~retarget_lib.facekit.ARKIT_NAMES`), so engines that
    know ARKit's shapes can drive it. The eyes do not move here either.
    """
    from dataclasses import replace

    from . import load_character

    deltas = np.asarray(load_face_model().expression_deltas, dtype=np.float64)
    deltas.setflags(write=False)
    return replace(load_character("scan"), deltas=deltas, names=ARKIT_NAMES)
