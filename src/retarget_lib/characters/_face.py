"""The generic procedural face: head surface, eyes and lids, brows, mouth, and its drivers.

A character is one :class:`Design` (numbers, a relief function, colours and
extra parts) turned into a mesh by :func:`build`. The pieces, all in the
mocap axes (x to the character's left, y backwards, z up, mm, nose tip at the
origin):

* **Head.** A closed latitude/longitude surface around ``(0, cy, cz)``: an
  ellipsoid flattened at the front, narrowed towards the jaw, plus a forward
  relief (nose, brow ridge, cheeks, lips, chin) given by the design. One
  latitude row lies exactly on the mouth line; between the mouth corners it is
  split into an upper and a lower copy, so the lips can part.
* **Eyes.** Each eyeball is a sphere; each lid is a band of a slightly larger
  concentric sphere, parametrised by the angle of rotation about the x axis
  (the way real lids move). The upper lid runs from its margin over the top of
  the eyeball to behind it, the lower lid from its margin under it, so with the
  skin cutting through them the eye reads as an almond opening.
* **Brows, teeth, mouth interior** are thin sheets laid on or behind the skin.

Deformations are **drivers**: per-vertex displacement fields (jaw rotation,
lip-corner pull, brow lift, lid margin moves...). Each of the 14 blendshapes is
a fixed linear mix of drivers, so every blendshape is an ordinary per-vertex
displacement (a delta), and poses stay linear in the weights.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import pairwise

import numpy as np
from scipy.interpolate import LinearNDInterpolator, RBFInterpolator

from ..markers import BLENDSHAPES, FACE_MARKERS
from ._mesh import (
    gauss,
    grid_faces,
    inverse_cdf_samples,
    orient_faces,
    smoothstep,
    unit_sphere,
    vertex_normals,
)
from ._spec import Design, EyeSpec, Face, HeadSpec

DEG = np.pi / 180.0

# The actor's eye centre (between the eyelid and the cheek markers, behind the lid).
_ACTOR_EYE = (33.0, 36.0)

# Blendshapes as mixes of drivers (suffix _l / _r: the character's left / right).
MIX: dict[str, dict[str, float]] = {
    "angry": {
        "knit": 1.0, "lid_upper_l": 0.9, "lid_upper_r": 0.9, "lid_lower_l": 0.35,
        "lid_lower_r": 0.35, "cheek_l": 0.25, "cheek_r": 0.25, "narrow": 0.3,
        "corner_down": 0.35, "snarl": 1.0, "chin_up": 0.3,
    },
    "frown": {
        "knit": 0.75, "corner_down": 0.75, "chin_up": 0.7, "lid_upper_l": 0.3,
        "lid_upper_r": 0.3,
    },
    "smile": {
        "smile_l": 1.0, "smile_r": 1.0, "cheek_l": 0.8, "cheek_r": 0.8, "lid_lower_l": 0.55,
        "lid_lower_r": 0.55, "jaw": 0.14,
    },
    "surprised": {"brow_l": 1.0, "brow_r": 1.0, "widen": 1.0, "jaw": 0.5, "narrow": 0.2},
    "mouth_open": {"jaw": 1.0},
    "mouth_narrow": {"narrow": 1.0},
    "right_eye_squint": {"lid_lower_r": 1.0, "lid_upper_r": 0.5, "cheek_r": 1.0},
    "left_eye_squint": {"lid_lower_l": 1.0, "lid_upper_l": 0.5, "cheek_l": 1.0},
    "right_eye_closed": {"close_r": 1.0},
    "left_eye_closed": {"close_l": 1.0},
    "right_brow_up": {"brow_r": 1.0, "brow_l": 0.1},
    "left_brow_up": {"brow_l": 1.0, "brow_r": 0.1},
    "mouth_smile": {"smile_l": 1.0, "smile_r": 1.0, "cheek_l": 0.25, "cheek_r": 0.25},
    "mouth_frown": {"corner_down": 1.0, "chin_up": 0.25},
}  # fmt: skip
assert tuple(MIX) == BLENDSHAPES


# --------------------------------------------------------------------- head


def _theta_of(h: HeadSpec, z: float) -> float:
    return float(np.arccos(np.clip((z - h.cz) / h.rz, -1.0, 1.0)))


def _rim_depth(f: Face, pts: np.ndarray) -> float:
    """Depth of the skin just outside the left eye socket (before it is pushed in)."""
    e = f.design.eye
    interp = LinearNDInterpolator(pts[:, [0, 2]], pts[:, 1])
    az = e.socket[1] * e.radius
    ring = np.array([[e.x, e.z + 1.05 * az], [e.x, e.z - 1.05 * e.socket[2] * e.radius]])
    return float(np.mean(interp(ring)))


def _build_head(f: Face) -> None:
    d = f.design
    h, m = d.head, d.mouth
    # Centre depth so that the nose tip lands exactly on the origin.
    theta0 = _theta_of(h, 0.0)
    f.cy = h.ry_front * float(f.base_g(np.array(np.sin(theta0)))) + float(
        d.relief(np.zeros(1), np.zeros(1))[0]
    )

    # Latitude rows: denser over the face, with exact rows at the mouth line and z = 0.
    grid = np.linspace(0.0, np.pi, 4001)
    zg = h.cz + h.rz * np.cos(grid)
    dens = 1.0 + 1.6 * smoothstep(-110.0, -75.0, zg) * smoothstep(125.0, 90.0, zg)
    # gauss takes a scalar x here (it broadcasts against zg).
    dens += 1.0 * gauss(0.0, zg, 0.0, m.z, 1.0, 14.0)  # type: ignore[arg-type]
    fixed = sorted([0.0, _theta_of(h, 0.0), _theta_of(h, m.z), np.pi])
    seg_w = [
        np.trapezoid(dens[(grid >= a) & (grid <= b)], grid[(grid >= a) & (grid <= b)])
        for a, b in pairwise(fixed)
    ]
    total = sum(seg_w)
    thetas = [np.array([0.0])]
    for (a, b), w in zip(pairwise(fixed), seg_w, strict=True):
        n = max(3, round(h.rows * w / total) + 1)
        thetas.append(inverse_cdf_samples(dens, grid, n, lo=a, hi=b)[1:])
    theta = np.concatenate(thetas)[1:-1]  # ring rows only (poles added separately)
    i_mouth = int(np.argmin(np.abs(theta - _theta_of(h, m.z))))

    # Longitude columns, symmetric about the front (phi = 0), denser there.
    pgrid = np.linspace(0.0, np.pi, 2001)
    pd = 1.0 + 2.2 * np.exp(-((pgrid / 0.8) ** 2))
    half = inverse_cdf_samples(pd, pgrid, h.cols // 2 + 1, lo=0.0, hi=np.pi)
    phi = np.concatenate([-half[1:-1][::-1], half])  # from -pi (exclusive) to pi

    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    base, cf = f.head_point(tt, pp)
    n_r, n_c = tt.shape
    pts = base.reshape(-1, 3)
    cf = cf.reshape(-1)
    pts[np.abs(pts[:, 0]) < 1e-9, 0] = 0.0  # exactly on the midline (sin(pi) is not 0)
    front = smoothstep(0.05, 0.5, cf)
    pts[:, 1] -= front * d.relief(pts[:, 0], pts[:, 2])
    f.rim_depth = _rim_depth(f, pts[cf > 0.15])
    pts[:, 1] += front * d.eye.socket_offset(pts[:, 0], pts[:, 2])

    # Split the mouth row between the corners: the lower copy goes to the end.
    row = pts[i_mouth * n_c : (i_mouth + 1) * n_c]
    near = np.argsort(np.abs(np.abs(row[:, 0]) - m.half_width) + 1e3 * (np.cos(phi) < 0))
    corner_x = float(abs(row[near[0], 0]))
    split = np.flatnonzero((np.abs(row[:, 0]) < corner_x - 1e-6) & (np.cos(phi) > 0))
    top = len(pts)
    bottom = top + 1
    lower_copy = bottom + 1 + np.arange(len(split))
    h_pole = f.head_point(np.array(0.0), np.array(0.0))[0]
    b_pole = f.head_point(np.array(np.pi), np.array(0.0))[0]
    verts = np.concatenate([pts, [h_pole, b_pole], row[split]])

    faces = grid_faces(n_r, n_c, wrap=True)
    # Triangles between the mouth row and the row below use the lower copy.
    lookup = np.full(n_c, -1)
    lookup[split] = lower_copy
    below = (faces // n_c).max(axis=1) == i_mouth + 1
    sub = faces[below]
    swap = ((sub // n_c) == i_mouth) & (lookup[sub % n_c] >= 0)
    sub[swap] = lookup[(sub % n_c)[swap]]
    faces[below] = sub
    j = np.arange(n_c)
    cap_top = np.stack([np.full(n_c, top), (j + 1) % n_c, j], axis=1)
    last = (n_r - 1) * n_c
    cap_bot = np.stack([np.full(n_c, bottom), last + j, last + (j + 1) % n_c], axis=1)
    faces = np.concatenate([cap_top, faces, cap_bot])

    side = np.zeros(len(verts))
    side[i_mouth * n_c + split] = 1.0
    side[lower_copy] = -1.0
    f.side = side
    f.seam_corner_x = corner_x
    f.corner_vertex = i_mouth * n_c + int(np.flatnonzero(np.isclose(row[:, 0], corner_x))[0])

    # Depth of the visible front surface at any front-view point.
    vis = np.flatnonzero(cf > 0.15)
    f.skin_depth = LinearNDInterpolator(pts[vis][:, [0, 2]], pts[vis][:, 1])

    colours = d.skin_colour(verts, f)
    f.mesh.add("head", verts, faces, colours)
    f.deform["head"] = "skin"


# --------------------------------------------------------------------- eyes


def _margins(e: EyeSpec, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Upper and lower margin angles (deg) along the eye, and the opening profile 0..1."""
    b = np.clip(beta / e.width, -1.0, 1.0)
    bump = np.clip(1.0 - b**2, 0.0, 1.0) ** 0.6
    centre = e.tilt * b
    overlap = 2.0 * (1.0 - bump)
    return centre + e.upper * bump, centre - e.lower * bump + overlap, bump


