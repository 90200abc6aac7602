"""The scanned actor: markers on the skin of an ICT head, moved by its 53 controls.

An actor is the ICT Face Model (:mod:`retarget_lib.facekit`) with an identity
of its own (20 standard-normal weights) and IEMOCAP's 55 markers glued to its
skin:

1. **Placement.** The averaged real layout (:func:`retarget_lib.markers.neutral_layout`)
   is aligned to the actor's head by a similarity transform (rotation, scale,
   translation; least squares) that takes seven layout markers onto the face
   landmarks at the same places (nose tip, mouth corners, inner and outer brow
   ends). The upper-lid markers and the mouth corners start from their
   landmarks instead (:data:`SNAPPED`). Each marker then goes to the closest point of the skin (the
   ``face`` region; the two head markers may also sit on ``head_and_neck``)
   and is lifted :data:`MARKER_OFFSET_MM` along the surface normal, where the
   centre of a real marker sits.
2. **Motion.** A marker keeps its barycentric place on its triangle: in any
   frame it is the same blend of the triangle's three moved vertices, lifted
   along the moved triangle's normal. The face itself is linear in the
   controls; the markers are not quite (the normal turns with the skin).
3. **Head-fixed frame.** As in IEMOCAP's ``MOCAP_rotated`` files, each frame
   is translated so that TNOSE is at the origin.

:func:`actor` builds the actor of an IEMOCAP session (1-5) and gender
(``"F"``, ``"M"``). ICT's identity modes carry no sex: of two identities
drawn for a session, the one with the larger face (root-mean-square marker
distance from their centroid) plays the male actor.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import trimesh

from ..align import face_size, similarity
from ..facekit import ARKIT_NAMES, NOSE_TIP_LANDMARK, FaceModel, load_face_model, thesis_mix_matrix
from ..markers import FACE_MARKERS, MARKERS, neutral_layout

MARKER_OFFSET_MM = 3.0
"""How far a marker's centre sits off the skin, along the normal (a 6 mm hemisphere's radius)."""

ANCHORS: dict[str, int] = {
    "TNOSE": NOSE_TIP_LANDMARK,
    "Mou1": 48, "Mou5": 54,  # mouth corners (right, left)
    "RBRO1": 21, "LBRO1": 22,  # inner brow ends
    "RBRO4": 17, "LBRO4": 26,  # outer brow ends
}  # fmt: skip
"""Layout markers and the Multi-PIE landmark at the same place, for the alignment."""

SNAPPED: dict[str, tuple[int, ...]] = {
    "LLID": (43, 44), "RLID": (37, 38),  # the middle of each upper lid
    "Mou1": (48,), "Mou5": (54,),  # the mouth corners
}  # fmt: skip
"""Markers whose place the landmarks give better than the aligned layout: they start from the
mean of these landmarks instead (the scan's eyes sit lower under the brows than the layout's)."""

_HEAD_CENTRE = np.array([0.0, 90.0, 10.0])  # mm: well inside the head, for outward normals
_CHUNK = 4096  # frames per block of ScannedActor.positions
_CANDIDATES = 32  # nearest triangles (by centroid) searched for each marker's closest point
_TIE_MM = 1e-6  # closest points this near to each other are one point (rounding, not geometry)
ACTOR_SEED = 20_26
"""Root of the seeds of the ten actors' identities and styles."""
SESSIONS = (1, 2, 3, 4, 5)
GENDERS = ("F", "M")


@dataclass(frozen=True, eq=False)
class Placement:
    """Where each of the 55 markers sits: a triangle, barycentric weights and the normal's sign."""

    triangle: np.ndarray  # (55,) index into the model's triangles
    bary: np.ndarray  # (55, 3)
    sign: np.ndarray  # (55,) +1 or -1: which way the triangle's normal points outwards
    offset: float = MARKER_OFFSET_MM

    def on_skin(self, model: FaceModel, head: np.ndarray) -> np.ndarray:
        """``(55, 3)``: the markers' feet on ``head`` (on the skin, without the offset)."""
        corners = head[model.triangles[self.triangle]]  # (55, 3, 3)
        return np.einsum("mk,mkd->md", self.bary, corners)


