"""Aligning one face with another: how a capture is turned, moved and sized against a character.

A capture can stand in any frame: a studio's world frame with another axis up, the
actor facing 30 degrees off an axis, a metre from the origin. A character's
blendshape displacements are directions in the character's own frame, so
before they can model the capture they must be turned into the capture's
frame (or the capture into the character's). :func:`fit` finds the turn, the
shift and the size between two faces from their markers:

* the **rotation** is the least-squares one (Kabsch; the singular value
  decomposition of the markers' cross-covariance about their centroids);
* the **scale** is the ratio of the faces' sizes
  (:func:`face_size`), the same that sizes a character's
  displacements to an actor's face;
* the **translation** takes one centroid onto the other.

Two different faces do not fit exactly: the fit leaves a residual (the
root-mean-square distance between the fitted markers and their targets),
and it turns one face by whatever best matches the shapes. The book's
scanned actor and the generic head stand in the same model frame, yet the
fit turns one onto the other by several degrees about the ear-to-ear axis,
because the two faces' profiles differ (the characters chapter shows it).
What the fit guarantees is that it turns *with* the capture: turning or
moving a take turns its fit by the same amount, so the weights solved with
it do not depend on where a room's axes point.

A fit that needs a mirror (its best orthogonal map has determinant -1) means
left and right are swapped: a flipped axis in the file or a mapping that
exchanges the sides. :func:`fit` refuses it with :class:`MirrorError`, which
names the swapped markers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .markers import FACE_MARKERS, mirror_index

_MIN_MARKERS = 6
"""Fewest markers known in both faces for a fit (three fix a rotation; a few more a face)."""
_SHOWN_DEG = 0.05
"""Turns about an axis smaller than this are left out of :meth:`Alignment.describe`."""


class MirrorError(ValueError):
    """Two faces that fit only as mirror images: left and right swapped (exit status 2 in ``retarget``)."""


def similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """``(scale, rotation, translation)`` minimising ``|scale * src @ R.T + t - dst|^2`` (Umeyama).

    ``src`` and ``dst`` are ``(N, 3)`` with N >= 3 points not on one line.
    """
    src, dst = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3 or len(src) < 3:
        raise ValueError(
            f"similarity: need two (N, 3) arrays, N >= 3; got {src.shape}, {dst.shape}"
        )
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    u, s, vt = np.linalg.svd(b.T @ a)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rot = u @ d @ vt
    scale = float((s * np.diag(d)).sum() / (a**2).sum())
    return scale, rot, md - scale * ms @ rot.T


def face_size(points: np.ndarray) -> float:
    """The size of a face: root-mean-square distance of its markers ``(M, 3)`` from their centroid."""
    p = np.asarray(points, dtype=np.float64)
    return float(np.sqrt(((p - p.mean(axis=0)) ** 2).sum(axis=1).mean()))


def turn_angles(rotation: np.ndarray) -> tuple[float, float, float]:
    """Degrees ``(x, y, z)`` with ``rotation = Rz(z) @ Ry(y) @ Rx(x)``: turned about x, then y, then z.

    The room's axes stay put (extrinsic angles); ``y`` lies in [-90, 90].
    """
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape != (3, 3):
        raise ValueError(f"turn_angles: a (3, 3) rotation expected, got {r.shape}")
    cos_y = np.hypot(r[0, 0], r[1, 0])
    y = np.arctan2(-r[2, 0], cos_y)
    if cos_y > 1e-9:
        x, z = np.arctan2(r[2, 1], r[2, 2]), np.arctan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: only x - z (or x + z) is defined; put it all in x
        x, z = np.arctan2(-r[1, 2], r[1, 1]), 0.0
    return tuple(float(np.degrees(v)) for v in (x, y, z))  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class Alignment:
    """The similarity transform that takes one face (the source) onto another (the target).

    ``apply(p) = scale * (p - source_centre) @ rotation.T + target_centre``.

    Attributes:
        rotation: ``(3, 3)``, proper (determinant +1): source directions to target directions.
        scale: the target's face size over the source's.
        source_centre: ``(3,)`` the centroid of the source's fitted markers.
        target_centre: ``(3,)`` the centroid of the target's.
        residual_mm: root-mean-square distance of the fitted source markers from the
            target's, in the target's millimetres.
        markers: how many markers the fit used.
    """

    rotation: np.ndarray
    scale: float
    source_centre: np.ndarray
    target_centre: np.ndarray
    residual_mm: float
    markers: int

    def apply(self, points: np.ndarray) -> np.ndarray:
        """``points (..., 3)`` of the source's frame, in the target's."""
        p = np.asarray(points, dtype=np.float64)
        m = (self.scale * self.rotation).T
        out = p.reshape(-1, 3) @ m  # one (N, 3) x (3, 3) product: BLAS, not a loop over frames
        out += self.target_centre - self.source_centre @ m
        return out.reshape(p.shape)

    def moves(self, vectors: np.ndarray) -> np.ndarray:
        """Displacements ``(..., 3)`` of the source's frame, turned and sized into the target's."""
        return np.asarray(vectors, dtype=np.float64) @ (self.scale * self.rotation).T

    def directions(self, vectors: np.ndarray) -> np.ndarray:
        """Displacements ``(..., 3)`` of the target's frame, turned and sized into the source's."""
        return np.asarray(vectors, dtype=np.float64) @ self.rotation / self.scale

    def inverse(self) -> Alignment:
        """The alignment that takes the target back onto the source."""
        return Alignment(
            self.rotation.T, 1.0 / self.scale, self.target_centre, self.source_centre,
            self.residual_mm / self.scale, self.markers,
        )  # fmt: skip

    @property
    def turn_deg(self) -> float:
        """The whole turn between the two faces, in degrees (the rotation's angle)."""
        cos = (np.trace(self.rotation) - 1.0) / 2.0
        return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))

    def describe(self, target: str) -> str:
        """A line such as ``face turned 90.0° about x, 30.0° about z; aligned to <target>, ...``.

        The angles say how the source face stands against the target: it is
        the target turned about the room's x, then y, then z axis
        (:func:`turn_angles` of the inverse rotation).
        """
        angles = turn_angles(self.rotation.T)
        parts = [f"{a:.1f}° about {axis}" for a, axis in zip(angles, "xyz", strict=True)
                 if abs(a) >= _SHOWN_DEG]  # fmt: skip
        turned = f"face turned {', '.join(parts)}" if parts else "face not turned"
        return (
            f"{turned}; aligned to {target} (scale {self.scale:.3f}, "
            f"residual {self.residual_mm:.1f} mm over {self.markers} markers)"
        )

    def as_dict(self) -> dict[str, object]:
        """The alignment as JSON-able values (what a rig file records of its frame)."""
        return {
            "rotation": self.rotation.tolist(),
            "scale": self.scale,
            "source_centre": self.source_centre.tolist(),
            "target_centre": self.target_centre.tolist(),
            "residual_mm": self.residual_mm,
            "markers": self.markers,
            "turn_deg": self.turn_deg,
        }


