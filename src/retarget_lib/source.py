"""What the book runs on, decided in one place: the data, the synthetic actor and the profile.

Three environment variables choose it, and :meth:`BookSource.from_environment`
is the one place that reads them:

* ``RETARGET_DATA``: the folder of a real IEMOCAP release (the one holding
  ``Session1`` ... ``Session5``); unset, the book runs on a synthetic actor;
* ``RETARGET_ACTOR``: which synthetic actor, ``scan`` (the default: Session
  1's female scanned actor, :mod:`retarget_lib.synth.scanned`) or
  ``procedural`` (the hand-made face of :func:`retarget_lib.synth.default_session`,
  a comparison and the fast data of the unit tests);
* ``RETARGET_PROFILE``: the sizes of the RNN experiments, ``book`` (the
  default) or ``paper`` (:mod:`retarget_lib.profiles`). It also sets how
  many dialogs the scanned actor records (:data:`DIALOGS`).

A :class:`BookSource` is a small frozen value: the library's session
functions (:mod:`retarget_lib.data`, :mod:`retarget_lib.corpus`) take one,
or resolve it from the environment when given none, instead of reading the
variables themselves or guessing from a folder's contents. This module
imports neither torch nor the synthetic actors until a session is built.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

ENV_DATA = "RETARGET_DATA"
ENV_ACTOR = "RETARGET_ACTOR"
ENV_PROFILE = "RETARGET_PROFILE"

ACTORS = ("procedural", "scan")
"""The synthetic actors ``RETARGET_ACTOR`` may name."""

DIALOGS: dict[str, int] = {"book": 6, "paper": 14}
"""Dialogs the scanned actor records under each profile. IEMOCAP has 14 per
actor, about an hour; ``book`` records 6 (about 27 minutes): enough for every
expression's test sequence and training pool, while a fresh clone generates,
cleans and solves it in well under a minute."""


@dataclass(frozen=True)
class BookSource:
    """The data the book runs on.

    Attributes:
        actor: the synthetic actor (``scan`` or ``procedural``); unused with a release.
        profile: ``book`` or ``paper``.
        release: the folder of a real IEMOCAP release, or ``None`` for the synthetic actor.
    """

    actor: str = "scan"
    profile: str = "book"
    release: Path | None = None

    def __post_init__(self) -> None:
        if self.actor not in ACTORS:
            raise ValueError(f"actor {self.actor!r}: expected one of {ACTORS}")
        if self.profile not in DIALOGS:
            raise ValueError(f"profile {self.profile!r}: expected one of {sorted(DIALOGS)}")

    @classmethod
    def from_environment(cls, environ: Mapping[str, str] = os.environ) -> BookSource:
        """The source the environment variables name (see the module); errors name the variable."""
        actor = environ.get(ENV_ACTOR) or "scan"
        if actor not in ACTORS:
            raise ValueError(f"{ENV_ACTOR}={actor!r}: expected one of {ACTORS}")
        profile = profile_name(environ)
        given = environ.get(ENV_DATA)
        release = None
        if given:
            release = Path(given).expanduser()
            if not release.is_dir():
                raise FileNotFoundError(f"{ENV_DATA}={given!r} is not a folder")
        return cls(actor, profile, release)

    @property
    def synthetic(self) -> bool:
        """Whether the book runs on a synthetic actor (with its ground truth) rather than a release."""
        return self.release is None

    @property
    def scanned(self) -> bool:
        """Whether it runs on the scanned actor."""
        return self.synthetic and self.actor == "scan"

    @property
    def dialogs(self) -> int:
        """How many dialogs the scanned actor records under this profile."""
        return DIALOGS[self.profile]

    def root(self) -> Path:
        """The root folder of the session: the release, or the synthetic one, built on first use."""
        if self.release is not None:
            return self.release
        if self.actor == "scan":
            from .synth.scanned import ScannedSession, scanned_session

            return scanned_session(ScannedSession(1, "F", dialogs=self.dialogs))
        from .synth import default_session

        return default_session()

    def describe(self) -> str:
        """What it is, in a few words: ``synthetic actor (scan)`` or ``IEMOCAP release at ...``."""
        return (
            f"synthetic actor ({self.actor})"
            if self.synthetic
            else f"IEMOCAP release at {self.release}"
        )


def profile_name(environ: Mapping[str, str] = os.environ) -> str:
    """The profile ``RETARGET_PROFILE`` names (default ``book``), without the rest of the source."""
    profile = environ.get(ENV_PROFILE) or "book"
    if profile not in DIALOGS:
        raise ValueError(
            f"unknown profile {profile!r} (from {ENV_PROFILE}); expected one of {sorted(DIALOGS)}"
        )
    return profile


def book_source() -> BookSource:
    """The source the environment names now (:meth:`BookSource.from_environment`)."""
    return BookSource.from_environment()