def _closest_triangle(tris: np.ndarray, dist: np.ndarray, centre_dist: np.ndarray) -> int:
    """Of the triangles ``tris``, the one whose closest point is nearest (``dist``), ties resolved.

    A closest point on an edge or a corner is shared by several triangles: their
    distances tie in exact arithmetic, and only the last bits of the BLAS kernel
    that computed the head would choose between them. Ties (within
    :data:`_TIE_MM`) go to the triangle whose centroid is nearest, and ties of
    that to the lowest-numbered triangle, so that every machine places the
    markers alike.
    """
    tied = dist <= dist.min() + _TIE_MM
    tied &= centre_dist <= centre_dist[tied].min() + _TIE_MM
    return int(tris[tied].min())


def place_markers(
    model: FaceModel, head: np.ndarray, offset: float = MARKER_OFFSET_MM
) -> Placement:
    """Glue the 55 markers to ``head`` (``(V, 3)``, the model's topology) as the module describes."""
    layout = neutral_layout()
    names = list(ANCHORS)
    scale, rot, t = similarity(
        layout[[MARKERS.index(n) for n in names]], head[model.landmarks[list(ANCHORS.values())]]
    )
    target = scale * layout @ rot.T + t
    for name, marks in SNAPPED.items():
        target[MARKERS.index(name)] = head[model.landmarks[list(marks)]].mean(axis=0)
    tris = model.triangles
    face = set(model.region("face").tolist())
    skin = face | set(model.region("head_and_neck").tolist())
    on_face = np.array([all(v in face for v in tri) for tri in tris.tolist()])
    on_skin = np.array([all(v in skin for v in tri) for tri in tris.tolist()])
    corners = head[tris]
    centroids = corners.mean(axis=1)
    out_t, out_b, out_s = [], [], []
    for i, name in enumerate(MARKERS):
        allowed = np.flatnonzero(on_face if name in FACE_MARKERS else on_skin)
        centre_dist = np.linalg.norm(centroids[allowed] - target[i], axis=1)
        order = np.argsort(centre_dist)[:_CANDIDATES]
        near = allowed[order]
        points = trimesh.triangles.closest_point(
            corners[near], np.repeat(target[i][None], len(near), 0)
        )
        dist = np.linalg.norm(points - target[i], axis=1)
        tri = _closest_triangle(near, dist, centre_dist[order])
        k = int(np.flatnonzero(near == tri)[0])
        bary = trimesh.triangles.points_to_barycentric(corners[tri][None], points[k][None])[0]
        normal = np.cross(corners[tri, 1] - corners[tri, 0], corners[tri, 2] - corners[tri, 0])
        out_t.append(tri)
        out_b.append(bary)
        out_s.append(1.0 if normal @ (points[k] - _HEAD_CENTRE) > 0 else -1.0)
    return Placement(np.array(out_t), np.array(out_b), np.array(out_s), offset)


