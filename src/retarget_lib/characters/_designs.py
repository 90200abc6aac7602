"""The three characters of the thesis, in spirit: a woman, a cartoon ("anime head") and a beast."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._mesh import frame_from, gauss, grid_faces, smoothstep, tube, unit_sphere
from ._spec import BrowSpec, Design, EyeSpec, Face, HeadSpec, Motion, MouthSpec

# ---------------------------------------------------------------- shared parts


def _mix(a: np.ndarray, b: np.ndarray | tuple[float, ...], t: np.ndarray) -> np.ndarray:
    return a * (1.0 - t[:, None]) + np.asarray(b, dtype=float)[None, :] * t[:, None]


def _lips(p: np.ndarray, f: Face) -> tuple[np.ndarray, np.ndarray]:
    """How much each head vertex is lip (0..1), and the dark line where the lips meet."""
    m = f.design.mouth
    xc = f.seam_corner_x
    x, z = p[:, 0], p[:, 2]
    side = f.side if f.side is not None and len(f.side) == len(p) else np.zeros(len(p))
    u = np.clip(1.0 - (x / xc) ** 2, 0.0, 1.0)
    h_up = m.lip_upper * np.sqrt(u) * (1.0 - 0.2 * np.exp(-((x / 3.5) ** 2)))
    h_lo = m.lip_lower * u**0.45
    d = z - m.z
    front = p[:, 1] < f.cy - 0.4 * f.design.head.ry_front
    up = (d >= -1e-6) & (side >= 0) & front
    lo = (d <= 1e-6) & (side <= 0) & front
    t = np.zeros(len(p))
    # smoothstep's edges broadcast: per-vertex edges here.
    t[up] = smoothstep(h_up[up] + 0.9, h_up[up] - 0.9, d[up])  # type: ignore[arg-type]
    t[lo] = np.maximum(t[lo], smoothstep(h_lo[lo] + 0.9, h_lo[lo] - 0.9, -d[lo]))  # type: ignore[arg-type]
    t *= np.abs(x) <= xc + 1e-6
    line = (np.abs(d) < 1.3) & (np.abs(x) <= xc + 1e-6) & front
    return t, line.astype(float) * smoothstep(1.3, 0.3, np.abs(d))


def _phi(p: np.ndarray, f: Face) -> np.ndarray:
    """Azimuth of points around the head axis, 0 at the face, +/- pi at the back."""
    return np.arctan2(p[:, 0], -(p[:, 1] - f.cy))


def _neck(f: Face, rx: float, ry: float, y: float, top: float, bottom: float, colour) -> None:
    zs = np.linspace(top, bottom, 14)
    phi = np.linspace(-np.pi, np.pi, 40, endpoint=False)
    zz, pp = np.meshgrid(zs, phi, indexing="ij")
    flare = 1.0 + 0.25 * smoothstep(bottom + 40.0, bottom, zz)
    verts = np.stack([rx * flare * np.sin(pp), y - ry * flare * np.cos(pp), zz], -1).reshape(-1, 3)
    faces = grid_faces(len(zs), len(phi), wrap=True)
    centre = np.array([0.0, y, bottom])
    last = (len(zs) - 1) * len(phi)
    j = np.arange(len(phi))
    cap = np.stack([np.full(len(phi), len(verts)), last + j, last + (j + 1) % len(phi)], axis=1)
    verts = np.concatenate([verts, [centre]])
    faces = np.concatenate([faces, cap])
    shade = 0.88 + 0.12 * smoothstep(bottom, top, verts[:, 2])
    f.mesh.add("neck", verts, faces, np.asarray(colour)[None, :] * shade[:, None])
    f.deform["neck"] = "static"


def _hair_cap(
    f: Face,
    hairline: tuple[tuple[float, float], ...],
    thickness: float,
    colour: tuple[float, float, float],
    *,
    rows: int = 20,
    cols: int = 64,
    fringe: float = 0.0,
    locks: int = 11,
) -> None:
    """A shell over the skull from the crown down to ``hairline``, ``thickness`` mm thick.

    ``hairline`` lists (azimuth in radians from the face, height in mm); rows
    run from the crown to the line, so the edge is smooth. ``fringe`` hangs
    pointed locks that far below the line over the forehead.
    """
    h = f.design.head
    phi = np.linspace(-np.pi, np.pi, cols, endpoint=False)
    az, zl = np.array(hairline).T
    line = np.interp(np.abs(phi), az, zl)
    if fringe:
        lock = 1.0 - np.abs(((phi / (2 * np.pi / locks / 2)) % 2.0) - 1.0)
        line = line - fringe * lock**1.5 * smoothstep(1.0, 0.4, np.abs(phi))
    theta_line = np.arccos(np.clip((line - h.cz) / h.rz, -1.0, 1.0))
    t = np.linspace(0.0, 1.0, rows + 1)[1:] ** 0.9
    tt = t[:, None] * theta_line[None, :]
    pp = np.broadcast_to(phi, tt.shape)
    edge = smoothstep(1.0, 0.8, t)[:, None]
    pts = f.surface(tt, pp, extra=1.2 + thickness * np.broadcast_to(edge, tt.shape))
    verts = pts.reshape(-1, 3)
    top = f.surface(np.array(0.0), np.array(0.0), extra=np.array(1.2 + thickness))
    verts = np.concatenate([[top], verts])
    faces = grid_faces(rows, cols, wrap=True) + 1
    j = np.arange(cols)
    cap = np.stack([np.zeros(cols, int), 1 + (j + 1) % cols, 1 + j], axis=1)
    faces = np.concatenate([cap, faces])
    streak = 0.9 + 0.1 * np.cos(np.arctan2(verts[:, 0], verts[:, 1] - f.cy) * 23.0)
    shine = 1.0 + 0.15 * smoothstep(60.0, 140.0, verts[:, 2])
    col = np.asarray(colour)[None, :] * (streak * shine)[:, None]
    f.mesh.add("hair", verts, faces, np.clip(col, 0, 1))
    f.deform["hair"] = "static"


def _hair_curtain(
    f: Face,
    colour: tuple[float, float, float],
    *,
    start: float,
    phi0: float,
    bottom: float,
    extra: float,
    flare: float,
    rows: int = 14,
    cols: int = 36,
) -> None:
    """Long hair hanging around the back and sides from height ``start`` down to ``bottom``.

    Double-sided (its inside, seen past the neck, is darker). ``phi0`` is the
    azimuth of its front edges; ``flare`` mm of outward spread per 100 mm of drop.
    """
    h = f.design.head
    t = np.linspace(0.0, 1.0, rows)
    phi = np.linspace(phi0, 2.0 * np.pi - phi0, cols)
    tt, pp = np.meshgrid(t, phi, indexing="ij")
    ragged = 8.0 * np.abs(np.cos(pp * 7.0)) + 6.0 * smoothstep(
        2.2, 1.2, np.abs(np.angle(np.exp(1j * pp)))
    )
    zz = start + tt * (bottom + ragged - start)
    theta = np.arccos(np.clip((np.maximum(zz, h.cz) - h.cz) / h.rz, -1, 1))
    grow = extra + flare * np.clip(h.cz - zz, 0.0, None) / 100.0
    pts = f.surface(theta, pp, extra=grow)
    pts[..., 2] = zz
    verts = pts.reshape(-1, 3)
    faces = grid_faces(rows, cols)
    out = verts - np.array([0.0, f.cy, 0.0])
    out[:, 2] = 0.0
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    if np.sum(np.einsum("ij,ij->i", fn, out[faces].mean(1))) < 0:
        faces = faces[:, ::-1]
    streak = 0.88 + 0.12 * np.cos(pp.reshape(-1) * 31.0)
    shade = 0.8 + 0.2 * smoothstep(bottom, start, verts[:, 2])
    col = np.asarray(colour)[None, :] * (streak * shade)[:, None]
    inner = verts - 0.8 * out / np.linalg.norm(out, axis=1, keepdims=True)
    f.mesh.add("hair_long", verts, faces, col)
    f.mesh.add("hair_long", inner, faces[:, ::-1], col * 0.55)
    f.deform["hair_long"] = "static"


# ---------------------------------------------------------------- the woman


HUMAN_HAIRLINE = ((0.0, 101.0), (0.6, 96.0), (1.2, 70.0), (1.45, 25.0), (1.9, 15.0),
                  (2.3, -35.0), (np.pi, -45.0))  # fmt: skip


@dataclass
class Human(Design):
    """A young woman with long dark hair, made to match the actor's proportions."""

    hair: tuple[float, float, float] = (0.30, 0.17, 0.09)

    def relief(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        ax = np.abs(x)
        m = self.mouth
        t = np.clip((40.0 - z) / 40.0, 0.0, 1.0)
        ridge = (1.5 + 15.5 * t**1.35) * (1.0 - smoothstep(0.0, -11.0, z))
        nose = ridge * np.exp(-((ax / (6.0 + 5.0 * t)) ** 2)) * smoothstep(50.0, 38.0, z)
        nose += 3.5 * gauss(ax, z, 0.0, -1.0, 8.0, 6.5) + 5.0 * gauss(ax, z, 13.0, 1.0, 6.0, 5.0)
        face = 3.0 * np.exp(-(((ax - 28.0) / 22.0) ** 2)) * np.exp(-(((z - 53.0) / 7.0) ** 2))
        face += 4.5 * gauss(ax, z, 46.0, 8.0, 16.0, 13.0)
        face += 3.0 * gauss(ax, z, 0.0, m.z + 12.0, 14.0, 8.0)
        lips = 4.2 * np.exp(-(((z - (m.z + 4.5)) / 5.0) ** 2) - (ax / (0.95 * m.half_width)) ** 4)
        lips += 4.8 * np.exp(-(((z - (m.z - 5.5)) / 5.5) ** 2) - (ax / (0.9 * m.half_width)) ** 4)
        face += 10.0 * gauss(ax, z, 0.0, -66.0, 18.0, 11.0)
        face -= 2.0 * gauss(ax, z, 0.0, m.z - 14.0, 14.0, 4.0)
        face += 2.0 * gauss(ax, z, 0.0, 85.0, 35.0, 25.0)
        return nose + face + lips

    def skin_colour(self, p: np.ndarray, f: Face) -> np.ndarray:
        col = np.tile(np.array(self.skin), (len(p), 1))
        ax, z = np.abs(p[:, 0]), p[:, 2]
        col = _mix(col, (0.9, 0.55, 0.5), 0.28 * gauss(ax, z, 45.0, 2.0, 14.0, 12.0))
        lip, line = _lips(p, f)
        col = _mix(col, self.mouth.lip_colour, lip)
        col = _mix(col, (0.35, 0.12, 0.13), 0.7 * line)
        col = _mix(col, (0.62, 0.45, 0.42), 0.5 * gauss(ax, z, 33.0, 44.0, 13.0, 6.0))
        phi = np.abs(_phi(p, f))
        line_z = np.interp(phi, *np.array(HUMAN_HAIRLINE).T)
        col = _mix(col, self.hair, smoothstep(line_z - 2.0, line_z + 4.0, z))
        return col

    def extras(self, f: Face) -> None:
        h = self.head
        _neck(f, 44.0, 44.0, f.cy + 8.0, -40.0, -175.0, np.array(self.skin) * 0.93)
        _hair_cap(f, HUMAN_HAIRLINE, 11.0, self.hair)
        _hair_curtain(
            f, self.hair, start=h.cz + 40.0, phi0=1.2, bottom=-135.0, extra=10.0, flare=18.0
        )

    def anchors(self, f: Face) -> dict[str, tuple[float, float]]:
        m = self.mouth
        xc = f.seam_corner_x
        return {
            "TNOSE": (0.0, 0.0),
            "MH": (0.0, 40.0),
            "FH2": (0.0, 82.0),
            "FH3": (25.0, 97.0),
            "CH2": (0.0, -65.0),
            "CH3": (26.0, -59.0),
            "Mou5": (xc, m.z),
            "Mou3": (0.0, m.z + m.lip_upper + 4.0),
            "Mou7": (0.0, m.z - m.lip_lower - 9.0),
            "EYE": (self.eye.x, self.eye.z),
            "LC3": (62.0, 24.0),
            "LC1": (50.0, -46.0),
            "LBRO1": (7.0, 58.0),
            "LBRO4": (61.0, 45.0),
            "LNSTRL": (15.0, 1.0),
        }


def human() -> Human:
    return Human(
        name="human",
        description="a young woman: the thesis's 'female' character",
        head=HeadSpec(rx=71.0, ry_front=95.0, ry_back=82.0, rz=126.0, cz=30.0, jaw_taper=0.2),
        eye=EyeSpec(
            x=33.0,
            z=37.0,
            radius=12.5,
            protrude=3.5,
            iris_colour=(0.33, 0.45, 0.3),
            upper=23.0,
            lower=18.0,
            iris=33.0,
            pupil=13.0,
            lid_colour=(0.8, 0.6, 0.52),
            lash=7.0,
        ),
        brow=BrowSpec(
            inner=(10.0, 51.0),
            outer=(56.0, 50.0),
            arch=6.0,
            thick_inner=5.0,
            thick_outer=2.4,
            colour=(0.22, 0.13, 0.08),
        ),
        mouth=MouthSpec(
            z=-35.0,
            half_width=27.0,
            lip_upper=7.0,
            lip_lower=8.0,
            lip_colour=(0.74, 0.33, 0.36),
            pivot=(90.0, 8.0),
            jaw_angle=0.3,
        ),
        motion=Motion(),
        skin=(0.9, 0.72, 0.6),
        view=(-98.0, 128.0),
    )


# ---------------------------------------------------------------- the cartoon


CARTOON_HAIRLINE = ((0.0, 100.0), (0.9, 92.0), (1.3, 40.0), (1.7, 20.0), (2.4, -20.0),
                    (np.pi, -30.0))  # fmt: skip


@dataclass
class Cartoon(Design):
    """An anime-style head: big round eyes set low, a dot of a nose, a small mouth, bangs."""

    hair: tuple[float, float, float] = (0.5, 0.28, 0.66)

    def relief(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        ax = np.abs(x)
        m = self.mouth
        nose = 6.0 * gauss(ax, z, 0.0, 1.0, 5.0, 6.0) + 2.0 * gauss(ax, z, 0.0, 12.0, 4.0, 10.0)
        face = 3.0 * gauss(ax, z, 40.0, 2.0, 22.0, 16.0)
        face += 1.8 * np.exp(-(((z - (m.z + 2.0)) / 4.0) ** 2) - (ax / m.half_width) ** 4)
        face += 1.8 * np.exp(-(((z - (m.z - 3.0)) / 4.0) ** 2) - (ax / m.half_width) ** 4)
        face += 5.0 * gauss(ax, z, 0.0, -58.0, 14.0, 9.0)
        face += 2.5 * gauss(ax, z, 0.0, 75.0, 40.0, 30.0)
        return nose + face

    def skin_colour(self, p: np.ndarray, f: Face) -> np.ndarray:
        col = np.tile(np.array(self.skin), (len(p), 1))
        ax, z = np.abs(p[:, 0]), p[:, 2]
        col = _mix(col, (1.0, 0.6, 0.62), 0.55 * gauss(ax, z, 42.0, -2.0, 12.0, 7.0))
        lip, line = _lips(p, f)
        col = _mix(col, self.mouth.lip_colour, lip)
        col = _mix(col, (0.45, 0.15, 0.18), 0.85 * line)
        phi = np.abs(_phi(p, f))
        line_z = np.interp(phi, *np.array(CARTOON_HAIRLINE).T)
        col = _mix(col, self.hair, smoothstep(line_z - 2.0, line_z + 4.0, z))
        return col

    def extras(self, f: Face) -> None:
        _neck(f, 30.0, 32.0, f.cy + 12.0, -40.0, -170.0, np.array(self.skin) * 0.9)
        _hair_cap(f, CARTOON_HAIRLINE, 15.0, self.hair, fringe=26.0, locks=13)
        _hair_curtain(
            f, self.hair, start=self.head.cz + 40.0, phi0=1.3, bottom=-72.0, extra=16.0, flare=22.0
        )

    def anchors(self, f: Face) -> dict[str, tuple[float, float]]:
        m, e, b = self.mouth, self.eye, self.brow
        xc = f.seam_corner_x
        return {
            "TNOSE": (0.0, 0.0),
            "MH": (0.0, e.z + 4.0),
            "FH2": (0.0, 80.0),
            "FH3": (26.0, 92.0),
            "CH2": (0.0, -58.0),
            "CH3": (16.0, -54.0),
            "Mou5": (xc, m.z),
            "Mou3": (0.0, m.z + 8.0),
            "Mou7": (0.0, m.z - 10.0),
            "EYE": (e.x, e.z),
            "LC3": (e.x + 1.85 * e.radius, e.z - 6.0),
            "LC1": (40.0, -50.0),
            "LBRO1": (b.inner[0] - 4.0, b.inner[1] + 3.0),
            "LBRO4": (b.outer[0] + 3.0, b.outer[1] - 4.0),
            "LNSTRL": (8.0, 1.0),
        }


def cartoon() -> Cartoon:
    return Cartoon(
        name="cartoon",
        description="an anime-style head: the thesis's cartoon character",
        head=HeadSpec(
            rx=80.0,
            ry_front=84.0,
            ry_back=92.0,
            rz=112.0,
            cz=50.0,
            flat=1.35,
            jaw_taper=0.4,
            jaw_top=15.0,
            jaw_bottom=-62.0,
        ),
        eye=EyeSpec(
            x=37.0,
            z=27.0,
            radius=17.0,
            protrude=5.0,
            width=60.0,
            upper=36.0,
            lower=28.0,
            tilt=3.0,
            iris=46.0,
            pupil=21.0,
            iris_colour=(0.22, 0.36, 0.8),
            highlight=True,
            lash=12.0,
            lash_colour=(0.05, 0.03, 0.06),
            lid_upper_gap=1.32,
            lid_lower_gap=1.17,
            socket=(1.4, 1.05, 0.85),
        ),
        brow=BrowSpec(
            inner=(15.0, 58.0),
            outer=(55.0, 61.0),
            arch=4.0,
            thick_inner=3.6,
            thick_outer=2.0,
            colour=(0.32, 0.16, 0.38),
        ),
        mouth=MouthSpec(
            z=-32.0,
            half_width=15.0,
            lip_upper=2.5,
            lip_lower=3.5,
            lip_colour=(0.92, 0.52, 0.55),
            pivot=(88.0, 14.0),
            jaw_angle=0.38,
            teeth="human",
            tongue_colour=(0.85, 0.38, 0.42),
        ),
        motion=Motion(
            smile_up=6.0,
            smile_out=3.0,
            smile_back=2.5,
            frown_down=5.0,
            push=4.0,
            brow_lift=10.0,
            knit_down=4.0,
            knit_in=2.0,
            cheek_up=3.0,
        ),
        skin=(1.0, 0.88, 0.8),
        shading="toon",
        view=(-85.0, 135.0),
    )


# ---------------------------------------------------------------- the beast


def _horn(f: Face, theta: float, phi: float, colour, length: float, base_r: float) -> None:
    base = f.surface(np.array(theta), np.array(phi), extra=np.array(-6.0))
    u = np.linspace(0.0, 1.0, 18)
    ctrl = np.array([[0.0, 0.0, 0.0], [0.55, -0.15, 0.55], [1.0, 0.35, 0.9]]) * length
    curve = (
        ((1 - u) ** 2)[:, None] * ctrl[0]
        + (2 * u * (1 - u))[:, None] * ctrl[1]
        + (u**2)[:, None] * ctrl[2]
    )
    centre = base + curve
    radius = base_r * (1.0 - u) ** 0.8 + 0.4
    verts, faces = tube(centre, radius, 14)
    rings = np.repeat(u, 14)
    tip = np.array([verts[-1]])
    verts = np.concatenate([verts, tip + (centre[-1] - centre[-2]) * 0.5])
    n = 14
    last = len(verts) - 1 - n
    j = np.arange(n)
    cap = np.stack([np.full(n, len(verts) - 1), last + j, last + (j + 1) % n], axis=1)
    faces = _orient_radial(verts, np.concatenate([faces, cap]), centre)
    band = 0.92 + 0.08 * np.sin(rings * 40.0)
    col = np.asarray(colour)[None, :] * (band * (1.0 - 0.45 * smoothstep(0.6, 1.0, rings)))[:, None]
    col = np.concatenate([col, col[-1:]])
    f.mesh.add_pair("horn", "horn", verts, faces, col)
    f.deform["horn"] = "static"


def _orient_radial(verts: np.ndarray, faces: np.ndarray, centre: np.ndarray) -> np.ndarray:
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    mid = tri.mean(axis=1)
    nearest = centre[np.argmin(((mid[:, None, :] - centre[None]) ** 2).sum(-1), axis=1)]
    return faces if np.sum(np.einsum("ij,ij->i", fn, mid - nearest)) >= 0 else faces[:, ::-1]


def _ear(
    f: Face,
    theta: float,
    phi: float,
    size: tuple[float, float, float],
    point: float,
    direction: tuple[float, float, float],
    colour,
    inner,
) -> None:
    """A flattened ellipsoid ear (pointed when ``point`` > 0) stuck into the side of the head."""
    verts, faces = unit_sphere(12, 18)
    u = verts[:, 0]  # along the ear
    taper = np.where(u > 0, (1.0 - u) ** point if point else 1.0, 1.0)
    local = np.stack(
        [(u + 1.0) * 0.5 * size[0], verts[:, 1] * size[1] * taper, verts[:, 2] * size[2] * taper],
        axis=1,
    )
    base = f.surface(np.array(theta), np.array(phi), extra=np.array(-4.0))
    rot = frame_from(np.array(direction), np.array([0.0, -1.0, 0.0]))
    world = base + local @ rot.T
    col = np.tile(np.asarray(colour), (len(verts), 1))
    front = (verts[:, 2] > 0.2) & (np.abs(verts[:, 1]) < 0.7) & (u > -0.5)
    col[front] = inner
    f.mesh.add_pair("ear", "ear", world, faces, col)
    f.deform["ear"] = "static"


@dataclass
class Beast(Design):
    """A horned, green-grey beast with a muzzle, slit-pupilled eyes, heavy brows and fangs."""

    dark: tuple[float, float, float] = (0.27, 0.36, 0.27)
    belly: tuple[float, float, float] = (0.66, 0.68, 0.52)

    def relief(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        ax = np.abs(x)
        m = self.mouth
        snout = self.snout(x, z)
        bridge = (
            9.0 * np.exp(-((ax / 14.0) ** 2)) * smoothstep(55.0, 10.0, z) * smoothstep(-8.0, 6.0, z)
        )
        pad = 6.0 * gauss(ax, z, 0.0, -1.0, 16.0, 8.0)
        face = 9.0 * np.exp(-(((ax - 30.0) / 26.0) ** 2) - ((z - 52.0) / 8.0) ** 2)  # brow ridge
        face += 7.0 * gauss(ax, z, 52.0, 10.0, 18.0, 16.0)
        face += 3.0 * np.exp(-(((z - (m.z + 4.0)) / 5.0) ** 2) - (ax / m.half_width) ** 4)
        face += 3.5 * np.exp(-(((z - (m.z - 5.0)) / 6.0) ** 2) - (ax / m.half_width) ** 4)
        face += 6.0 * gauss(ax, z, 0.0, -66.0, 30.0, 10.0)
        return snout + bridge + pad + face

    def snout(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The muzzle: a rounded block pushed forward over the nose and mouth."""
        plateau = smoothstep(14.0, -4.0, z) * smoothstep(-78.0, -52.0, z)
        return 30.0 * np.exp(-((np.abs(x) / 42.0) ** 4)) * plateau

    def skin_colour(self, p: np.ndarray, f: Face) -> np.ndarray:
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        ax = np.abs(x)
        col = np.tile(np.array(self.skin), (len(p), 1))
        col = _mix(
            col, self.dark, smoothstep(60.0, 120.0, z) + 0.5 * smoothstep(f.cy, f.cy + 60, y)
        )
        col = _mix(
            col, self.belly, 0.8 * smoothstep(-45.0, -75.0, z) * smoothstep(f.cy, f.cy - 40, y)
        )
        spots = np.sin(ax * 0.21 + 1.3) * np.sin(z * 0.23) * np.sin((y + z) * 0.17)
        col = _mix(col, self.dark, 0.45 * smoothstep(0.35, 0.6, spots) * smoothstep(-10.0, 20.0, z))
        muzzle = smoothstep(0.35, 0.8, self.snout(x, z) / 30.0) * (y < f.cy - 40.0)
        col = _mix(col, self.belly, 0.75 * muzzle)
        pad = np.exp(-((ax / 17.0) ** 2) - ((z - 1.0) / 9.0) ** 2)
        col = _mix(col, (0.18, 0.2, 0.18), smoothstep(0.35, 0.6, pad))
        nostril = gauss(ax, z, 7.5, -2.0, 3.2, 2.2)
        col = _mix(col, (0.04, 0.05, 0.04), smoothstep(0.4, 0.8, nostril))
        lip, line = _lips(p, f)
        col = _mix(col, self.mouth.lip_colour, lip)
        col = _mix(col, (0.08, 0.1, 0.08), 0.9 * line)
        return col

    def extras(self, f: Face) -> None:
        _neck(f, 62.0, 60.0, f.cy + 10.0, -40.0, -180.0, np.array(self.skin) * 0.85)
        _horn(f, 0.55, 0.6, (0.86, 0.8, 0.64), 75.0, 11.0)
        _ear(f, 1.5, 1.45, (42.0, 13.0, 4.0), 0.9, (1.0, 0.15, 0.55), self.dark, (0.55, 0.35, 0.35))

    def anchors(self, f: Face) -> dict[str, tuple[float, float]]:
        m, e, b = self.mouth, self.eye, self.brow
        xc = f.seam_corner_x
        return {
            "TNOSE": (0.0, 0.0),
            "MH": (0.0, 40.0),
            "FH2": (0.0, 84.0),
            "FH3": (28.0, 98.0),
            "CH2": (0.0, -72.0),
            "CH3": (30.0, -66.0),
            "Mou5": (xc, m.z),
            "Mou3": (0.0, m.z + 12.0),
            "Mou7": (0.0, m.z - 15.0),
            "EYE": (e.x, e.z),
            "LC3": (e.x + 2.4 * e.radius, e.z - 10.0),
            "LC1": (58.0, -52.0),
            "LBRO1": (b.inner[0] - 4.0, b.inner[1] + 4.0),
            "LBRO4": (b.outer[0] + 4.0, b.outer[1] - 6.0),
            "LNSTRL": (12.0, 1.0),
        }


def beast() -> Beast:
    return Beast(
        name="beast",
        description="a horned beast with a muzzle: the thesis's beast character",
        head=HeadSpec(
            rx=84.0,
            ry_front=92.0,
            ry_back=92.0,
            rz=122.0,
            cz=38.0,
            flat=1.45,
            jaw_taper=0.05,
            jaw_top=0.0,
            jaw_bottom=-80.0,
        ),
        eye=EyeSpec(
            x=38.0,
            z=36.0,
            radius=13.0,
            protrude=3.5,
            width=55.0,
            upper=21.0,
            lower=16.0,
            tilt=9.0,
            iris=40.0,
            pupil=14.0,
            iris_colour=(0.95, 0.68, 0.08),
            sclera=(0.85, 0.8, 0.55),
            slit=True,
            lash=8.0,
            lash_colour=(0.05, 0.06, 0.05),
            lid_colour=(0.3, 0.36, 0.27),
            socket=(1.5, 1.0, 0.85),
        ),
        brow=BrowSpec(
            inner=(11.0, 48.0),
            outer=(60.0, 54.0),
            arch=2.0,
            thick_inner=8.5,
            thick_outer=5.0,
            colour=(0.14, 0.17, 0.12),
            lift=1.8,
        ),
        mouth=MouthSpec(
            z=-36.0,
            half_width=36.0,
            lip_upper=4.0,
            lip_lower=4.5,
            lip_colour=(0.24, 0.28, 0.22),
            pivot=(110.0, 15.0),
            jaw_angle=0.32,
            teeth="fangs",
            teeth_colour=(0.92, 0.88, 0.72),
            throat_colour=(0.25, 0.04, 0.05),
            tongue_colour=(0.55, 0.18, 0.22),
        ),
        motion=Motion(
            smile_up=6.0,
            smile_out=4.0,
            smile_back=3.0,
            frown_down=6.0,
            push=5.0,
            brow_lift=8.0,
            knit_down=6.0,
            knit_in=3.0,
            cheek_up=3.0,
            snarl_up=3.5,
        ),
        skin=(0.45, 0.55, 0.42),
        view=(-100.0, 150.0),
    )
