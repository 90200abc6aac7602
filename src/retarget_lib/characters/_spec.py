"""What a character is made of: the numbers of its parts, its design, and the face being built.

A :class:`Design` gathers the numbers of one character's head, eyes, brows,
mouth and driver travel (the ``*Spec`` classes and :class:`Motion`) with the
hooks a character overrides (its relief, skin colour, extra parts and marker
anchors). :class:`Face` is the mesh under construction, with what later steps
of :func:`retarget_lib.characters._face.build` need to know of it, and the
head surface that the relief and the eye sockets shape.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._mesh import Assembly, smoothstep


@dataclass(frozen=True)
class EyeSpec:
    """One (left) eye; the right eye is its mirror image."""

    x: float
    z: float
    radius: float
    protrude: float  # how far the upper-lid sphere stands out of the skin at the eye centre
    width: float = 58.0  # half-width of the opening, degrees around the eyeball
    upper: float = 27.0  # upper margin above the centre line, degrees
    lower: float = 21.0  # lower margin below it, degrees
    tilt: float = 4.0  # outer corner raised by this many degrees
    iris: float = 31.0  # iris radius, degrees from the front of the eyeball
    pupil: float = 13.0
    iris_colour: tuple[float, float, float] = (0.35, 0.22, 0.12)
    sclera: tuple[float, float, float] = (0.93, 0.92, 0.9)
    slit: bool = False  # a vertical slit pupil instead of a round one
    highlight: bool = False  # a painted catch-light (for the cartoon)
    lash: float = 4.0  # width of the dark upper lash line, degrees
    lash_colour: tuple[float, float, float] = (0.08, 0.06, 0.06)
    lid_colour: tuple[float, float, float] | None = None  # None: the skin colour
    lid_upper_gap: float = 1.17  # upper-lid sphere radius / eyeball radius
    lid_lower_gap: float = 1.10
    socket: tuple[float, float, float] = (1.45, 1.05, 0.8)  # half-width, -height up, -height down
    socket_depth: float = 0.75  # / eyeball radius

    def socket_offset(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """How far (mm, backwards) the skin is pushed in around both eyes."""
        ax = self.socket[0] * self.radius
        az = np.where(z > self.z, self.socket[1], self.socket[2]) * self.radius
        rho = np.hypot((np.abs(x) - self.x) / ax, (z - self.z) / az)
        return self.socket_depth * self.radius * smoothstep(1.05, 0.5, rho)


@dataclass(frozen=True)
class BrowSpec:
    """One (left) brow, as a curve in the front view; laid on the skin."""

    inner: tuple[float, float]  # (x, z)
    outer: tuple[float, float]
    arch: float  # height of the arch above the straight line between the ends
    thick_inner: float
    thick_outer: float
    colour: tuple[float, float, float]
    lift: float = 1.0  # how far it stands off the skin, mm


@dataclass(frozen=True)
class MouthSpec:
    """The mouth line, lips and jaw."""

    z: float  # height of the mouth line
    half_width: float  # corner x
    lip_upper: float  # height of the upper lip (red part) at the centre
    lip_lower: float
    lip_colour: tuple[float, float, float]
    pivot: tuple[float, float]  # jaw joint (y, z)
    jaw_angle: float  # radians at mouth_open = 1
    teeth: str = "human"  # "human", "fangs" or "none"
    teeth_colour: tuple[float, float, float] = (0.93, 0.91, 0.84)
    throat_colour: tuple[float, float, float] = (0.22, 0.05, 0.07)
    tongue_colour: tuple[float, float, float] = (0.62, 0.25, 0.28)


@dataclass(frozen=True)
class Motion:
    """Travel of the drivers at full weight, mm unless said otherwise."""

    smile_up: float = 7.0
    smile_out: float = 4.0
    smile_back: float = 4.0
    frown_down: float = 6.0
    narrow: float = 0.42  # fraction of the way to the midline
    push: float = 6.0
    brow_lift: float = 9.0
    knit_down: float = 5.0
    knit_in: float = 3.0
    cheek_up: float = 3.5
    snarl_up: float = 2.5
    chin_up: float = 3.0
    jaw_slide: float = 10.0  # the jaw also slides forward this far while opening


@dataclass(frozen=True)
class HeadSpec:
    """The base head before the relief."""

    rx: float  # half-width
    ry_front: float  # depth from the centre to the face
    ry_back: float  # depth from the centre to the back of the head
    rz: float  # half-height
    cz: float  # height of the centre
    flat: float = 1.6  # >1 flattens the face
    jaw_taper: float = 0.18  # fraction of width lost from the cheekbones to the chin
    jaw_top: float = 0.0  # taper starts at this height
    jaw_bottom: float = -80.0  # and is complete here
    rows: int = 76
    cols: int = 100


@dataclass
class Design:
    """Everything that makes one character; subclasses override the hooks."""

    name: str
    head: HeadSpec
    eye: EyeSpec
    brow: BrowSpec
    mouth: MouthSpec
    motion: Motion = field(default_factory=Motion)
    skin: tuple[float, float, float] = (0.87, 0.68, 0.56)
    shading: str = "soft"
    description: str = ""
    view: tuple[float, float] = (-100.0, 130.0)  # heights a front camera frames

    def relief(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Forward offset (mm, towards -y) of the face at front-view point ``(x, z)``."""
        raise NotImplementedError

    def skin_colour(self, p: np.ndarray, f: Face) -> np.ndarray:
        """Albedo (N, 3) in 0..1 of head vertices at ``p`` (neutral positions)."""
        return np.broadcast_to(np.array(self.skin), (len(p), 3)).copy()

    def extras(self, f: Face) -> None:
        """Add design-specific parts (hair, horns, ears, neck) to ``f.mesh``."""

    def anchors(self, f: Face) -> dict[str, tuple[float, float]]:
        """Actor marker -> character front-view point, for the marker warp (left side, midline)."""
        raise NotImplementedError