def _known(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The rows (markers) known in both faces: no NaN in either."""
    return np.asarray(np.isfinite(src).all(axis=1) & np.isfinite(dst).all(axis=1))


def _best_fit(src: np.ndarray, dst: np.ndarray, known: np.ndarray) -> tuple[Alignment, bool]:
    """The best fit of ``src`` onto ``dst`` by a proper rotation over the rows ``known``.

    Also whether the best orthogonal map would be a mirror (determinant -1):
    then the rotation is the best proper one (Kabsch's correction).
    """
    ms, md = src[known].mean(axis=0), dst[known].mean(axis=0)
    a, b = src[known] - ms, dst[known] - md
    u, _, vt = np.linalg.svd(b.T @ a)
    mirrored = bool(np.linalg.det(u @ vt) < 0)
    rotation = u @ np.diag([1.0, 1.0, -1.0 if mirrored else 1.0]) @ vt
    scale = face_size(b) / face_size(a)
    residual = float(np.sqrt(((scale * a @ rotation.T - b) ** 2).sum(axis=1).mean()))
    return Alignment(rotation, scale, ms, md, residual, int(known.sum())), mirrored


def fit(
    source: np.ndarray,
    target: np.ndarray,
    what: str = "the capture's neutral face",
    onto: str = "the character's markers",
) -> Alignment:
    """The :class:`Alignment` of the face ``source`` onto the face ``target`` (both ``(53, 3)``, mm).

    Rows are IEMOCAP's 53 face markers (:data:`~retarget_lib.markers.FACE_MARKERS`);
    rows with a NaN in either face are left out of the fit. ``what`` and
    ``onto`` name the two faces in messages.

    Raises:
        MirrorError: the faces fit only as mirror images (left and right
            swapped); the message names the swapped markers.
        ValueError: the shapes disagree or fewer than six markers are known in both.
    """
    src = np.asarray(source, dtype=np.float64)
    dst = np.asarray(target, dtype=np.float64)
    if src.shape != dst.shape or src.shape != (len(FACE_MARKERS), 3):
        raise ValueError(
            f"fit: two faces of {len(FACE_MARKERS)} markers (M, 3) expected, "
            f"got {src.shape} and {dst.shape}"
        )
    known = _known(src, dst)
    if known.sum() < _MIN_MARKERS:
        raise ValueError(
            f"fit: {what} and {onto} share {int(known.sum())} known markers; "
            f"at least {_MIN_MARKERS} are needed to align them"
        )
    frame, mirrored = _best_fit(src, dst, known)
    if mirrored:
        raise MirrorError(_mirror_message(src, dst, what, onto))
    return frame


def _mirror_message(src: np.ndarray, dst: np.ndarray, what: str, onto: str) -> str:
    """Why a fit was refused: the left/right pairs, and how well the face fits with them swapped."""
    swap = mirror_index()[: len(FACE_MARKERS)]
    pairs = [f"{FACE_MARKERS[i]}/{FACE_MARKERS[j]}" for i, j in enumerate(swap) if i < j]
    swapped, _ = _best_fit(src[swap], dst, _known(src[swap], dst))
    shown = ", ".join(pairs[:6]) + f" and {len(pairs) - 6} more pairs"  # 23 pairs in all
    return (
        f"{what} fits {onto} only as its mirror image: left and right are swapped "
        f"({shown}; with the sides swapped it fits with a residual of "
        f"{swapped.residual_mm:.1f} mm). One axis of the file may be flipped, or the marker "
        "names give the actor's left for the right; fix the file or the --mapping"
    )