# Fixed offsets (deg) of the first lid rows from the margin; the rest spread to the far end.
_NEAR_ROWS = np.array([0.0, 1.2, 2.6])
_FAR_ROWS = 13


def _lid_angles(margin: np.ndarray, end: float, lash: float) -> np.ndarray:
    """Row angles (B, R) from the margin to ``end``; a crisp row pair at the lash edge."""
    sign = np.sign(end)
    near = np.concatenate([_NEAR_ROWS[_NEAR_ROWS < lash - 0.4], [lash - 0.2, lash + 0.2]])
    t = np.linspace(0.0, 1.0, _FAR_ROWS + 1)[1:] ** 1.5
    start = margin[:, None] + sign * near[-1]
    far = start + t[None, :] * (end - start)
    return np.concatenate([margin[:, None] + sign * near[None, :], far], axis=1)


def _sphere_band(centre: np.ndarray, r: float, beta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Points of a sphere at (beta across, psi about the x axis), both in degrees, (B, R, 3)."""
    b = beta[:, None] * DEG
    p = psi * DEG
    return centre + r * np.stack(
        [np.sin(b) * np.ones_like(p), -np.cos(b) * np.cos(p), np.cos(b) * np.sin(p)], axis=-1
    )


def _lid_positions(
    f: Face, which: str, upper: np.ndarray, lower: np.ndarray, swell: float = 0.0
) -> np.ndarray:
    """Vertices (B*R, 3) of the left upper or lower lid for the given margins (deg).

    ``swell`` thickens the lid near its margin (a fraction of its radius), as
    a closed lid bulges over the cornea; it keeps the straight paths of the
    vertices between poses clear of the eyeball.
    """
    e = f.design.eye
    beta = f.lid_rows["beta"]
    if which == "upper":
        angles = _lid_angles(upper, 200.0, e.lash)
        r = e.radius * e.lid_upper_gap
    else:
        angles = _lid_angles(lower, -200.0, 1.6)
        r = e.radius * e.lid_lower_gap
    frac = np.linspace(0.0, 1.0, angles.shape[1])
    radius = r * (1.0 + swell * (1.0 - frac) ** 1.5)
    assert f.eye_centre is not None  # set by _build_eyes
    pts = _sphere_band(np.zeros(3), 1.0, beta, angles) * radius[None, :, None] + f.eye_centre
    # Row-major by lid row so grid rows run away from the margin.
    return pts.transpose(1, 0, 2).reshape(-1, 3)


def _eyeball(e: EyeSpec, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sphere with its pole at the front: pupil, iris and white as crisp rings."""
    rings = [0.6 * e.pupil, e.pupil - 0.3, e.pupil + 0.3]
    rings += list(np.linspace(e.pupil + 2.0, e.iris - 2.0, 4))
    rings += [e.iris - 0.6, e.iris + 0.4]
    rings += list(np.linspace(e.iris + 6.0, 176.0, 12))
    alpha = np.array(sorted(rings)) * DEG
    unit, faces = unit_sphere(0, 40, theta=alpha)
    # poles on -y (the front) and +y: (x, y, z) -> (x, -z, y), a rotation, so faces stay outward
    verts = unit[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0]) * e.radius + centre

    # Colours from the angle to the front and, for a slit, the shape of the pupil.
    v = (verts - centre) / e.radius
    ang = np.degrees(np.arccos(np.clip(-v[:, 1], -1.0, 1.0)))
    col = np.tile(np.array(e.sclera), (len(verts), 1))
    col *= (0.82 + 0.18 * smoothstep(80.0, 20.0, ang))[:, None]  # shaded towards the back
    iris = np.array(e.iris_colour)
    rim = smoothstep(e.iris - 9.0, e.iris, ang)
    ring_col = (
        iris[None, :]
        * (1.0 - 0.45 * rim[:, None])
        * (1.0 + 0.25 * smoothstep(e.iris * 0.7, e.pupil, ang)[:, None])
    )
    in_iris = ang <= e.iris
    col[in_iris] = ring_col[in_iris]
    if e.slit:
        sx = v[:, 0] / np.sin(e.pupil * 0.35 * DEG)
        sz = v[:, 2] / np.sin(e.iris * 0.85 * DEG)
        in_pupil = (sx**2 + sz**2 <= 1.0) & (v[:, 1] < 0)
    else:
        in_pupil = ang <= e.pupil
    col[in_pupil] = (0.03, 0.03, 0.04)
    if e.highlight:
        hl = np.array([-0.35, -0.85, 0.42])
        hl /= np.linalg.norm(hl)
        big = np.degrees(np.arccos(np.clip(v @ hl, -1, 1))) < e.pupil * 0.55
        hl2 = np.array([0.3, -0.9, -0.3])
        hl2 /= np.linalg.norm(hl2)
        small = np.degrees(np.arccos(np.clip(v @ hl2, -1, 1))) < e.pupil * 0.3
        col[big | small] = (1.0, 1.0, 1.0)
    return verts, faces, col


