"""Which motion-capture session the book reads: a real IEMOCAP release or a synthetic actor.

Set ``RETARGET_DATA`` to the folder of a release (the one holding
``Session1`` ... ``Session5``) to run the book on real data. Leave it unset
and every chapter uses a synthetic session, generated on first use; which
actor, ``RETARGET_ACTOR`` says:

* ``scan`` (the default): Session 1's female scanned actor
  (:func:`retarget_lib.synth.scanned.scanned_session`), moved by 53
  ARKit-style controls, with as many dialogs as the profile records
  (:attr:`retarget_lib.profiles.Profile.dialogs`);
* ``procedural``: the hand-made face of
  :func:`retarget_lib.synth.default_session`, moved by the 14 blendshapes
  (a comparison, and the fast data of the unit tests).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .iemocap import Session, open_session
from .rig import Rig

ENV_VAR = "RETARGET_DATA"
ENV_ACTOR = "RETARGET_ACTOR"
ACTORS = ("procedural", "scan")
"""The synthetic actors ``RETARGET_ACTOR`` may name."""


def actor() -> str:
    """The synthetic actor ``RETARGET_ACTOR`` names (default ``scan``)."""
    chosen = os.environ.get(ENV_ACTOR) or "scan"
    if chosen not in ACTORS:
        raise ValueError(f"{ENV_ACTOR}={chosen!r}: expected one of {ACTORS}")
    return chosen


def session_root() -> Path:
    """The root folder of the session the book uses (``RETARGET_DATA`` or the synthetic one)."""
    given = os.environ.get(ENV_VAR)
    if given:
        root = Path(given).expanduser()
        if not root.is_dir():
            raise FileNotFoundError(f"{ENV_VAR}={given!r} is not a folder")
        return root
    if actor() == "scan":
        from .profiles import profile
        from .synth.scanned import ScannedSession, scanned_session

        return scanned_session(ScannedSession(1, "F", dialogs=profile().dialogs))
    from .synth import default_session

    return default_session()


def is_synthetic(root: Path | None = None) -> bool:
    """True when ``root`` (default: :func:`session_root`) holds the synthetic actor's ground truth."""
    root = session_root() if root is None else root
    return (root / "ground_truth").is_dir()


def book_session(sessions: tuple[int, ...] | None = (1,)) -> Session:
    """Open the book's session. The thesis uses session 1 (its female actor); so does the default."""
    return open_session(session_root(), sessions=sessions)


def is_scanned(root: Path | None = None) -> bool:
    """True when ``root`` (default: :func:`session_root`) is a session of a scanned actor."""
    root = session_root() if root is None else root
    return (root / "actor.json").is_file()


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
