"""The marker-space blendshape rig: a neutral face and one displacement per blendshape.

The thesis (section 5.1) models a captured frame ``m`` as
``neutral - sum_i alpha_i V_i``. This library writes the same model with the
opposite sign, once and for all: a rig holds ``deltas = -V``, the displacement
of every marker when blendshape ``i`` is at weight 1, and

    reconstruct(weights) = neutral + weights @ deltas

for weights ``(T, 14)`` in [0, 1]. Everything downstream (the solve, the cost)
uses this convention.

A rig is built the way a studio would build one:

* for the synthetic actor, from its calibration take, where she holds each
  blendshape once (:meth:`Rig.from_calibration`): the neutral is the mean of
  the neutral pose, each delta the mean of its pose minus the neutral. The
  actor's hidden nonlinear model is never used;
* for real data, which has no calibration take, from a neutral frame of the
  actor plus a character's displacements at the marker positions, turned
  into the capture's frame and scaled to the actor's face
  (:meth:`Rig.from_character`, with :func:`retarget_lib.align.fit`).

:func:`write_rig` and :func:`read_rig` keep a rig in an ``.npz`` file (what
``retarget calibrate`` writes and ``retarget solve --rig`` reads).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .align import Alignment, fit
from .iemocap import Mocap
from .markers import BLENDSHAPES, FACE_MARKERS

N_FACE = len(FACE_MARKERS)
N_SHAPES = len(BLENDSHAPES)


@dataclass(frozen=True, eq=False)
class Rig:
    """A linear blendshape rig in marker space.

    Attributes:
        neutral: ``(53, 3)`` mm, the face with every weight at 0.
        deltas: ``(14, 53, 3)`` mm, each blendshape's marker displacement at weight 1.
        names: the blendshape names, in the order of ``deltas``.
    """

    neutral: np.ndarray
    deltas: np.ndarray
    names: tuple[str, ...] = BLENDSHAPES

    def __post_init__(self) -> None:
        neutral = np.asarray(self.neutral, dtype=np.float64)
        deltas = np.asarray(self.deltas, dtype=np.float64)
        if neutral.shape != (N_FACE, 3):
            raise ValueError(f"Rig: neutral must have shape ({N_FACE}, 3), got {neutral.shape}")
        if deltas.shape != (len(self.names), N_FACE, 3):
            raise ValueError(
                f"Rig: deltas must have shape ({len(self.names)}, {N_FACE}, 3), got {deltas.shape}"
            )
        if not (np.isfinite(neutral).all() and np.isfinite(deltas).all()):
            raise ValueError("Rig: neutral and deltas must be finite (clean the poses first)")
        object.__setattr__(self, "neutral", neutral)
        object.__setattr__(self, "deltas", deltas)

    @property
    def basis(self) -> np.ndarray:
        """``(159, 14)``: the deltas as the columns of a matrix over flattened frames."""
        return self.deltas.reshape(len(self.names), -1).T

    def reconstruct(self, weights: np.ndarray) -> np.ndarray:
        """Marker positions ``(T, 53, 3)`` for weights ``(T, 14)`` (or ``(53, 3)`` for ``(14,)``)."""
        w = np.asarray(weights, dtype=np.float64)
        if w.shape[-1:] != (len(self.names),) or w.ndim > 2:
            raise ValueError(
                f"reconstruct: weights must be (T, {len(self.names)}) or ({len(self.names)},), got {w.shape}"
            )
        return self.neutral + np.tensordot(w, self.deltas, axes=(-1, 0))

    def without_neutral(self) -> Rig:
        """The same rig with the neutral term dropped: frames fitted as ``weights @ deltas`` alone.

        Section 5.1 of the thesis notes that its formula differs from Joshi et
        al.'s by the neutral term and that without it "the eyes never open".
        This is the reading implemented here: the same displacements, fitted to
        absolute marker positions. (Another reading, fitting absolute blendshape
        targets ``neutral + delta_i``, is an exercise of the solve chapter.)
        """
        return Rig(np.zeros_like(self.neutral), self.deltas, self.names)

    @classmethod
    def from_calibration(cls, mocap: Mocap, poses: Mapping[str, np.ndarray]) -> Rig:
        """Build a rig from a calibration take: the actor holding neutral and each blendshape.

        Args:
            mocap: the calibration recording, cleaned (no NaN in the rows used).
            poses: row indices of ``"neutral"`` and of every blendshape name
                (as :func:`retarget_lib.synth.load_calibration` returns them).
        """
        missing = [p for p in ("neutral", *BLENDSHAPES) if p not in poses]
        if missing:
            raise ValueError(
                f"from_calibration: poses lack {missing}; expected 'neutral' and all 14 blendshapes"
            )
        face = mocap.face

        def mean_pose(name: str) -> np.ndarray:
            rows = np.asarray(poses[name])
            if len(rows) == 0:
                raise ValueError(f"from_calibration: pose {name!r} has no frames")
            held = face[rows]
            if np.isnan(held).any():
                raise ValueError(
                    f"from_calibration: pose {name!r} has missing markers; clean the take first"
                )
            return held.mean(axis=0)

        neutral = mean_pose("neutral")
        deltas = np.stack([mean_pose(b) - neutral for b in BLENDSHAPES])
        return cls(neutral, deltas)

    @classmethod
    def from_character(
        cls,
        neutral: np.ndarray,
        marker_deltas: np.ndarray,
        character_neutral: np.ndarray,
        names: tuple[str, ...] = BLENDSHAPES,
        alignment: Alignment | None = None,
    ) -> Rig:
        """Build a rig for an actor without a calibration take, in the actor's own frame.

        The character's displacements at its marker vertices (``marker_deltas``,
        ``(K, 53, 3)``, K = ``len(names)``) are turned into the frame of the
        actor's ``neutral`` frame ``(53, 3)`` and sized to that face by the
        :func:`~retarget_lib.align.fit` of ``neutral`` onto the character's
        marker positions ``character_neutral`` ``(53, 3)`` (or by
        ``alignment``, a fit already made): its rotation turns them, the ratio
        of the two face sizes scales them. A capture turned or moved in the
        room therefore gets the same weights.

        Raises:
            retarget_lib.align.MirrorError: the neutral face fits the character
                only mirrored (left and right swapped).
        """
        neutral = np.asarray(neutral, dtype=np.float64)
        ref = np.asarray(character_neutral, dtype=np.float64)
        if neutral.shape != (N_FACE, 3) or ref.shape != (N_FACE, 3):
            raise ValueError(
                f"from_character: neutral frames must be ({N_FACE}, 3), got {neutral.shape} and {ref.shape}"
            )
        frame = fit(neutral, ref) if alignment is None else alignment
        return cls(neutral, frame.directions(marker_deltas), names)


class RigFileError(ValueError):
    """A rig file that cannot be read; the message names the file and what is wrong."""


def write_rig(path: str | Path, rig: Rig, about: Mapping[str, object] | None = None) -> Path:
    """Write ``rig`` (and ``about``, a JSON-able description) as an ``.npz``; returns the path.

    The file holds ``neutral`` ``(53, 3)``, ``deltas`` ``(K, 53, 3)`` (mm),
    ``names`` and ``about`` (JSON text); it is written whole or not at all.
    """
    from .cache import written_atomically

    path = Path(path)
    with written_atomically(path) as tmp, tmp.open("wb") as f:
        np.savez(
            f,
            neutral=rig.neutral,
            deltas=rig.deltas,
            names=np.array(rig.names),
            about=np.array(json.dumps(dict(about or {}), sort_keys=True)),
        )
    return path


def read_rig(path: str | Path) -> tuple[Rig, dict[str, object]]:
    """The rig in ``path`` (written by :func:`write_rig`) and its description.

    Raises :class:`RigFileError` naming the file and the array for a file
    that is missing, not an ``.npz``, lacks an array or holds one of the
    wrong shape or with non-finite values.
    """
    from .errors import read_npz

    path = Path(path)
    arrays = read_npz(path, RigFileError, "a rig file of `retarget calibrate`")
    for key in ("neutral", "deltas", "names", "about"):
        if key not in arrays:
            raise RigFileError(
                f"{path}: array {key!r} is missing; expected neutral, deltas, names, about"
            )
    names = tuple(str(n) for n in arrays["names"].reshape(-1))
    try:
        about = json.loads(str(arrays["about"]))
        rig = Rig(arrays["neutral"], arrays["deltas"], names)
    except (json.JSONDecodeError, ValueError) as e:
        raise RigFileError(f"{path}: {e}") from None
    return rig, about