def _build_eyes(f: Face) -> None:
    d = f.design
    e = d.eye
    ex, ez = e.x, e.z
    centre = np.array([ex, f.rim_depth - e.protrude + e.radius * e.lid_upper_gap, ez])
    f.eye_centre = centre
    beta = np.concatenate([[-90.0], np.linspace(-(e.width + 14.0), e.width + 14.0, 25), [90.0]])
    f.lid_rows["beta"] = beta
    up0, low0, _ = _margins(e, beta)
    f.lid_rows["upper0"], f.lid_rows["lower0"] = up0, low0

    ball_v, ball_f, ball_c = _eyeball(e, centre)
    in_eye = np.abs(beta) <= e.width + 2.0
    for which in ("upper", "lower"):
        v = _lid_positions(f, which, up0, low0)
        n_rows = v.shape[0] // len(beta)
        faces = orient_faces(v, grid_faces(n_rows, len(beta)), v - centre)
        margin, end, line = (up0, 200.0, e.lash) if which == "upper" else (low0, -200.0, 1.6)
        # Angle of every vertex from its margin (row-major like the vertices).
        dist = np.abs(_lid_angles(margin, end, line) - margin[:, None]).T.reshape(-1)
        dark = (dist < line) & np.tile(in_eye, n_rows)
        if which == "upper":
            col = np.tile(
                np.array(e.lid_colour if e.lid_colour is not None else d.skin), (len(v), 1)
            )
            col[dark] = e.lash_colour
        else:
            col = np.tile(np.array(d.skin) * 0.97, (len(v), 1))
            col[dark] = np.array(d.skin) * 0.72
        f.mesh.add_pair(f"lid_{which}_l", f"lid_{which}_r", v, faces, col)
        if which == "upper":
            # The eyelid marker: on the upper lid a little above the lash line, mid-eye.
            mid = len(beta) // 2
            target = _sphere_band(
                centre,
                e.radius * e.lid_upper_gap,
                beta[mid : mid + 1],
                np.array([up0[mid] + e.lash + 5.0]),
            )[0, 0]
            start = f.mesh.ranges["lid_upper_l"][0][0]
            f.lid_marker = start + int(np.argmin(np.linalg.norm(v - target, axis=1)))
    f.mesh.add_pair("eyeball", "eyeball", ball_v, ball_f, ball_c)
    f.deform["eyeball"] = "static"


