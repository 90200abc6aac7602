"""Which motion-capture session the book reads: a real IEMOCAP release or the synthetic actor.

Set ``RETARGET_DATA`` to the folder of a release (the one holding
``Session1`` ... ``Session5``) to run the book on real data; leave it unset and
every chapter uses the synthetic session of :func:`retarget_lib.synth.default_session`,
generated on first use.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .iemocap import Session, open_session
from .rig import Rig

ENV_VAR = "RETARGET_DATA"


def session_root() -> Path:
    """The root folder of the session the book uses (``RETARGET_DATA`` or the synthetic one)."""
    given = os.environ.get(ENV_VAR)
    if given:
        root = Path(given).expanduser()
        if not root.is_dir():
            raise FileNotFoundError(f"{ENV_VAR}={given!r} is not a folder")
        return root
    from .synth import default_session

    return default_session()


def is_synthetic(root: Path | None = None) -> bool:
    """True when ``root`` (default: :func:`session_root`) holds the synthetic actor's ground truth."""
    root = session_root() if root is None else root
    return (root / "ground_truth").is_dir()


def book_session(sessions: tuple[int, ...] | None = (1,)) -> Session:
    """Open the book's session. The thesis uses session 1 (its female actor); so does the default."""
    return open_session(session_root(), sessions=sessions)


def book_rig(session: Session | None = None) -> Rig:
    """The actor's marker-space rig, built as :mod:`retarget_lib.rig` describes.

    For the synthetic actor: from her calibration take. For a real session
    (no calibration take): the neutral is the per-coordinate median of the
    cleaned face frames labelled neutral in ``session`` (default
    :func:`book_session`), the displacements those of the human character,
    scaled to the actor's face.
    """
    from .clean import clean

    session = book_session() if session is None else session
    if is_synthetic(session.root):
        from .synth import load_calibration

        calibration, poses = load_calibration(session.root)
        return Rig.from_calibration(clean(calibration)[0], poses)
    from .characters import load_character

    neutral = [clean(d.mocap)[0].face[d.frame_labels() == "neutral"] for d in session if d.turns]
    frames = np.concatenate(neutral) if neutral else np.zeros((0, 53, 3))
    if len(frames) == 0:
        raise ValueError(f"book_rig: no frame of {session.root} is labelled neutral")
    human = load_character("human")
    return Rig.from_character(
        np.median(frames, axis=0), human.marker_deltas(), human.marker_positions()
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
