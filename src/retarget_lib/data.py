"""Which motion-capture session the book reads: a real IEMOCAP release or a synthetic actor.

:mod:`retarget_lib.source` decides which (``RETARGET_DATA``,
``RETARGET_ACTOR`` and ``RETARGET_PROFILE``, read there and nowhere else);
this module opens what a :class:`~retarget_lib.source.BookSource` names:

* the scanned actor (the default): Session 1's female scanned actor
  (:func:`retarget_lib.synth.scanned.scanned_session`), moved by 53
  ARKit-style controls, with as many dialogs as the profile records
  (:data:`retarget_lib.source.DIALOGS`);
* the procedural actor: the hand-made face of
  :func:`retarget_lib.synth.default_session`, moved by the 14 blendshapes
  (a comparison, and the fast data of the unit tests);
* a release, read as it is.

:func:`open_book` is what a chapter calls first: the source, its session's
root and the session itself, in one value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .iemocap import Session, open_session
from .rig import Rig
from .source import BookSource, book_source


def session_root(source: BookSource | None = None) -> Path:
    """The root folder of the session of ``source`` (default: the environment's, :func:`book_source`)."""
    return (source or book_source()).root()


def is_synthetic(root: Path | None = None) -> bool:
    """True when the book's source is a synthetic actor, or when the session at ``root`` is one.

    A session opened from a folder of its own (``root``) is known by its
    ground truth (``ground_truth/``), which real data lacks.
    """
    if root is None:
        return book_source().synthetic
    return (root / "ground_truth").is_dir()


def book_session(
    sessions: tuple[int, ...] | None = (1,), source: BookSource | None = None
) -> Session:
    """Open the book's session. The thesis uses session 1 (its female actor); so does the default."""
    return open_session(session_root(source), sessions=sessions)


def is_scanned(root: Path | None = None) -> bool:
    """True when the book's source is the scanned actor, or when the session at ``root`` is one."""
    if root is None:
        return book_source().scanned
    return (root / "actor.json").is_file()


@dataclass(frozen=True)
class Book:
    """What a chapter reads: the source, its session's root folder and the session (session 1)."""

    source: BookSource
    root: Path
    session: Session

    @property
    def synthetic(self) -> bool:
        """Whether the session is a synthetic actor's, with ground truth."""
        return self.source.synthetic


def open_book(source: BookSource | None = None) -> Book:
    """The book's source (default: the environment's), its root and its session 1, opened once."""
    chosen = source or book_source()
    root = chosen.root()
    return Book(chosen, root, open_session(root, sessions=(1,)))


def book_rig(session: Session | None = None) -> Rig:
    """The actor's marker-space rig, built as :mod:`retarget_lib.rig` describes.

    For the procedural actor: from her calibration take
    (:func:`calibration_rig`). Otherwise, for a scanned actor and for real
    data, as the thesis builds it (section 5.1): :func:`character_rig`.
    """
    session = book_session() if session is None else session
    if is_synthetic(session.root) and not is_scanned(session.root):
        return calibration_rig(session)
    return character_rig(session)


def calibration_rig(session: Session | None = None) -> Rig:
    """The rig of a synthetic session's calibration take, where the actor holds each blendshape."""
    from .clean import clean
    from .synth import load_calibration

    session = book_session() if session is None else session
    calibration, poses = load_calibration(session.root)
    return Rig.from_calibration(clean(calibration)[0], poses)


def character_rig(session: Session | None = None, character: str = "scan") -> Rig:
    """The rig from a character's blendshapes at the marker points and the actor's neutral frame.

    The neutral is the per-coordinate median of the cleaned face frames
    labelled neutral in ``session`` (default :func:`book_session`); the
    displacements are those of ``character`` at its marker vertices, turned
    into the actor's frame and scaled to her face (:meth:`Rig.from_character`).
    """
    from .characters import load_character
    from .clean import clean

    session = book_session() if session is None else session
    neutral = [clean(d.mocap)[0].face[d.frame_labels() == "neutral"] for d in session if d.turns]
    frames = np.concatenate(neutral) if neutral else np.zeros((0, 53, 3))
    if len(frames) == 0:
        raise ValueError(f"character_rig: no frame of {session.root} is labelled neutral")
    face = load_character(character)
    return Rig.from_character(
        np.median(frames, axis=0), face.marker_deltas(), face.marker_positions()
    )


def true_weights(dialogs: Sequence[str], root: Path | None = None) -> np.ndarray:
    """The synthetic actor's true weights ``(N, 14)`` of ``dialogs`` end to end, in that order.

    They line up row for row with a :class:`retarget_lib.protocol.Corpus` built
    from the same dialogs: ``true_weights(corpus.names)[rows]`` are the true
    weights of any of its rows. ``root`` defaults to :func:`session_root`;
    a real recording has no true weights (:func:`is_synthetic` is false) and
    gives an error.
    """
    root = session_root() if root is None else root
    if not is_synthetic(root):
        raise ValueError(
            f"true_weights: {root} is not a synthetic session; only those have true weights"
        )
    if not dialogs:
        raise ValueError("true_weights: no dialogs given")
    from .synth import load_ground_truth

    return np.concatenate([load_ground_truth(root, d).weights for d in dialogs])