@dataclass
class Face:
    """A face under construction: the assembly plus what later steps need to know."""

    design: Design
    mesh: Assembly = field(default_factory=Assembly)
    cy: float = 0.0
    skin_depth: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    side: np.ndarray | None = None  # per head vertex: +1 upper seam copy, -1 lower, 0 otherwise
    seam_corner_x: float = 0.0
    eye_centre: np.ndarray | None = None  # left eye
    lid_rows: dict[str, np.ndarray] = field(default_factory=dict)
    drivers: dict[str, np.ndarray] = field(default_factory=dict)
    lid_marker: int = -1
    rim_depth: float = 0.0
    corner_vertex: int = -1
    deform: dict[str, str] = field(default_factory=dict)  # part -> how it deforms

    # ---------------------------------------------------------------- helpers
    def base_g(self, c: np.ndarray) -> np.ndarray:
        """The flattening profile: 1 - (1 - |c|)^flat, with the sign of ``c``."""
        q = self.design.head.flat
        return np.sign(c) * (1.0 - (1.0 - np.abs(c)) ** q)

    def width_scale(self, z: np.ndarray) -> np.ndarray:
        h = self.design.head
        return 1.0 - h.jaw_taper * smoothstep(h.jaw_top, h.jaw_bottom, z)

    def head_point(
        self, theta: np.ndarray, phi: np.ndarray, extra: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Base surface points for (theta, phi) pushed out by ``extra`` mm, and front-ness."""
        h = self.design.head
        s, c = np.sin(theta), np.cos(theta)
        z = h.cz + (h.rz + extra) * c
        cf = s * np.cos(phi)
        ry = h.ry_back + (h.ry_front - h.ry_back) * smoothstep(-0.25, 0.25, cf)
        x = (h.rx + extra) * self.width_scale(z) * s * np.sin(phi)
        y = self.cy - (ry + extra) * self.base_g(cf)
        return np.stack([x, y, z], axis=-1), cf

    def surface(
        self, theta: np.ndarray, phi: np.ndarray, extra: np.ndarray | float = 0.0
    ) -> np.ndarray:
        """Points of the finished skin (relief and eye sockets included), ``extra`` mm outside it."""
        d = self.design
        base, cf = self.head_point(theta, phi)
        front = smoothstep(0.05, 0.5, cf)
        x, z = base[..., 0], base[..., 2]
        out = base.copy()
        out[..., 1] += front * (d.eye.socket_offset(x, z) - d.relief(x, z))
        if np.any(np.asarray(extra) != 0):
            outward = self.head_point(theta, phi, 1.0)[0] - base
            outward /= np.linalg.norm(outward, axis=-1, keepdims=True)
            out = out + np.asarray(extra)[..., None] * outward
        return out