# ------------------------------------------------------------ brows, mouth


def _build_brows(f: Face) -> None:
    b = f.design.brow
    n_along, n_across = 24, 5
    t = np.linspace(0.0, 1.0, n_along)
    x0, z0 = b.inner
    x1, z1 = b.outer
    cx = x0 + (x1 - x0) * t
    cz = z0 + (z1 - z0) * t + b.arch * np.sin(np.pi * t**0.8)
    tx, tz = np.gradient(cx), np.gradient(cz)
    nrm = np.hypot(tx, tz)
    nx, nz = -tz / nrm, tx / nrm  # upward normal of the curve in the front view
    thick = b.thick_inner + (b.thick_outer - b.thick_inner) * t**1.2
    thick *= 1.0 - 0.55 * smoothstep(0.75, 1.0, t)  # tapered tail
    v = np.linspace(0.5, -0.5, n_across)  # top row first
    px = cx[None, :] + v[:, None] * thick[None, :] * nx[None, :]
    pz = cz[None, :] + v[:, None] * thick[None, :] * nz[None, :]
    bulge = b.lift * (0.45 + 0.55 * (1.0 - (2.0 * v) ** 2))
    assert f.skin_depth is not None  # set by _build_head
    py = f.skin_depth(px.reshape(-1), pz.reshape(-1)).reshape(px.shape) - bulge[:, None]
    verts = np.stack([px, py, pz], axis=-1).reshape(-1, 3)
    faces = grid_faces(n_across, n_along)
    faces = orient_faces(verts, faces, np.tile([0.0, -1.0, 0.0], (len(verts), 1)))
    col = np.tile(np.array(b.colour), (len(verts), 1))
    shade = 0.85 + 0.15 * (1.0 - np.abs(np.repeat(v, n_along)) * 2.0)
    col *= shade[:, None]
    f.mesh.add_pair("brow", "brow", verts, faces, col)
    f.deform["brow"] = "skin"


