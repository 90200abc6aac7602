"""The book's session, cleaned and solved once and kept on disk: what the runner trains on.

Reading, cleaning and solving the session takes about 9 s, which every
chapter would pay again, so :func:`book_data` keeps the result in the local
cache (``corpus/corpus-v<format>-<code>-<files>.npz``). ``<code>`` is the
:func:`~retarget_lib.cache.derived_fingerprint` of the modules that read,
clean and solve it (:data:`BUILT_BY` and everything they import), ``<files>``
a key of the session's files (names, sizes and times): editing either
builds it anew.

Its :attr:`RunData.fingerprint`, which every result's key holds, is a hash
of the *contents* of the files it was built from (the motion, the labels
and, for the synthetic actor, the calibration take). It names the data, not
the machine that cleaned them, so a result recorded on one CPU is found on
another; a change to the cleaning or the solve that changes results bumps
:data:`retarget_lib.experiments.RESULTS_VERSION` instead.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from . import data, protocol
from .cache import (
    cache_dir,
    content_fingerprint,
    derived_fingerprint,
    digest,
    files_key,
    touch,
    written_atomically,
)
from .iemocap import Session
from .rig import Rig
from .source import BookSource, book_source

BUILT_BY = ("data", "protocol")
"""The modules that build the corpus; the stored corpus's key covers them and all they import."""
_FORMAT = 1


@dataclass(frozen=True, eq=False)
class RunData:
    """What the runner trains and scores on: a corpus, its rig, and a fingerprint of both."""

    corpus: protocol.Corpus
    rig: Rig
    fingerprint: str

    @classmethod
    def of(cls, corpus: protocol.Corpus, rig: Rig) -> RunData:
        """Wrap a corpus and rig, fingerprinting the frames, targets, labels, dialogs and rig."""
        return cls(
            corpus,
            rig,
            digest(
                corpus.frames, corpus.weights, corpus.labels.astype("U10"), corpus.dialog,
                rig.neutral, rig.deltas,
            ),
        )  # fmt: skip


def session_files(session: Session) -> list[Path]:
    """The files a corpus of ``session`` is built from: each dialog's motion and labels, the calibration."""
    files = [d.mocap_path for d in session] + [d.labels_path for d in session if d.labels_path]
    calibration = session.root / "calibration"
    if data.is_synthetic(session.root) and calibration.is_dir():
        files += [p for p in calibration.iterdir() if p.is_file()]
    return files


def book_data(source: BookSource | None = None) -> RunData:
    """The session of ``source`` (default: the environment's, :func:`~retarget_lib.source.book_source`),
    cleaned and solved: once per process and source, kept on disk."""
    return _book_data(source or book_source())


@cache
def _book_data(source: BookSource) -> RunData:
    root = source.root()
    path = cache_dir("corpus") / f"{_prefix()}{files_key(root)}.npz"
    stored = read(path)
    if stored is not None:
        touch(path)
        return stored
    session = data.book_session(source=source)
    rig = data.book_rig(session)
    fingerprint = content_fingerprint(root, session_files(session))
    run = RunData(protocol.Corpus.from_session(session, rig), rig, fingerprint)
    write(path, run)
    return run


def _prefix() -> str:
    """The start of the names of the corpora this code builds: format and code fingerprint."""
    return f"corpus-v{_FORMAT}-{derived_fingerprint(*BUILT_BY)}-"


def current_name(path: Path) -> bool:
    """Whether ``path`` is a corpus that this code's :func:`book_data` may read (for pruning)."""
    return path.name.startswith(_prefix())


def write(path: Path, run: RunData) -> None:
    """Store ``run`` as an ``.npz`` at ``path`` (atomically)."""
    c = run.corpus
    with written_atomically(path) as tmp, tmp.open("wb") as f:
        np.savez(
            f, frames=c.frames, weights=c.weights, labels=c.labels.astype(str), dialog=c.dialog,
            names=np.array(c.names, dtype=str), fps=c.fps, neutral=run.rig.neutral,
            deltas=run.rig.deltas, rig_names=np.array(run.rig.names, dtype=str),
            fingerprint=run.fingerprint,
        )  # fmt: skip


def read(path: Path) -> RunData | None:
    """The :class:`RunData` stored at ``path``; None when there is none or it cannot be read."""
    try:
        with np.load(path, allow_pickle=False) as z:
            corpus = protocol.Corpus(
                frames=z["frames"], weights=z["weights"], labels=z["labels"],
                dialog=z["dialog"], names=tuple(z["names"].tolist()), fps=float(z["fps"]),
            )  # fmt: skip
            rig = Rig(z["neutral"], z["deltas"], tuple(z["rig_names"].tolist()))
            return RunData(corpus, rig, str(z["fingerprint"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):  # none, or unreadable
        return None
