"""Four blendshape characters to retarget onto: ``human``, ``cartoon``, ``beast`` and ``scan``.

The thesis drove three Unity characters (a female human, a cartoon made with an
"anime head" slider, and a beast) with its 14 blendshape weights. The first
three here are procedural stand-ins built in code from numpy and trimesh, with
no asset files, so the book can show the same comparisons. They are stylised,
not realistic: what matters is that at 256-512 px one can tell which eye is
closed, whether the mouth is open, smiling or frowning, and whether the brows
are up.

The fourth, ``scan``, is scanned, not procedural: the generic head of the ICT
Face Model Light (:mod:`retarget_lib.facekit`, MIT licence) with the thesis's
14 shapes mixed from the model's 53 ARKit-style controls
(:data:`retarget_lib.facekit.THESIS_MIX`) and its markers where the scanned
actors wear theirs (:mod:`retarget_lib.characters._scan`). It is about 20,800
vertices, left/right symmetric at neutral but not exactly in its expressions.

Conventions (the same as the motion-capture data, so markers and meshes can be
drawn side by side):

* Axes: +x to the character's **left**, +y **backwards** into the head, +z up;
  units are millimetres (roughly: the human and the scan are actor-sized, the
  others are about the same size); the tip of the nose is at the origin. The
  face looks towards -y, so a front camera sits at negative y looking along +y.
* Blendshapes are per-vertex **deltas**, displacements added to the neutral:
  ``pose(w) = vertices + w @ deltas`` with ``w`` the 14 weights in
  ``markers.BLENDSHAPES`` order, each in [0, 1].
* ``marker_vertex`` maps each of the 53 face markers (``markers.FACE_MARKERS``
  order) to the vertex at the same anatomical place, so the mesh yields a
  marker rig: :meth:`Character.marker_deltas` is the (14, 53, 3) displacement
  of those vertices at weight 1.

Example::

    from retarget_lib.characters import load_character
    beast = load_character("beast")
    w = np.zeros(14); w[4] = 1.0          # mouth_open
    verts = beast.pose(w)                 # (V, 3)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from ..markers import BLENDSHAPES, FACE_MARKERS, neutral_layout
from . import _designs
from ._face import MIX, blendshape_deltas, build, marker_vertices, mirror_map

if TYPE_CHECKING:
    import trimesh

__all__ = [
    "CHARACTERS",
    "UNITY_SCALE",
    "Character",
    "check_weights",
    "driver_mix",
    "load_character",
    "scan_controls",
    "scanned_head",
    "unity_weights",
]

CHARACTERS: tuple[str, ...] = ("human", "cartoon", "beast", "scan")
"""The names :func:`load_character` accepts, in the order the book shows them."""

UNITY_SCALE = 100.0
"""Unity blendshape weights run from 0 to 100 (thesis, Appendix A.2)."""

_TOLERANCE = 1e-9


def check_weights(weights: object, n: int = len(BLENDSHAPES)) -> np.ndarray:
    """``weights`` as a float array of shape (n,) or (T, n) with values in [0, 1].

    Raises ``ValueError`` for another shape, non-finite values, or values
    outside [0, 1] by more than 1e-9 (those within are clipped).
    """
    w = np.asarray(weights, dtype=float)
    if w.ndim not in (1, 2) or w.shape[-1] != n:
        raise ValueError(f"weights must have shape ({n},) or (T, {n}), got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite (no NaN or inf)")
    lo, hi = float(w.min(initial=0.0)), float(w.max(initial=0.0))
    if lo < -_TOLERANCE or hi > 1.0 + _TOLERANCE:
        raise ValueError(
            f"weights must lie in [0, 1] (got min {lo:.6g}, max {hi:.6g}); "
            "clip model predictions first, e.g. np.clip(w, 0, 1)"
        )
    return np.clip(w, 0.0, 1.0)


def unity_weights(weights: object) -> np.ndarray:
    """Weights in [0, 1] as the 0..100 values a Unity ``SkinnedMeshRenderer`` expects.

    The thesis's Unity script (Appendix A.2) reads weights in [0, 1] and
    multiplies them by 100 before setting each blendshape. Accepts (14,) or
    (T, 14); raises ``ValueError`` like :meth:`Character.pose`.
    """
    return check_weights(weights) * UNITY_SCALE


@dataclass(frozen=True, eq=False)
class Character:
    """A blendshape character: neutral mesh, its deltas (the thesis's 14), colours and a marker map.

    Attributes:
        name: ``"human"``, ``"cartoon"``, ``"beast"``, ``"scan"`` (or your own).
        vertices: (V, 3) float neutral positions, mm, mocap axes (see the module).
        faces: (F, 3) int triangles, counter-clockwise seen from outside.
        deltas: (K, V, 3) float displacement of every vertex at weight 1, K = len(names).
        colours: (V, 4) uint8 RGBA albedo per vertex.
        marker_vertex: (53,) int vertex of each face marker, ``FACE_MARKERS`` order.
        parts: part name -> vertex indices (``"head"``, ``"eyeball"``, ``"lid_upper_l"``...).
        mirror: (V,) int index of each vertex's mirror image across x = 0 (the
            meshes are left/right symmetric: exactly the procedural ones, the
            scan's neutral to 0.05 mm), or ``None`` if unknown.
        frame: (2, 3) corners of the box a front camera should frame.
        shading: ``"soft"`` or ``"toon"``, a hint for renderers.
        description: one line for people.
        names: the blendshape names, in the order of ``deltas``: the thesis's 14
            (:data:`~retarget_lib.markers.BLENDSHAPES`) unless given
            (:func:`scan_controls` has the face model's 53 ARKit-style controls).
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    deltas: np.ndarray
    colours: np.ndarray
    marker_vertex: np.ndarray
    parts: Mapping[str, np.ndarray] = field(default_factory=dict)
    mirror: np.ndarray | None = None
    frame: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    shading: str = "soft"
    description: str = ""
    names: tuple[str, ...] = BLENDSHAPES

    def __post_init__(self) -> None:
        v, d = self.vertices, self.deltas
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"vertices must be (V, 3), got {v.shape}")
        if d.shape != (len(self.names), *v.shape):
            raise ValueError(f"deltas must be ({len(self.names)}, {len(v)}, 3), got {d.shape}")
        if self.colours.shape != (len(v), 4) or self.colours.dtype != np.uint8:
            raise ValueError(f"colours must be (V, 4) uint8, got {self.colours.shape}")
        if self.marker_vertex.shape != (len(FACE_MARKERS),):
            raise ValueError(f"marker_vertex must be (53,), got {self.marker_vertex.shape}")
        if self.faces.min() < 0 or self.faces.max() >= len(v):
            raise ValueError("faces index vertices that do not exist")

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    def pose(self, weights: object) -> np.ndarray:
        """Vertices for weights (K,) -> (V, 3), or (T, K) -> (T, V, 3)."""
        w = check_weights(weights, len(self.names))
        flat = self.deltas.reshape(len(self.names), -1)
        out = self.vertices.reshape(-1) + w @ flat
        return out.reshape(*w.shape[:-1], *self.vertices.shape)

    def marker_positions(self, weights: object = None) -> np.ndarray:
        """The 53 marker vertices: (53, 3) at neutral or for (K,), (T, 53, 3) for (T, K)."""
        idx = self.marker_vertex
        if weights is None:
            return self.vertices[idx].copy()
        w = check_weights(weights, len(self.names))
        d = self.deltas[:, idx].reshape(len(self.names), -1)
        out = self.vertices[idx].reshape(-1) + w @ d
        return out.reshape(*w.shape[:-1], len(idx), 3)

    def marker_deltas(self) -> np.ndarray:
        """(K, 53, 3) displacement of each marker vertex at weight 1: a marker rig."""
        return self.deltas[:, self.marker_vertex].copy()

    def unity_weights(self, weights: object) -> np.ndarray:
        """``weights`` x 100, the range of Unity blendshapes (see :func:`unity_weights`)."""
        return check_weights(weights, len(self.names)) * UNITY_SCALE

    def to_trimesh(self, weights: object = None) -> trimesh.Trimesh:
        """The (posed) mesh as a ``trimesh.Trimesh`` with vertex colours (not merged or fixed)."""
        import trimesh

        verts = self.vertices if weights is None else self.pose(weights)
        if verts.ndim != 2:
            raise ValueError("to_trimesh takes one frame of weights, shape (14,)")
        return trimesh.Trimesh(
            vertices=verts, faces=self.faces, vertex_colors=self.colours, process=False
        )

    def __repr__(self) -> str:
        return (
            f"Character({self.name!r}, {self.n_vertices} vertices, {len(self.faces)} faces, "
            f"{len(self.names)} blendshapes)"
        )


_FRAMED = ("head", "hair", "horn", "ear", "eyeball")


def _from_design(design: _designs.Design) -> Character:
    face = build(design)
    verts, faces, rgb = face.mesh.arrays()
    mirror = mirror_map(face)
    markers = marker_vertices(face, neutral_layout()[: len(FACE_MARKERS)], verts, mirror)
    deltas = blendshape_deltas(face)
    colours = np.concatenate(
        [
            np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8),
            np.full((len(verts), 1), 255, np.uint8),
        ],
        axis=1,
    )
    parts = {name: face.mesh.part(name) for name in face.mesh.ranges}
    framed = np.concatenate([parts[p] for p in _FRAMED if p in parts])
    box = np.array([verts[framed].min(axis=0), verts[framed].max(axis=0)])
    box[:, 2] = design.view
    for arr in (verts, faces, deltas, colours, markers, box, mirror, *parts.values()):
        arr.setflags(write=False)
    return Character(
        name=design.name,
        vertices=verts,
        faces=faces,
        deltas=deltas,
        colours=colours,
        marker_vertex=markers,
        parts=MappingProxyType(parts),
        mirror=mirror,
        frame=box,
        shading=design.shading,
        description=design.description,
    )


def _scan() -> Character:
    from ._scan import scan  # imports this module's Character, so only when asked for

    return scan()


_FACTORIES: dict[str, Callable[[], Character]] = {
    "human": lambda: _from_design(_designs.human()),
    "cartoon": lambda: _from_design(_designs.cartoon()),
    "beast": lambda: _from_design(_designs.beast()),
    "scan": _scan,
}


@cache
def load_character(name: str) -> Character:
    """Build (once; later calls return the same object) the character called ``name``."""
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f"unknown character {name!r}; choose one of {CHARACTERS}") from None
    return factory()


def driver_mix() -> dict[str, dict[str, float]]:
    """Each blendshape's mix of drivers (for documentation and tests)."""
    return {k: dict(v) for k, v in MIX.items()}


@cache
def scan_controls() -> Character:
    """The ``scan`` character with the face model's 53 controls as its blendshapes (ARKit names)."""
    from ._scan import scan_controls as build

    return build()


def scanned_head(identity: np.ndarray, name: str = "scanned actor") -> Character:
    """The ``scan`` character with the head of an identity (see :func:`._scan.scanned_head`)."""
    from ._scan import scanned_head as build_head

    return build_head(identity, name)
