"""Small mesh helpers for the procedural characters: grids, tubes, mirroring, normals."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


def smoothstep(edge0: float, edge1: float, x: np.ndarray | float) -> np.ndarray:
    """0 below ``edge0``, 1 above ``edge1``, a cubic ease in between (edges may be reversed)."""
    t = np.clip((np.asarray(x, dtype=float) - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def gauss(x: np.ndarray, z: np.ndarray, cx: float, cz: float, rx: float, rz: float) -> np.ndarray:
    """An axis-aligned Gaussian bump of height 1 at ``(cx, cz)`` with radii ``rx``, ``rz``."""
    return np.exp(-(((x - cx) / rx) ** 2) - ((z - cz) / rz) ** 2)


def grid_faces(n_rows: int, n_cols: int, *, wrap: bool = False) -> np.ndarray:
    """Triangles of a row-major grid of vertices; ``wrap`` joins the last column to the first.

    With rows running down and columns running to the viewer's right, the
    triangles wind counter-clockwise as seen from the side the grid faces.
    """
    cols = n_cols if wrap else n_cols - 1
    i, j = np.meshgrid(np.arange(n_rows - 1), np.arange(cols), indexing="ij")
    a = i * n_cols + j
    b = i * n_cols + (j + 1) % n_cols
    c = (i + 1) * n_cols + (j + 1) % n_cols
    d = (i + 1) * n_cols + j
    tris = np.stack([np.stack([a, d, c], -1), np.stack([a, c, b], -1)], axis=-2)
    return tris.reshape(-1, 3)


def inverse_cdf_samples(
    density: np.ndarray, grid: np.ndarray, n: int, *, lo: float, hi: float
) -> np.ndarray:
    """``n`` samples from ``lo`` to ``hi`` (both included) spaced inversely to ``density``."""
    keep = (grid >= lo) & (grid <= hi)
    g, d = grid[keep], density[keep]
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(g))])
    out = np.interp(np.linspace(0.0, cdf[-1], n), cdf, g)
    out[0], out[-1] = lo, hi
    return out


def tube(
    centre: np.ndarray, radius: np.ndarray, n_ring: int, *, flatten: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """A swept circle along a polyline, closed at the far end with a point.

    ``centre`` is (N, 3), ``radius`` (N,); the last radius may be 0 (a tip).
    ``flatten`` squashes the ring along the second frame axis (1 = round).
    """
    centre = np.asarray(centre, dtype=float)
    tangent = np.gradient(centre, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    # A rotation-minimising frame (double reflection, Wang et al. 2008).
    ref = np.array([0.0, 0.0, 1.0]) if abs(tangent[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(tangent[0], ref)
    u /= np.linalg.norm(u)
    us = [u]
    for k in range(len(centre) - 1):
        v1 = centre[k + 1] - centre[k]
        c1 = v1 @ v1
        r_l = us[-1] - (2.0 / c1) * (v1 @ us[-1]) * v1
        t_l = tangent[k] - (2.0 / c1) * (v1 @ tangent[k]) * v1
        v2 = tangent[k + 1] - t_l
        c2 = v2 @ v2
        u_next = r_l - (2.0 / c2) * (v2 @ r_l) * v2 if c2 > 1e-12 else r_l
        us.append(u_next / np.linalg.norm(u_next))
    u = np.array(us)
    w = np.cross(tangent, u)
    ang = np.linspace(0.0, 2.0 * np.pi, n_ring, endpoint=False)
    ring = (
        np.cos(ang)[None, :, None] * u[:, None] + flatten * np.sin(ang)[None, :, None] * w[:, None]
    )
    verts = centre[:, None, :] + radius[:, None, None] * ring
    verts = verts.reshape(-1, 3)
    faces = grid_faces(len(centre), n_ring, wrap=True)[:, ::-1]
    return verts, faces


def mirror_x(verts: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mirror image across the plane x = 0, with the winding flipped to stay outward."""
    out = np.array(verts, dtype=float)
    out[:, 0] *= -1.0
    return out, faces[:, ::-1].copy()


def normals_operator(faces: np.ndarray, n_vertices: int) -> sp.csr_matrix:
    """Sparse (V, F) sum of each vertex's faces; used with area-weighted face normals."""
    rows = faces.reshape(-1)
    cols = np.repeat(np.arange(len(faces)), 3)
    data = np.ones(len(rows))
    return sp.csr_matrix((data, (rows, cols)), shape=(n_vertices, len(faces)))


def vertex_normals(
    verts: np.ndarray, faces: np.ndarray, operator: sp.csr_matrix | None = None
) -> np.ndarray:
    """Unit, area-weighted smooth vertex normals (V, 3)."""
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    op = operator if operator is not None else normals_operator(faces, len(verts))
    n = op @ fn
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.maximum(length, 1e-12)


