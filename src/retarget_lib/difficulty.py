"""How hard a session is to retarget: the statistics that set an actor beside IEMOCAP and the thesis.

A retargeter's verdicts depend on its data as much as on its method. These
measures say how much of a session a 14-shape rig cannot explain, how its
turns and labels are distributed, and how often cleaning fires; the data
chapter shows them for each synthetic actor beside the values the thesis and
IEMOCAP report. None of them is a number the actors are tuned to.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from .clean import clean
from .iemocap import LABEL_TO_EXPRESSION, Session
from .markers import marker_index
from .rig import Rig
from .solve import solve

FIVE_CODES = tuple(LABEL_TO_EXPRESSION)
"""The consensus codes of the thesis's five expressions."""

MOVING = ("CH1", "CH2", "CH3", "Mou6", "Mou7", "Mou8")
"""The chin and lower-lip markers: the face's fastest."""

STILL = ("MH", "MNOSE", "LNSTRL", "RNSTRL", "FH1", "FH2", "FH3")
"""Nose and forehead markers, which barely move with expressions."""


@dataclass(frozen=True)
class SessionStatistics:
    """The statistics of one session (see :func:`session_statistics`)."""

    dialogs: int
    minutes: float
    turns: int
    label_shares: dict[str, float]
    five_label_share: float
    turn_mean_s: float
    turn_sd_s: float
    turn_max_s: float
    explained: float
    residual_mm: float
    zero_share: float
    jump_moving: float
    jump_still: float


def session_statistics(session: Session, rig: Rig) -> SessionStatistics:
    """Measure ``session`` (every dialog with a label file) against ``rig``.

    * turns: every turn of the label files, whoever speaks; ``label_shares``
      are shares of turns per consensus code, ``five_label_share`` those
      carrying one of the thesis's five expressions;
    * ``explained``: the share of the cleaned face markers' variance (about
      each coordinate's mean) that the exact 14-shape solve on ``rig``
      reproduces, and ``residual_mm`` the root-mean-square distance per
      marker and frame that it leaves;
    * ``zero_share``: solved weights that are 0 in the thesis's integer
      percent (``round(100 w) == 0``; the thesis counts 39 % of its RNN
      targets at 0, section 5.3.1);
    * ``jump_moving`` and ``jump_still``: the share of marker-frames in which
      the jump rule replaced a coordinate, on the chin and lower lip
      (:data:`MOVING`) and on the nose and forehead (:data:`STILL`).
    """
    dialogs = [d for d in session if d.labels_path is not None]
    if not dialogs:
        raise ValueError(f"session_statistics: no dialog of {session.root} has a label file")
    turns = [t for d in dialogs for t in d.turns]
    if not turns:
        raise ValueError(f"session_statistics: the label files of {session.root} hold no turn")
    codes = Counter(t.label for t in turns)
    lengths = np.array([t.end - t.start for t in turns])
    faces, jumps = [], []
    for d in dialogs:
        cleaned, report = clean(d.mocap)
        faces.append(cleaned.face)
        jumps.append(report.jump.any(axis=2))
    face = np.concatenate(faces)
    jump = np.concatenate(jumps)
    weights = solve(face, rig)
    residual = face - rig.reconstruct(weights)
    spread = face - face.mean(axis=0)
    return SessionStatistics(
        dialogs=len(dialogs),
        minutes=sum(len(d.mocap) / d.mocap.fps for d in dialogs) / 60.0,
        turns=len(turns),
        label_shares={k: v / len(turns) for k, v in codes.most_common()},
        five_label_share=sum(codes[c] for c in FIVE_CODES) / len(turns),
        turn_mean_s=float(lengths.mean()),
        turn_sd_s=float(lengths.std()),
        turn_max_s=float(lengths.max()),
        explained=float(1.0 - (residual**2).sum() / (spread**2).sum()),
        residual_mm=float(np.sqrt((residual**2).sum(axis=2).mean())),
        zero_share=float((np.rint(100.0 * weights) == 0).mean()),
        jump_moving=float(jump[:, marker_index(MOVING)].mean()),
        jump_still=float(jump[:, marker_index(STILL)].mean()),
    )