@dataclass(frozen=True, eq=False)
class ScannedActor:
    """One actor: an identity, a marker placement and the model at the markers' triangles.

    Attributes:
        name: ``"Session1 F"`` and so on.
        identity: ``(20,)`` identity weights.
        placement: where the markers sit.
        corners: ``(3, 55, 3)`` the three corners of each marker's triangle on the neutral head.
        corner_deltas: ``(3, 53, 165)`` the controls' offsets of those corners, axis-major
            (the 55 x offsets, then the y, then the z).
    """

    name: str
    identity: np.ndarray
    placement: Placement
    corners: np.ndarray
    corner_deltas: np.ndarray

    @classmethod
    def build(cls, name: str, identity: np.ndarray, model: FaceModel | None = None) -> ScannedActor:
        """The actor of ``identity`` on ``model`` (default: the shipped one)."""
        model = load_face_model() if model is None else model
        head = model.head(identity)
        placement = place_markers(model, head)
        index = model.triangles[placement.triangle].T  # (3, 55) model vertex indices
        deltas = model.expression_deltas[:, index]  # (53, 3 corners, 55, 3 axes)
        return cls(
            name, np.asarray(identity, dtype=float), placement, head[index],
            deltas.transpose(1, 0, 3, 2).reshape(3, len(ARKIT_NAMES), -1).copy(),
        )  # fmt: skip

    def positions(self, controls: np.ndarray, head_fixed: bool = True) -> np.ndarray:
        """Marker positions ``(T, 55, 3)`` mm for controls ``(T, 53)``.

        ``head_fixed``: translate each frame so that TNOSE is at the origin, as
        in ``MOCAP_rotated`` files; otherwise in the model's frame.
        """
        c = np.asarray(controls, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != len(ARKIT_NAMES):
            raise ValueError(f"controls must have shape (T, {len(ARKIT_NAMES)}), got {c.shape}")
        out = np.empty((len(c), len(MARKERS), 3))
        for i in range(0, len(c), _CHUNK):  # chunks that stay in cache: several times faster
            out[i : i + _CHUNK] = self._positions(c[i : i + _CHUNK], head_fixed)
        return out

    def _positions(self, c: np.ndarray, head_fixed: bool) -> np.ndarray:
        # Component-major (3, T, 55) arrays: contiguous rows for the elementwise work.
        n = len(MARKERS)
        a, b, d = ((self.corners[j].T.reshape(-1) + c @ self.corner_deltas[j]).reshape(-1, 3, n)
                   .transpose(1, 0, 2) for j in range(3))  # fmt: skip
        w = self.placement.bary.T[:, None, :]  # (3, 1, 55)
        point = w[0] * a + w[1] * b + w[2] * d
        b = b - a
        d = d - a
        normal = np.stack([b[1] * d[2] - b[2] * d[1], b[2] * d[0] - b[0] * d[2],
                           b[0] * d[1] - b[1] * d[0]])  # fmt: skip
        scale = self.placement.offset * self.placement.sign / np.sqrt((normal**2).sum(axis=0))
        point += normal * scale
        if head_fixed:
            point -= point[:, :, MARKERS.index("TNOSE"), None]
        return point.transpose(1, 2, 0)

    def neutral(self) -> np.ndarray:
        """The 55 markers at rest, ``(55, 3)``."""
        return self.positions(np.zeros((1, len(ARKIT_NAMES))))[0]

    def thesis_deltas(self) -> np.ndarray:
        """``(14, 53, 3)``: each thesis blendshape's face-marker displacement on this actor.

        The blendshape is its :data:`~retarget_lib.facekit.THESIS_MIX` combination
        of controls; the displacement is the exact one of the markers (normal
        turning included) at weight 1.
        """
        mix = thesis_mix_matrix()
        n_face = len(FACE_MARKERS)
        return self.positions(mix)[:, :n_face] - self.neutral()[:n_face]


def actor_identity(session: int, gender: str) -> np.ndarray:
    """The ``(20,)`` identity weights of the actor of ``session`` (1-5) and ``gender`` (F, M)."""
    if session not in SESSIONS:
        raise ValueError(f"session must be one of {SESSIONS}, got {session!r}")
    if gender not in GENDERS:
        raise ValueError(f"gender must be one of {GENDERS}, got {gender!r}")
    model = load_face_model()
    rng = np.random.default_rng([ACTOR_SEED, session])
    draws = rng.standard_normal((2, model.identity_deltas.shape[0]))
    layout_size = [face_size(model.head(w)[model.landmarks]) for w in draws]
    male = int(np.argmax(layout_size))
    return draws[male] if gender == "M" else draws[1 - male]


@cache
def actor(session: int = 1, gender: str = "F") -> ScannedActor:
    """The scanned actor of an IEMOCAP session and gender (built once per process)."""
    return ScannedActor.build(f"Session{session} {gender}", actor_identity(session, gender))