@dataclass
class Assembly:
    """Parts added one by one, concatenated into one mesh with per-part vertex ranges."""

    verts: list[np.ndarray] = field(default_factory=list)
    faces: list[np.ndarray] = field(default_factory=list)
    colours: list[np.ndarray] = field(default_factory=list)
    ranges: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    pairs: list[tuple[int, int, int]] = field(default_factory=list)  # (left start, right start, n)
    count: int = 0

    def add(self, part: str, verts: np.ndarray, faces: np.ndarray, colours: np.ndarray) -> int:
        """Append a part; returns the index of its first vertex."""
        verts = np.asarray(verts, dtype=float)
        colours = np.asarray(colours, dtype=float)
        if colours.ndim == 1:
            colours = np.broadcast_to(colours, (len(verts), colours.shape[0]))
        start = self.count
        self.verts.append(verts)
        self.faces.append(np.asarray(faces, dtype=np.int64) + start)
        self.colours.append(colours[:, :3])
        self.ranges.setdefault(part, []).append((start, start + len(verts)))
        self.count += len(verts)
        return start

    def add_pair(
        self, left: str, right: str, verts: np.ndarray, faces: np.ndarray, colours: np.ndarray
    ) -> None:
        """Add a part on the left (x > 0) and its mirror image on the right, remembering the pairing."""
        a = self.add(left, verts, faces, colours)
        mv, mf = mirror_x(verts, faces)
        b = self.add(right, mv, mf, colours)
        self.pairs.append((a, b, len(verts)))

    def mirror_map(self, tags: np.ndarray | None = None) -> np.ndarray:
        """Each vertex's mirror image across x = 0: paired parts by construction, the rest
        (parts symmetric in themselves) by nearest neighbour among vertices with the same tag."""
        verts = np.concatenate(self.verts)
        out = np.full(len(verts), -1)
        for a, b, n in self.pairs:
            out[a : a + n] = np.arange(b, b + n)
            out[b : b + n] = np.arange(a, a + n)
        rest = np.flatnonzero(out < 0)
        tag = np.zeros(len(verts)) if tags is None else np.asarray(tags, dtype=float)
        for name, spans in self.ranges.items():
            idx = np.concatenate([np.arange(p, q) for p, q in spans])
            idx = idx[np.isin(idx, rest)]
            if len(idx) == 0:
                continue
            pts = np.c_[verts[idx], 1e3 * tag[idx]]
            dist, near = cKDTree(pts).query(pts * [-1.0, 1.0, 1.0, 1.0])
            if dist.max() > 1e-6:
                raise AssertionError(f"part {name!r} is not symmetric (off by {dist.max():.2g} mm)")
            out[idx] = idx[near]
        return out

    def part(self, name: str) -> np.ndarray:
        """Vertex indices of every piece added under ``name``."""
        spans = self.ranges.get(name, [])
        if not spans:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([np.arange(a, b) for a, b in spans])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All vertices (V, 3), faces (F, 3) and RGB colours (V, 3) in 0..1."""
        return (
            np.concatenate(self.verts),
            np.concatenate(self.faces),
            np.concatenate(self.colours),
        )


def unit_sphere(
    n_lat: int, n_lon: int, theta: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """A latitude/longitude unit sphere with poles on +z and -z, faces wound outwards.

    ``theta`` gives the polar angles of the rings (strictly between 0 and pi)
    instead of ``n_lat`` evenly spaced bands. Vertices are the +z pole, the
    rings (ring by ring, ``n_lon`` each), then the -z pole.
    """
    if theta is None:
        theta = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * np.pi, n_lon, endpoint=False)
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    verts = np.concatenate([[[0.0, 0.0, 1.0]], ring.reshape(-1, 3), [[0.0, 0.0, -1.0]]])
    n_r = len(theta)
    faces = grid_faces(n_r, n_lon, wrap=True) + 1
    j = np.arange(n_lon)
    top = np.stack([np.zeros(n_lon, int), 1 + j, 1 + (j + 1) % n_lon], axis=1)
    last = 1 + (n_r - 1) * n_lon
    bottom = np.stack([np.full(n_lon, len(verts) - 1), last + (j + 1) % n_lon, last + j], axis=1)
    faces = np.concatenate([top, faces, bottom])
    return verts, orient_faces(verts, faces, verts)


def orient_faces(verts: np.ndarray, faces: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Flip the winding if most faces point against ``outward`` (per-vertex reference)."""
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ref = outward[faces].mean(axis=1)
    return faces if np.sum(np.einsum("ij,ij->i", fn, ref)) >= 0 else faces[:, ::-1].copy()


def frame_from(axis: np.ndarray, up: np.ndarray) -> np.ndarray:
    """A 3x3 rotation whose columns are (axis, side, normal), axis first, normal near ``up``."""
    a = np.asarray(axis, dtype=float)
    a /= np.linalg.norm(a)
    side = np.cross(up, a)
    side /= np.linalg.norm(side)
    normal = np.cross(a, side)
    return np.stack([a, side, normal], axis=1)
