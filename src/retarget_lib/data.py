"""Which motion-capture session the book reads: a real IEMOCAP release or the synthetic actor.

Set ``RETARGET_DATA`` to the folder of a release (the one holding
``Session1`` ... ``Session5``) to run the book on real data; leave it unset and
every chapter uses the synthetic session of :func:`retarget_lib.synth.default_session`,
generated on first use.
"""

from __future__ import annotations

import os
from pathlib import Path

from .iemocap import Session, open_session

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