def _sheet(
    f: Face, xs: np.ndarray, zs: np.ndarray, depth: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """A front-facing sheet over the grid ``zs`` (rows, top first) x ``xs`` (columns)."""
    zz, xx = np.meshgrid(zs, xs, indexing="ij")
    yy = depth(xx, zz)
    verts = np.stack([xx, yy, zz], axis=-1).reshape(-1, 3)
    faces = grid_faces(len(zs), len(xs))
    faces = orient_faces(verts, faces, np.tile([0.0, -1.0, 0.0], (len(verts), 1)))
    return verts, faces


def _build_mouth(f: Face) -> None:
    m = f.design.mouth
    xc = f.seam_corner_x
    mz = m.z
    skin = f.skin_depth
    assert skin is not None  # set by _build_head

    def inner(back: float, curve: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """Behind the skin at the same front-view point (the deepest of the lip rows)."""

        def depth(x: np.ndarray, z: np.ndarray) -> np.ndarray:
            rows = [skin(x, np.full_like(x, mz + dz)) for dz in (-8.0, -4.0, 0.0, 4.0, 8.0)]
            return np.nanmax(np.stack(rows), axis=0) + back + curve * (x / xc) ** 2

        return depth

    # Interior: follows the skin some way behind it, wider than the mouth.
    xs = np.linspace(-(xc + 6.0), xc + 6.0, 23)
    zs = np.concatenate(
        [
            np.linspace(mz + 12.0, mz + 3.0, 4),
            np.linspace(mz + 1.5, mz - 6, 7),
            np.linspace(mz - 8.0, mz - 22.0, 4),
        ]
    )

    def interior_depth(x: np.ndarray, z: np.ndarray) -> np.ndarray:
        d = skin(x, z)
        d = np.where(np.isfinite(d), d, np.nanmax(skin(xs, np.full_like(xs, mz))))
        return d + 11.0 + 4.0 * (x / (xc + 6.0)) ** 2

    v, fc = _sheet(f, xs, zs, interior_depth)
    # Keep the sheet well inside the face where the jaw narrows towards the chin.
    h = f.design.head
    s_z = np.sqrt(np.clip(1.0 - ((v[:, 2] - h.cz) / h.rz) ** 2, 0.0, 1.0))
    half: np.ndarray | float = np.minimum(xc + 6.0, 0.72 * h.rx * f.width_scale(v[:, 2]) * s_z)
    v[:, 0] = v[:, 0] / (xc + 6.0) * half
    v[:, 1] = interior_depth(v[:, 0], v[:, 2])
    tongue = smoothstep(mz - 2.0, mz - 12.0, v[:, 2])[:, None]
    col = np.array(m.throat_colour) * (1.0 - tongue) + np.array(m.tongue_colour) * tongue
    f.mesh.add("mouth_inside", v, fc, col)
    f.deform["mouth_inside"] = "inside"
    if m.teeth == "none":
        return

    # Teeth: arcs just behind the lips; the upper row is fixed, the lower rides the jaw.
    half = 0.72 * xc
    xs = np.linspace(-half, half, 25)
    up_depth = inner(4.5, 3.5)
    zs_up = np.linspace(mz + 7.0, mz - 2.8, 5)
    v, fc = _sheet(f, xs, zs_up, up_depth)
    if m.teeth == "fangs":
        # Pointed teeth and two long canines.
        period = 2 * half / 7
        saw = 1.0 - 2.0 * np.abs(((v[:, 0] + half) / period) % 1.0 - 0.5)
        fang = np.exp(-(((np.abs(v[:, 0]) - 0.78 * half) / 2.2) ** 2))
        bottom = v[:, 2] < mz
        v[bottom, 2] -= 1.6 * saw[bottom] + 3.2 * fang[bottom]
    col = np.tile(np.array(m.teeth_colour), (len(v), 1))
    col *= (0.8 + 0.2 * smoothstep(mz + 6.0, mz + 1.0, v[:, 2]))[:, None]
    f.mesh.add("teeth_upper", v, fc, col)
    low_depth = inner(6.5, 3.5)
    zs_low = np.linspace(mz - 1.8, mz - 7.5, 5)
    v, fc = _sheet(f, xs * 0.92, zs_low, low_depth)
    if m.teeth == "fangs":
        period = 2 * half / 7
        saw = 1.0 - 2.0 * np.abs(((v[:, 0] + half) / period) % 1.0 - 0.5)
        top = v[:, 2] > mz - 5.0
        v[top, 2] += 1.8 * saw[top] - 1.8
    col = np.tile(np.array(m.teeth_colour), (len(v), 1)) * 0.92
    f.mesh.add("teeth_lower", v, fc, col)
    f.deform.update({"teeth_upper": "teeth_upper", "teeth_lower": "teeth_lower"})


# -------------------------------------------------------------- drivers


def _jaw_weight(f: Face, p: np.ndarray, side: np.ndarray, smooth: bool) -> np.ndarray:
    """How much each point follows the jaw (0 = skull, 1 = jaw)."""
    m = f.design.mouth
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    xc = f.seam_corner_x
    if smooth:
        w = smoothstep(m.z + 2.5, m.z - 5.0, z)
    else:
        q = np.sqrt(np.clip(1.0 - (x / xc) ** 2, 0.0, 1.0)) ** 0.5
        w_top = 0.5 * (1.0 - q)
        w_bot = 0.5 * (1.0 + q)
        reach = 4.0 + 0.6 * np.clip(np.abs(x) - 0.6 * xc, 0.0, None)
        above = (z > m.z + 1e-6) | (side > 0)
        below = (z < m.z - 1e-6) | (side < 0)
        w = np.where(above, w_top * np.exp(-(((z - m.z) / reach) ** 2)), 0.5)
        w = np.where(below, 1.0 - (1.0 - w_bot) * np.exp(-(((m.z - z) / reach) ** 2)), w)
    y_p = m.pivot[0]
    w = w * smoothstep(y_p + 5.0, y_p - 25.0, y)
    return np.where(w < 1e-3, 0.0, w)  # keep the far face exactly still


def _jaw_field(f: Face, p: np.ndarray, w: np.ndarray) -> np.ndarray:
    m = f.design.mouth
    y_p, z_p = m.pivot
    ry, rz = p[:, 1] - y_p, p[:, 2] - z_p
    a = m.jaw_angle
    ny = ry * np.cos(a) - rz * np.sin(a)
    nz = ry * np.sin(a) + rz * np.cos(a)
    out = np.zeros_like(p)
    out[:, 1] = (ny - ry - f.design.motion.jaw_slide) * w
    out[:, 2] = (nz - rz) * w
    return out


def _skin_drivers(f: Face, p: np.ndarray, side: np.ndarray) -> dict[str, np.ndarray]:
    """Displacement fields of the skin-like parts at neutral points ``p``."""
    d = f.design
    mo, m, e, b = d.motion, d.mouth, d.eye, d.brow
    x, z = p[:, 0], p[:, 2]
    ax = np.abs(x)
    xc = f.seam_corner_x
    out: dict[str, np.ndarray] = {}

    # Only the face moves: the fields fade out towards the back of the head.
    h = d.head
    face = smoothstep(f.cy - 0.1 * h.ry_front, f.cy - 0.45 * h.ry_front, p[:, 1])

    def vec(dx: np.ndarray | float, dy: np.ndarray | float, dz: np.ndarray | float) -> np.ndarray:
        return np.stack(np.broadcast_arrays(dx, dy, dz), axis=-1).astype(float) * face[:, None]

    # Lip corners (smile / frown): a bump around each corner, longer towards the middle.
    def corner(xs: np.ndarray) -> np.ndarray:
        sx = np.where(xs < xc, 0.6 * xc, 13.0)
        return np.exp(-(((xs - xc) / sx) ** 2) - ((z - m.z) / 11.0) ** 2)

    for name, sgn in (("l", 1.0), ("r", -1.0)):
        c = corner(sgn * x)
        out[f"smile_{name}"] = vec(sgn * mo.smile_out * c, mo.smile_back * c, mo.smile_up * c)
    cb = corner(ax)
    out["corner_down"] = vec(0.25 * np.tanh(x / 3.0) * mo.frown_down * cb, 0.0, -mo.frown_down * cb)
    lip = np.exp(-((x / (1.7 * xc)) ** 4) - ((z - m.z) / 16.0) ** 2)
    out["narrow"] = vec(
        -mo.narrow * x * lip, -mo.push * lip * np.exp(-((x / (1.3 * xc)) ** 2)), 0.0
    )
    above = np.where(side > 0, 1.0, smoothstep(m.z - 0.5, m.z + 0.5, z) * (side == 0))
    sn = gauss(ax, z, 0.0, 0.55 * m.z, 1.1 * xc, 12.0) * above
    out["snarl"] = vec(0.0, -0.3 * mo.snarl_up * sn, mo.snarl_up * sn)
    ch = gauss(ax, z, 0.0, m.z - 0.8 * m.lip_lower - 14.0, 1.0 * xc, 12.0)
    ch *= smoothstep(m.z - 3.0, m.z - 9.0, z) * (side >= 0)
    out["chin_up"] = vec(0.0, -0.4 * mo.chin_up * ch, mo.chin_up * ch)

    # Cheeks (squint, smile): under each eye, up and forward.
    for name, sgn in (("l", 1.0), ("r", -1.0)):
        g = gauss(
            sgn * x, z, e.x + 0.3 * e.radius, e.z - 1.3 * e.radius, 1.5 * e.radius, 0.9 * e.radius
        )
        out[f"cheek_{name}"] = vec(0.0, -0.55 * mo.cheek_up * g, mo.cheek_up * g)

    # Brows: each lifts its half of the forehead; the knit pulls the inner ends down and in.
    x0, z0 = b.inner
    x1, z1 = b.outer
    bx, bz = 0.5 * (x0 + x1), max(z0, z1) + 0.5 * b.arch
    length = abs(x1 - x0)
    vert = smoothstep(e.z, bz - 3.0, z) * (1.0 - 0.75 * smoothstep(bz + 4.0, bz + 60.0, z))
    for name, sgn in (("l", 1.0), ("r", -1.0)):
        g = np.exp(-(((sgn * x - bx) / (0.75 * length)) ** 2)) * vert
        out[f"brow_{name}"] = vec(0.0, 0.12 * mo.brow_lift * g, mo.brow_lift * g)
    k_in = gauss(ax, z, x0, z0, 0.55 * length, 12.0)
    k_out = gauss(ax, z, x1, z1 + 3.0, 0.35 * length, 12.0)
    out["knit"] = vec(
        -mo.knit_in * np.tanh(x / 6.0) * k_in,
        -1.5 * k_in,
        -mo.knit_down * k_in + 0.35 * mo.knit_down * k_out,
    )
    return out


def _lid_drivers(f: Face) -> dict[str, dict[str, np.ndarray]]:
    """Per lid driver, the displacement of the left upper and lower lids' vertices.

    Each driver moves the lid margins to a target state; the rows between a
    margin and the far end of the lid follow in proportion.
    """
    e = f.design.eye
    up0, low0 = f.lid_rows["upper0"], f.lid_rows["lower0"]
    _, _, bump = _margins(e, f.lid_rows["beta"])
    centre = e.tilt * np.clip(f.lid_rows["beta"] / e.width, -1, 1)
    states = {  # (upper margin, lower margin, swell of the upper lid)
        "close": (low0 - 4.0 * bump, low0, 0.1),
        "lid_upper": (centre + 0.75 * (up0 - centre), low0, 0.02),
        "lid_lower": (up0, centre + 0.5 * (low0 - centre) + 2.0 * (1 - bump), 0.0),
        "widen": (centre + 1.3 * (up0 - centre), centre + 1.08 * (low0 - centre), 0.07),
    }
    base = {w: _lid_positions(f, w, up0, low0) for w in ("upper", "lower")}
    out = {}
    for name, (up, low, swell) in states.items():
        out[name] = {
            "upper": _lid_positions(f, "upper", up, low, swell) - base["upper"],
            "lower": _lid_positions(f, "lower", up, low) - base["lower"],
        }
    return out


def _build_drivers(f: Face) -> None:
    verts, _, _ = f.mesh.arrays()
    n = len(verts)
    names = sorted({k for mix in MIX.values() for k in mix})
    drv = {k: np.zeros((n, 3)) for k in names}
    side_all = np.zeros(n)
    head = f.mesh.part("head")
    side_all[head] = f.side
    for part, how in f.deform.items():
        idx = f.mesh.part(part)
        if how == "static" or len(idx) == 0:
            continue
        p = verts[idx]
        if how in ("skin", "inside"):
            w = _jaw_weight(f, p, side_all[idx], smooth=how == "inside")
            drv["jaw"][idx] = _jaw_field(f, p, w)
            for k, v in _skin_drivers(f, p, side_all[idx]).items():
                drv[k][idx] = v
        elif how in ("teeth_upper", "teeth_lower"):
            # Teeth follow the lips sideways (so they stay hidden behind them) and the jaw.
            w = np.full(len(p), 1.0 if how == "teeth_lower" else 0.0)
            drv["jaw"][idx] = _jaw_field(f, p, w)
            for k, v in _skin_drivers(f, p, side_all[idx]).items():
                if k.startswith(("smile", "corner", "narrow")):
                    drv[k][idx] = v
    lids = _lid_drivers(f)
    for name, per in lids.items():
        for which in ("upper", "lower"):
            left = f.mesh.part(f"lid_{which}_l")
            right = f.mesh.part(f"lid_{which}_r")
            dl = per[which]
            dr = dl * np.array([-1.0, 1.0, 1.0])
            if name == "widen":
                drv["widen"][left] = dl
                drv["widen"][right] = dr
            else:
                drv[f"{name}_l"][left] = dl
                drv[f"{name}_r"][right] = dr
    f.drivers = drv


def blendshape_deltas(f: Face) -> np.ndarray:
    """(14, V, 3) per-vertex deltas: each blendshape's mix of drivers."""
    n = len(next(iter(f.drivers.values())))
    out = np.zeros((len(BLENDSHAPES), n, 3))
    for i, name in enumerate(BLENDSHAPES):
        for drv, c in MIX[name].items():
            out[i] += c * f.drivers[drv]
    return out


# -------------------------------------------------------------- markers


def mirror_map(f: Face) -> np.ndarray:
    """For each vertex, the index of its mirror image across x = 0 (seam copies kept apart)."""
    tags = np.zeros(f.mesh.count)
    tags[f.mesh.part("head")] = f.side
    return f.mesh.mirror_map(tags)


def marker_vertices(
    f: Face, actor: np.ndarray, verts: np.ndarray, mirror: np.ndarray
) -> np.ndarray:
    """The 53 face markers' vertices: a front-view warp of the actor's layout onto the face."""
    d = f.design
    anchors = d.anchors(f)
    src, dst = [], []
    names = list(FACE_MARKERS)
    for name, (cx, cz) in anchors.items():
        if name == "EYE":
            sx, sz = _ACTOR_EYE
        else:
            sx, sz = actor[names.index(name), [0, 2]]
        src.append((sx, sz))
        dst.append((cx, cz))
        if abs(sx) > 1e-9:
            src.append((-sx, sz))
            dst.append((-cx, cz))
    warp = RBFInterpolator(np.array(src), np.array(dst), kernel="thin_plate_spline")

    head = f.mesh.part("head")
    hv = verts[head]
    side = f.side
    assert side is not None and f.eye_centre is not None  # set by _build_head, _build_eyes
    # Only skin the camera sees: in front of the head centre and not behind an eye.
    e = d.eye
    faces = np.concatenate(f.mesh.faces)
    normals = vertex_normals(verts, faces)[head]
    ok = (hv[:, 1] < f.cy - 0.3 * d.head.ry_front) & (normals[:, 1] < -0.3)
    for sgn in (1.0, -1.0):
        c = f.eye_centre * np.array([sgn, 1.0, 1.0])
        r = e.radius * e.lid_upper_gap
        inside = (hv[:, 0] - c[0]) ** 2 + (hv[:, 2] - c[2]) ** 2 < r**2
        ok &= ~(inside & (hv[:, 1] > c[1] - 0.5 * r))
    upper_ok = (hv[:, 2] > d.mouth.z + 1e-6) | (side > 0)
    lower_ok = (hv[:, 2] < d.mouth.z - 1e-6) | (side < 0)

    out = np.full(len(names), -1)
    for i, name in enumerate(names):
        if name.startswith("R") or name in ("Mou1", "Mou2", "Mou8", "CH1", "FH1"):
            continue  # right side: mirrored below
        if name == "LLID":
            out[i] = f.lid_marker
            continue
        if name == "Mou5":
            out[i] = f.corner_vertex  # the left mouth corner, shared by both lips
            continue
        tx, tz = warp(actor[i, [0, 2]][None, :])[0]
        cand = ok.copy()
        if name in ("Mou3", "Mou4"):
            cand &= upper_ok & (np.abs(hv[:, 0]) < f.seam_corner_x)
        if name in ("Mou6", "Mou7"):
            cand &= lower_ok & (np.abs(hv[:, 0]) < f.seam_corner_x)
        if abs(actor[i, 0]) < 1e-9:
            cand &= np.abs(hv[:, 0]) < 1e-9
        else:
            cand &= hv[:, 0] > 1e-9
        idx = np.flatnonzero(cand)
        best = idx[np.argmin((hv[idx, 0] - tx) ** 2 + (hv[idx, 2] - tz) ** 2)]
        out[i] = head[best]
    pairs = {"Mou1": "Mou5", "Mou2": "Mou4", "Mou8": "Mou6", "CH1": "CH3", "FH1": "FH3"}
    for i, name in enumerate(names):
        if out[i] >= 0:
            continue
        partner = pairs.get(name, "L" + name[1:])
        out[i] = mirror[out[names.index(partner)]]
    return out


# ---------------------------------------------------------------- build


def build(design: Design) -> Face:
    """Run every step for one design."""
    f = Face(design=design)
    _build_head(f)
    _build_eyes(f)
    _build_brows(f)
    _build_mouth(f)
    design.extras(f)
    _build_drivers(f)
    return f
