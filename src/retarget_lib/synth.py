"""A synthetic actor: the default data of the book, in IEMOCAP's file layout.

IEMOCAP is licence-restricted, so the book runs on a simulated recording of one
marker-wearing actor ("F") in dialogs with a partner ("M"). The simulation has
four parts, each a section below:

1. **Layout.** :func:`neutral_layout` places the 55 markers in millimetres,
   nose tip at the origin, +X to the subject's left, +Y backwards, +Z up. The
   numbers follow the averaged real placements in the format reference,
   rounded and made exactly left/right symmetric.
2. **Expression model.** :class:`ExpressionModel` turns the thesis's 14
   blendshape weights into marker positions. It is deliberately *not* the
   linear rig the thesis solves with (neutral + weights @ deltas): weights
   first feed a few muscle-like drivers that saturate when shapes stack, and
   the drivers move markers along curves: the jaw rotates about a pivot near
   the ear, lip corners slide on an arc around the face, the upper eyelid
   rotates over a spherical eyeball, brows slide up a curved forehead, and
   some effects multiply (a pucker damps a smile, a raised brow plus a knit
   lifts the inner brow). A linear fit therefore leaves a real residual.
3. **Performance.** Dialogs of labelled turns (IEMOCAP consensus codes) drive
   the weights: expression episodes typical of each label with smooth ramps,
   syllable-rate mouth motion during F's own turns only, blinks of both eyes
   (the second eye a frame or two late, some incomplete), brow flashes while
   speaking and a damped "listening" face during M's turns. Weights rest at
   exactly 0 much of the time (about three values in four; in the thesis the
   solved training targets are 0 in 39 % of cases).
4. **Sensor faults.** Noise everywhere, then NaN gaps (eyelids most often,
   sometimes a whole turn), spikes, short swaps of neighbouring markers and
   eyelid markers reconstructed below their cheek marker.

:func:`generate_session` writes all of it in the IEMOCAP folder layout, with
the ground truth real data lacks (true weights, fault-free positions, fault
masks) kept apart under ``ground_truth/``, and a calibration recording of each
blendshape held at weight 1. :func:`default_session` builds the book's session
once and caches it. :func:`simulate` does the same in memory.

Where the synthetic actor differs from a real one, plainly:

* The face is a hand-made model, not a measured one: every number (pivot
  positions, travel in mm, saturation) is a plausible guess, and the actor
  moves only along the 14 blendshapes' drivers, so there is no motion the rig
  cannot express in principle (real faces have more). Head motion is absent,
  as in the rotated files, with no residual head-removal error.
* Emotion is shown by scripted episodes whose statistics we chose; labels are
  therefore more faithful to the face than human evaluators' labels are to a
  real actor, although the listening face during M's turns shows F's own mood,
  not M's label.
* Speech is a syllable rhythm, not phonetics; there is no audio.
* Fault rates and shapes imitate what the thesis and the format reference
  describe (section 4.1), not measured statistics of IEMOCAP.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .iemocap import Mocap, Turn, write_emo_evaluation, write_mocap
from .markers import BLENDSHAPES, EYELID_RULE, MARKERS, marker_index

SYNTH_FORMAT_VERSION = 2
"""Bumped whenever the generator's output changes, so caches of older output are not reused."""

FPS = 120.0
DEFAULT_SEED = 0
FAULT_KINDS: tuple[str, ...] = ("gap", "spike", "swap", "eyelid_below")
"""The gross sensor faults with a ground-truth mask (noise is on every value)."""

# IEMOCAP's codes for the five expressions, in the order of markers.EXPRESSIONS.
EXPRESSION_CODES: tuple[str, ...] = ("ang", "fru", "hap", "neu", "sad")

_B = {name: i for i, name in enumerate(BLENDSHAPES)}


def _m(*names: str) -> np.ndarray:
    return marker_index(list(names))


# ---------------------------------------------------------------------------
# 1. Layout
# ---------------------------------------------------------------------------

# Midline and left-side markers (x >= 0), in mm. Rounded and symmetrised from
# the averaged real placements in the format reference; right-side markers are
# the mirror images (x negated), listed in _MIRROR.
_LEFT_AND_MIDLINE: dict[str, tuple[float, float, float]] = {
    "CH2": (0, 27, -65), "CH3": (26, 36, -59),
    "FH2": (0, 26, 82), "FH3": (25, 37, 97),
    "LC1": (50, 60, -46), "LC2": (60, 59, -22), "LC3": (62, 52, 24), "LC4": (30, 31, -19),
    "LC5": (44, 33, -2), "LC6": (21, 27, 9), "LC7": (43, 35, 14), "LC8": (18, 30, 22),
    "LLID": (33, 28, 44), "MH": (0, 19, 40), "MNOSE": (0, 12, 22),
    "LNSTRL": (15, 18, 1), "TNOSE": (0, 0, 0),
    "LBM0": (27, 26, 65), "LBM1": (18, 29, 82), "LBM2": (38, 39, 80), "LBM3": (47, 38, 65),
    "LBRO1": (7, 19, 58), "LBRO2": (30, 27, 51), "LBRO3": (48, 33, 53), "LBRO4": (61, 51, 45),
    "Mou3": (0, 18, -22), "Mou4": (11, 19, -23), "Mou5": (28, 34, -35),
    "Mou6": (13, 26, -51), "Mou7": (0, 25, -53),
    "LHD": (50, 56, 126),
}  # fmt: skip

_MIRROR: dict[str, str] = {
    "CH1": "CH3", "FH1": "FH3", "RLID": "LLID", "RNSTRL": "LNSTRL",
    "Mou1": "Mou5", "Mou2": "Mou4", "Mou8": "Mou6", "RHD": "LHD",
    **{f"RC{i}": f"LC{i}" for i in range(1, 9)},
    **{f"RBM{i}": f"LBM{i}" for i in range(4)},
    **{f"RBRO{i}": f"LBRO{i}" for i in range(1, 5)},
}  # fmt: skip


def neutral_layout() -> np.ndarray:
    """The actor's neutral face: ``(55, 3)`` mm in ``MARKERS`` order, TNOSE at the origin."""
    out = np.empty((len(MARKERS), 3))
    for i, name in enumerate(MARKERS):
        if name in _MIRROR:
            x, y, z = _LEFT_AND_MIDLINE[_MIRROR[name]]
            out[i] = (-x, y, z)
        else:
            out[i] = _LEFT_AND_MIDLINE[name]
    return out


def mirror_index() -> np.ndarray:
    """For each marker, the index of its left/right mirror (itself on the midline)."""
    pair = {**_MIRROR, **{v: k for k, v in _MIRROR.items()}}
    return np.array([MARKERS.index(pair.get(n, n)) for n in MARKERS], dtype=np.intp)


# ---------------------------------------------------------------------------
# 2. Expression model
# ---------------------------------------------------------------------------

# Blendshape weights feed muscle-like drivers (suffix _l/_r: the subject's
# left/right). Whole-face shapes (angry, frown, smile, surprised) are mixtures
# of the local drivers, so they interact with the local shapes through the
# saturation below.
_DRIVERS: tuple[str, ...] = (
    "jaw", "smile_l", "smile_r", "corner_down", "narrow", "cheek_l", "cheek_r",
    "lid_l", "lid_r", "widen", "brow_l", "brow_r", "knit", "snarl", "chin_up",
)  # fmt: skip
_MIX: dict[str, dict[str, float]] = {
    "angry": {"knit": 1.0, "lid_l": 0.3, "lid_r": 0.3, "cheek_l": 0.25, "cheek_r": 0.25,
              "narrow": 0.35, "corner_down": 0.3, "snarl": 0.8, "chin_up": 0.3},
    "frown": {"knit": 0.7, "corner_down": 0.45, "lid_l": 0.1, "lid_r": 0.1, "chin_up": 0.6,
              "snarl": 0.2},
    "smile": {"smile_l": 1.0, "smile_r": 1.0, "cheek_l": 0.75, "cheek_r": 0.75, "lid_l": 0.2,
              "lid_r": 0.2, "jaw": 0.12, "snarl": 0.25},
    # Surprise raises the brows with a slight asymmetry (right 8 % lower).
    "surprised": {"brow_l": 1.0, "brow_r": 0.92, "widen": 1.0, "jaw": 0.55, "narrow": 0.15},
    "mouth_open": {"jaw": 1.0},
    "mouth_narrow": {"narrow": 1.0},
    "right_eye_squint": {"cheek_r": 1.0, "lid_r": 0.35},
    "left_eye_squint": {"cheek_l": 1.0, "lid_l": 0.35},
    "right_eye_closed": {"lid_r": 1.0},
    "left_eye_closed": {"lid_l": 1.0},
    # One brow drags the other a little (the frontalis is one sheet).
    "right_brow_up": {"brow_r": 1.0, "brow_l": 0.12},
    "left_brow_up": {"brow_l": 1.0, "brow_r": 0.12},
    "mouth_smile": {"smile_l": 0.85, "smile_r": 0.8, "cheek_l": 0.25, "cheek_r": 0.25},
    "mouth_frown": {"corner_down": 1.0, "chin_up": 0.3},
}  # fmt: skip

# Saturation: a driver's response to its summed input x >= 0 is
# tanh(k x) / tanh(k), like a muscle that eases out: 1 at x = 1, 72 % (not
# 50 %) at x = 0.5, and only 1.08 when two full shapes stack (x = 2). The jaw
# saturates less (61 % at half opening, k = 1).
_SATURATION = 1.6
_JAW_SATURATION = 1.0

_JAW_PIVOT = (88.0, 8.0)  # (y, z): the jaw joint, in front of the ear, just above the nose tip
_JAW_MAX = 0.33  # rad (19 degrees) at mouth_open = 1: the chin drops about 30 mm
# How much of the jaw's rotation each marker follows (skin stretches between jaw and skull).
_JAW_FOLLOW = {
    "CH1": 1.0, "CH2": 1.0, "CH3": 1.0, "Mou6": 0.92, "Mou7": 0.92, "Mou8": 0.92,
    "Mou1": 0.5, "Mou5": 0.5, "LC1": 0.85, "RC1": 0.85, "LC4": 0.45, "RC4": 0.45,
    "LC2": 0.35, "RC2": 0.35, "LC5": 0.15, "RC5": 0.15, "Mou2": 0.06, "Mou3": 0.06, "Mou4": 0.06,
}  # fmt: skip

_CORNER_AXIS_Y = 92.0  # lip corners slide around a vertical axis this far behind the nose tip
_SMILE_ARC = 0.19  # rad around that axis at full smile: about 9 mm outwards and 5 mm back
_SMILE_RISE = 8.0  # mm up at full smile, rising faster towards the end of the arc
_FROWN_DROP = 6.0  # mm down at full mouth_frown
_NARROW_X = 0.32  # a full pucker brings the corners 32 % of the way to the midline ...
_LIP_PUSH = 7.0  # ... and pushes the lips 7 mm forward
# Neighbours dragged along by each lip corner: (marker, fraction of the corner's displacement).
_CORNER_DRAG = {
    "left": (("Mou4", 0.4), ("Mou6", 0.4), ("LC4", 0.3), ("LC5", 0.22), ("LC1", 0.1)),
    "right": (("Mou2", 0.4), ("Mou8", 0.4), ("RC4", 0.3), ("RC5", 0.22), ("RC1", 0.1)),
}

# Cheek raise (squint, smile): (marker, mm up, mm forward at full raise; forward grows as c^2).
_CHEEK_RISE = (("C8", 4.0, 1.5), ("C7", 3.5, 1.5), ("C3", 2.5, 1.0), ("C6", 2.5, 1.0),
               ("C5", 1.5, 0.5))  # fmt: skip

# The upper lid marker rides on a 12.8 mm sphere (eyeball plus lid) centred this far from it.
_EYE_CENTRE_OFFSET = np.array([0.0, 11.0, -6.5])
_LID_CLOSE = np.radians(55.0)  # rotation from open to closed
_LID_WIDEN = np.radians(8.0)  # extra opening in surprise

_BROW_PIVOT = (95.0, 20.0)  # (y, z): brows slide up the forehead, a curve about this axis
_BROW_ARC = 0.13  # rad at full raise: about 9 mm for the brow's middle
# (marker stem, share of the raise, mm towards the midline and mm down at full knit,
#  mm of extra inner-brow lift when raise and knit act together, as in a worried face)
_BROW = (("BRO1", 0.8, 4.0, 5.0, 3.0), ("BRO2", 1.0, 2.5, 3.5, 1.5), ("BRO3", 0.95, 1.0, 2.0, 0.0),
         ("BRO4", 0.7, 0.0, 1.0, 0.0), ("BM0", 0.6, 1.5, 2.0, 1.0), ("BM1", 0.35, 1.0, 1.0, 0.5),
         ("BM2", 0.35, 0.5, 0.5, 0.0), ("BM3", 0.55, 0.0, 0.8, 0.0))  # fmt: skip


def _saturate(x: np.ndarray, k: float) -> np.ndarray:
    return np.tanh(k * x) / np.tanh(k)


def _rotate_yz(p: np.ndarray, pivot: tuple[float, float], angle: np.ndarray) -> None:
    """Rotate points ``p`` (T, M, 3) in place about an x-parallel axis; ``angle`` is (T, M)."""
    dy, dz = p[..., 1] - pivot[0], p[..., 2] - pivot[1]
    c, s = np.cos(angle), np.sin(angle)
    p[..., 1] = pivot[0] + dy * c - dz * s
    p[..., 2] = pivot[1] + dy * s + dz * c


@dataclass(frozen=True, eq=False)
class ExpressionModel:
    """The synthetic actor's face: 14 blendshape weights -> 55 marker positions.

    Nonlinear by design (see the module docstring); ``positions(0)`` is the
    neutral layout, and LHD, RHD, TNOSE and MH never move.
    """

    neutral: np.ndarray = field(default_factory=neutral_layout)

    def drivers(self, weights: np.ndarray) -> dict[str, np.ndarray]:
        """Saturated driver activations ``{name: (T,)}`` for weights ``(T, 14)`` in [0, 1]."""
        w = np.clip(np.asarray(weights, dtype=np.float64), 0.0, 1.0)
        mix = np.zeros((len(BLENDSHAPES), len(_DRIVERS)))
        for shape, row in _MIX.items():
            for drv, value in row.items():
                mix[_B[shape], _DRIVERS.index(drv)] = value
        raw = w @ mix
        out = {}
        for j, name in enumerate(_DRIVERS):
            k = _JAW_SATURATION if name == "jaw" else _SATURATION
            out[name] = _saturate(raw[:, j], k)
        for side in "lr":  # an eyelid cannot close further than closed
            out[f"lid_{side}"] = np.minimum(out[f"lid_{side}"], 1.0)
        return out

    def positions(self, weights: np.ndarray) -> np.ndarray:
        """Marker positions ``(T, 55, 3)`` in mm for blendshape weights ``(T, 14)``."""
        w = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        if w.ndim != 2 or w.shape[1] != len(BLENDSHAPES):
            raise ValueError(f"weights must have shape (T, {len(BLENDSHAPES)}), got {w.shape}")
        d = self.drivers(w)
        p = np.repeat(self.neutral[None], len(w), axis=0)
        self._mouth(p, d)
        self._cheeks(p, d)
        self._brows(p, d)
        self._eyelids(p, d)
        self._nose_and_chin(p, d)
        self._jaw(p, d)  # last: the open jaw carries whatever the lips did
        return p

    def _mouth(self, p: np.ndarray, d: dict[str, np.ndarray]) -> None:
        n, cd = d["narrow"], d["corner_down"]
        disp = {}
        for side, name, sign in (("left", "Mou5", 1.0), ("right", "Mou1", -1.0)):
            i = MARKERS.index(name)
            x0, y0, _ = self.neutral[i]
            s = d["smile_l" if sign > 0 else "smile_r"] * (1.0 - 0.5 * n)  # a pucker damps a smile
            r = np.hypot(x0, _CORNER_AXIS_Y - y0)
            a0 = np.arctan2(abs(x0), _CORNER_AXIS_Y - y0)
            a = a0 + _SMILE_ARC * s
            x = (x0 + sign * (r * (np.sin(a) - np.sin(a0)) + 1.5 * cd)) * (1.0 - _NARROW_X * n)
            dy = r * (np.cos(a0) - np.cos(a)) - _LIP_PUSH * n
            dz = _SMILE_RISE * s * (0.6 + 0.4 * s) - _FROWN_DROP * cd * (1.0 - 0.3 * s)
            disp[side] = np.stack([x - x0, dy, dz], axis=1)
            p[:, i] += disp[side]
            for other, share in _CORNER_DRAG[side]:
                p[:, MARKERS.index(other)] += share * disp[side]
        smile = 0.5 * (d["smile_l"] + d["smile_r"])
        upper, lower = _m("Mou2", "Mou3", "Mou4"), _m("Mou6", "Mou7", "Mou8")
        centre_z = 0.2 * (disp["left"][:, 2] + disp["right"][:, 2])
        for idx, lift in ((upper, 2.5), (lower, -1.0)):  # smiles bare the upper teeth
            p[:, idx, 0] *= (1.0 - 0.25 * n)[:, None]
            p[:, idx, 1] -= (0.9 * _LIP_PUSH * n)[:, None]
            p[:, idx, 2] += (lift * smile)[:, None]
        p[:, _m("Mou3", "Mou7"), 2] += centre_z[:, None]

    def _cheeks(self, p: np.ndarray, d: dict[str, np.ndarray]) -> None:
        for side in "LR":
            c = d[f"cheek_{side.lower()}"]
            for stem, up, forward in _CHEEK_RISE:
                i = MARKERS.index(side + stem)
                p[:, i, 2] += up * c
                p[:, i, 1] -= forward * c * c  # the cheek bulges forward only as it bunches up

    def _brows(self, p: np.ndarray, d: dict[str, np.ndarray]) -> None:
        k = d["knit"]
        for side, sign in (("L", 1.0), ("R", -1.0)):
            b = d[f"brow_{side.lower()}"]
            idx = _m(*(side + row[0] for row in _BROW))
            share, inward, down, worry = (
                np.array(col) for col in list(zip(*_BROW, strict=True))[1:]
            )
            sub = p[:, idx]
            _rotate_yz(sub, _BROW_PIVOT, -_BROW_ARC * b[:, None] * share)
            sub[..., 0] -= sign * k[:, None] * inward
            sub[..., 2] += (worry * (b * k)[:, None]) - down * k[:, None]
            p[:, idx] = sub
        mean_b = 0.5 * (d["brow_l"] + d["brow_r"])
        for names, share in ((("FH3",), d["brow_l"]), (("FH1",), d["brow_r"]), (("FH2",), mean_b)):
            sub = p[:, _m(*names)]
            _rotate_yz(sub, _BROW_PIVOT, -_BROW_ARC * (0.2 * share)[:, None])
            p[:, _m(*names)] = sub

    def _eyelids(self, p: np.ndarray, d: dict[str, np.ndarray]) -> None:
        for name, side in (("LLID", "l"), ("RLID", "r")):
            i = MARKERS.index(name)
            _, oy, oz = -_EYE_CENTRE_OFFSET  # from the eye's centre to the lid marker
            r, beta0 = np.hypot(oy, oz), np.arctan2(oz, -oy)
            c = d[f"lid_{side}"]
            beta = beta0 - _LID_CLOSE * c + _LID_WIDEN * d["widen"] * (1.0 - c)
            p[:, i, 1] += r * (np.cos(beta0) - np.cos(beta))
            p[:, i, 2] += r * (np.sin(beta) - np.sin(beta0))

    def _nose_and_chin(self, p: np.ndarray, d: dict[str, np.ndarray]) -> None:
        sn, u = d["snarl"], d["chin_up"]
        for name, sign in (("LNSTRL", 1.0), ("RNSTRL", -1.0)):
            i = MARKERS.index(name)
            p[:, i, 0] += sign * 1.2 * sn
            p[:, i, 2] += 1.8 * sn
        p[:, MARKERS.index("MNOSE"), 2] += 0.6 * sn
        chin, lip = _m("CH1", "CH2", "CH3"), _m("Mou6", "Mou7", "Mou8")
        p[:, chin, 2] += (3.0 * u)[:, None]
        p[:, chin, 1] -= (1.5 * u)[:, None]
        p[:, lip, 2] += (2.5 * u)[:, None]
        p[:, lip, 1] -= (1.5 * u)[:, None]

    def _jaw(self, p: np.ndarray, d: dict[str, np.ndarray]) -> None:
        j = d["jaw"]
        idx = _m(*_JAW_FOLLOW)
        follow = np.array(list(_JAW_FOLLOW.values()))
        sub = p[:, idx]
        _rotate_yz(sub, _JAW_PIVOT, _JAW_MAX * j[:, None] * follow)
        p[:, idx] = sub
        # An open mouth draws the corners in a little.
        p[:, _m("Mou1", "Mou5"), 0] *= (1.0 - 0.06 * j)[:, None]


# ---------------------------------------------------------------------------
# 3. Performance: dialog plans and blendshape weights over time
# ---------------------------------------------------------------------------

# Label probabilities of each dialog theme. Consecutive turns repeat the
# previous label with probability _P_SAME, so a theme gives runs of one label.
_THEMES: dict[str, dict[str, float]] = {
    "ang": {"ang": 0.8, "fru": 0.1, "neu": 0.04, "xxx": 0.06},
    "fru": {"fru": 0.8, "ang": 0.07, "neu": 0.05, "sad": 0.02, "xxx": 0.06},
    "hap": {"hap": 0.8, "exc": 0.06, "neu": 0.05, "sur": 0.03, "xxx": 0.06},
    "neu": {"neu": 0.8, "hap": 0.04, "sad": 0.04, "fru": 0.03, "oth": 0.03, "xxx": 0.06},
    "sad": {"sad": 0.8, "neu": 0.07, "fru": 0.05, "oth": 0.02, "xxx": 0.06},
    "mixed": {"neu": 0.2, "hap": 0.14, "sad": 0.14, "ang": 0.14, "fru": 0.16, "exc": 0.06,
              "sur": 0.04, "oth": 0.03, "xxx": 0.09},
}  # fmt: skip
_P_SAME = 0.55

# Expression episodes per label: (blendshapes moved together, chance per episode,
# lowest and highest amplitude). Paired shapes get a slight left/right difference.
_SQUINT = ("left_eye_squint", "right_eye_squint")
_BROWS = ("left_brow_up", "right_brow_up")
_CLOSED = ("left_eye_closed", "right_eye_closed")
_PROFILES: dict[str, tuple[tuple[tuple[str, ...], float, float, float], ...]] = {
    "hap": ((("smile",), 0.8, 0.4, 1.0), (("mouth_smile",), 0.6, 0.3, 0.9),
            (_SQUINT, 0.5, 0.2, 0.7), (_BROWS, 0.2, 0.1, 0.4)),
    "exc": ((("smile",), 0.85, 0.5, 1.0), (("mouth_smile",), 0.5, 0.3, 0.9),
            (("surprised",), 0.3, 0.2, 0.6), (_BROWS, 0.4, 0.2, 0.6), (_SQUINT, 0.4, 0.2, 0.6)),
    "ang": ((("angry",), 0.85, 0.4, 1.0), (("frown",), 0.5, 0.3, 0.8),
            (_SQUINT, 0.5, 0.3, 0.7), (("mouth_narrow",), 0.3, 0.2, 0.5)),
    "fru": ((("frown",), 0.8, 0.3, 0.8), (("mouth_narrow",), 0.5, 0.2, 0.6),
            (("angry",), 0.4, 0.1, 0.4), (("mouth_frown",), 0.3, 0.1, 0.4)),
    "sad": ((("mouth_frown",), 0.8, 0.3, 0.9), (("frown",), 0.5, 0.2, 0.6),
            (_CLOSED, 0.4, 0.15, 0.35), (_BROWS, 0.25, 0.1, 0.3)),
    "neu": ((("mouth_smile",), 0.15, 0.05, 0.25), (_BROWS, 0.15, 0.05, 0.3),
            (("frown",), 0.1, 0.05, 0.2)),
    "sur": ((("surprised",), 0.85, 0.5, 1.0), (_BROWS, 0.4, 0.2, 0.6),
            (("mouth_open",), 0.3, 0.1, 0.3)),
    "oth": ((("frown",), 0.3, 0.1, 0.4), (("mouth_smile",), 0.3, 0.1, 0.4),
            (_BROWS, 0.3, 0.1, 0.4), (("mouth_narrow",), 0.2, 0.1, 0.3)),
    "xxx": ((("frown",), 0.35, 0.1, 0.5), (("smile",), 0.25, 0.1, 0.5),
            (("mouth_frown",), 0.25, 0.1, 0.4), (_SQUINT, 0.2, 0.1, 0.4)),
}  # fmt: skip
# Episodes per second of turn: high for the marked emotions, low for neutral.
_EPISODE_RATE = {"neu": 0.12, "oth": 0.15, "xxx": 0.2}
_LOUDNESS = {"ang": 1.25, "exc": 1.3, "hap": 1.1, "sur": 1.15, "fru": 1.1, "sad": 0.7}

# Evaluator vocabulary and typical (valence, arousal, dominance) on IEMOCAP's 1-5 scales.
_CATEGORY = {"neu": "Neutral", "hap": "Happiness", "sad": "Sadness", "ang": "Anger",
             "exc": "Excited", "fru": "Frustration", "fea": "Fear", "sur": "Surprise",
             "dis": "Disgust", "oth": "Other"}  # fmt: skip
_VAD = {"neu": (3.0, 2.5, 3.0), "hap": (4.0, 3.0, 3.0), "exc": (4.0, 4.0, 3.5),
        "sad": (2.0, 2.0, 2.0), "ang": (1.5, 4.0, 4.0), "fru": (2.0, 3.5, 3.5),
        "sur": (3.5, 4.0, 3.0), "oth": (3.0, 3.0, 3.0), "xxx": (2.5, 3.0, 3.0)}  # fmt: skip


def linear_residual(weights: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """RMS distance (mm) per marker left by the best affine fit of ``positions`` on ``weights``.

    Fits ``positions ~ a + weights @ B`` by least squares over all frames
    (``weights (N, 14)``, ``positions (N, M, 3)``) and returns, per marker, the
    root-mean-square Euclidean distance between the fit and the positions. It
    measures how far the expression model is from any linear blendshape rig;
    for a linear model it is zero up to rounding.
    """
    weights = np.asarray(weights, dtype=np.float64)
    positions = np.asarray(positions, dtype=np.float64)
    if weights.ndim != 2 or positions.ndim != 3 or len(weights) != len(positions):
        raise ValueError(
            f"weights must be (N, K) and positions (N, M, 3) with the same N, "
            f"got {weights.shape} and {positions.shape}"
        )
    design = np.column_stack([np.ones(len(weights)), weights])
    target = positions.reshape(len(positions), -1)
    coef, *_ = np.linalg.lstsq(design, target, rcond=None)
    resid = (target - design @ coef).reshape(positions.shape)
    return np.sqrt((resid**2).sum(axis=2).mean(axis=0))


@dataclass(frozen=True)
class PlannedTurn:
    """One turn of a dialog plan: who speaks when, with which label and intensity (0-1)."""

    start: float
    end: float
    speaker: str
    label: str
    intensity: float
    name: str


@dataclass(frozen=True)
class DialogPlan:
    """A dialog's name, theme, length in seconds and turns, before any frame is simulated."""

    name: str
    theme: str
    duration: float
    turns: tuple[PlannedTurn, ...]


@dataclass(frozen=True)
class DialogSpec:
    """A dialog of a session configuration: its name and emotional theme."""

    name: str
    theme: str


@dataclass(frozen=True)
class SessionConfig:
    """How big a generated session is.

    Each dialog adds turns until its theme's label has ``quota_s`` seconds in
    the whole session so far (and the dialog is at least ``min_dialog_s``
    long), or until ``max_dialog_s``. With ``long_turns`` each dialog whose
    theme is one of the five expressions gets one turn of F, 25-30 s long,
    labelled with the theme: room for a 20 s test sequence inside one turn.
    """

    dialogs: tuple[DialogSpec, ...]
    quota_s: float = 185.0
    min_dialog_s: float = 120.0
    max_dialog_s: float = 420.0
    long_turns: bool = True


DEFAULT_CONFIG = SessionConfig(
    dialogs=(
        DialogSpec("Ses01F_impro01", "fru"),
        DialogSpec("Ses01F_impro02", "sad"),
        DialogSpec("Ses01F_impro03", "hap"),
        DialogSpec("Ses01F_impro04", "ang"),
        DialogSpec("Ses01F_script01_1", "neu"),
    )
)
"""The book's default session: five themed dialogs, each expression >= 185 s of labelled turns."""


def _rng(seed: int, dialog: int, stream: int) -> np.random.Generator:
    # One independent stream per (seed, dialog, purpose): 0 plan, 1 performance, 2 faults.
    return np.random.default_rng([seed, dialog, stream])


def plan_dialog(
    name: str,
    theme: str,
    rng: np.random.Generator,
    max_s: float,
    long_label: str | None = None,
    done: Callable[[dict[str, float], float], bool] | None = None,
) -> DialogPlan:
    """Plan the turns of one dialog.

    Turns alternate between F and M (now and then one speaker goes on after a
    pause), 1-14 s long (median 3.5 s), with 0.1-1 s gaps and occasional
    longer pauses. Turns are added until the next would end after ``max_s``,
    or until ``done(label_seconds, t)`` is true. ``long_label`` puts one
    25-30 s turn of F with that label 20 s or more into the dialog.
    """
    probs = _THEMES[theme]
    labels, p = list(probs), np.array(list(probs.values()))
    t = round(float(rng.uniform(0.5, 2.0)), 4)
    speaker = "F" if rng.random() < 0.5 else "M"
    label = labels[rng.choice(len(labels), p=p / p.sum())]
    counters = {"F": 0, "M": 0}
    seconds: dict[str, float] = {}
    turns: list[PlannedTurn] = []
    while True:
        if turns and rng.random() >= _P_SAME:
            label = labels[rng.choice(len(labels), p=p / p.sum())]
        dur = float(np.clip(rng.lognormal(np.log(3.5), 0.55), 1.0, 14.0))
        intensity = float(rng.uniform(0.55, 1.0))
        this_label, is_long = label, False
        if long_label is not None and speaker == "F" and t >= 20.0 and t + 31.0 < max_s:
            this_label, is_long, long_label = long_label, True, None
            dur, intensity = float(rng.uniform(25.0, 30.0)), 1.0
        end = round(t + dur, 4)
        stop = done is not None and long_label is None and not is_long and done(seconds, t)
        if end > max_s - 0.5 or stop:
            break
        turn_name = f"{name}_{speaker}{counters[speaker]:03d}"
        counters[speaker] += 1
        turns.append(PlannedTurn(t, end, speaker, this_label, intensity, turn_name))
        seconds[this_label] = seconds.get(this_label, 0.0) + end - t
        gap = rng.uniform(2.0, 4.0) if rng.random() < 0.07 else rng.uniform(0.1, 1.0)
        t = round(end + float(gap), 4)
        if rng.random() < 0.9:
            speaker = "M" if speaker == "F" else "F"
    duration = turns[-1].end + float(rng.uniform(1.0, 2.5)) if turns else max_s
    return DialogPlan(name, theme, min(max(duration, 1.0), max_s), tuple(turns))


def session_plan(
    seed: int = DEFAULT_SEED, config: SessionConfig = DEFAULT_CONFIG
) -> list[DialogPlan]:
    """The dialog plans of a session (cheap: no frames are simulated)."""
    totals: dict[str, float] = {}
    plans = []
    for k, spec in enumerate(config.dialogs):

        def done(seconds: dict[str, float], t: float, theme: str = spec.theme) -> bool:
            have = totals.get(theme, 0.0) + seconds.get(theme, 0.0)
            return t >= config.min_dialog_s and have >= config.quota_s

        long_label = spec.theme if config.long_turns and spec.theme in EXPRESSION_CODES else None
        rng = _rng(seed, k, 0)
        plan = plan_dialog(spec.name, spec.theme, rng, config.max_dialog_s, long_label, done)
        plans.append(plan)
        for turn in plan.turns:
            totals[turn.label] = totals.get(turn.label, 0.0) + turn.end - turn.start
    return plans


def _ramp_envelope(n_on: int, n_hold: int, n_off: int) -> np.ndarray:
    """0 -> 1 -> 0 with smoothstep ramps (zero slope at both ends of each ramp)."""
    up = np.linspace(0.0, 1.0, n_on + 1)[1:]
    down = np.linspace(1.0, 0.0, n_off + 1)[:-1]
    ramp = np.concatenate([up, np.ones(n_hold), down])
    return np.concatenate([[0.0], ramp * ramp * (3.0 - 2.0 * ramp), [0.0]])


def _stamp_max(layer: np.ndarray, col: int, start: int, values: np.ndarray) -> None:
    """layer[start:start+len(values), col] = max(itself, values), clipped to the array."""
    lo, hi = max(start, 0), min(start + len(values), len(layer))
    if hi > lo:
        seg = layer[lo:hi, col]
        np.maximum(seg, values[lo - start : hi - start], out=seg)


def _episodes(
    layer: np.ndarray,
    i0: int,
    i1: int,
    label: str,
    strength: float,
    rng: np.random.Generator,
    strong: bool = False,
) -> None:
    """Expression of ``label`` between frames i0 and i1 (ramps may spill over the ends).

    A faint tone of the label's main shapes lasts the whole turn (not for
    neutral); episodes of the label's typical shapes ride on it.
    """
    profile = _PROFILES.get(label, _PROFILES["oth"])
    seconds = (i1 - i0) / FPS
    rate = _EPISODE_RATE.get(label, 0.6) * strength
    if label not in _EPISODE_RATE:
        n_on, n_off = int(0.4 * FPS), int(0.6 * FPS)
        env = _ramp_envelope(n_on, max(i1 - i0 - n_on, 1), n_off)
        for shapes, chance, lo, hi in profile:
            if chance >= 0.5:
                for shape in shapes:
                    amp = 0.35 * strength * rng.uniform(lo, hi)
                    _stamp_max(layer, _B[shape], i0 - n_on // 2, amp * env)
    n = 1 + rng.poisson(rate * seconds) if rate > 0 else 0
    for e in range(n):
        length = rng.uniform(1.5, 6.0)
        start = i0 + int(rng.uniform(-0.3, max(seconds - 0.8, 0.0)) * FPS)
        n_on, n_off = int(rng.uniform(0.15, 0.5) * FPS), int(rng.uniform(0.25, 0.8) * FPS)
        n_hold = max(int(min(length, (i1 - start) / FPS + 0.5) * FPS) - n_on, 1)
        env = _ramp_envelope(n_on, n_hold, n_off)
        for shapes, chance, lo, hi in profile:
            # A strong turn opens with its label's main shapes at their extremes.
            full = strong and e == 0 and chance >= 0.5
            if not full and rng.random() >= chance:
                continue
            amp = hi if full else rng.uniform(lo, hi) * strength
            lean = rng.uniform(0.85, 1.0, len(shapes))
            lean[rng.integers(len(shapes))] = 1.0
            for shape, side in zip(shapes, lean, strict=True):
                _stamp_max(layer, _B[shape], start, amp * side * env)


def _speech(
    weights: np.ndarray, i0: int, i1: int, loudness: float, rng: np.random.Generator
) -> None:
    """Add syllable-rate jaw and lip motion between frames i0 and i1.

    Each syllable is one jaw cycle of 1/4-1/6 s shaped sin^2, with its own
    amplitude; a quarter of them also round the lips (mouth_narrow). Phrases
    of 3-14 syllables are separated by 1-3 silent cycles where the mouth rests.
    """
    seconds = (i1 - i0) / FPS
    n = int(seconds * 6.5) + 4
    dur = 1.0 / rng.uniform(4.0, 6.0, n)
    edges = np.concatenate([[0.1], 0.1 + np.cumsum(dur)])
    m = int(np.searchsorted(edges, seconds - 0.1, side="right")) - 1  # whole cycles in the turn
    if m <= 0:
        return
    amp = np.minimum(rng.uniform(0.06, 0.28, m) * loudness, 0.5)
    narrow = np.where(rng.random(m) < 0.25, rng.uniform(0.15, 0.45, m), 0.0)
    k = int(rng.integers(0, 2))
    while k < m:
        k += int(rng.integers(3, 15))
        pause = int(rng.integers(1, 4))
        amp[k : k + pause] = 0.0
        narrow[k : k + pause] = 0.0
        k += pause
    t = np.arange(i1 - i0) / FPS
    c = np.searchsorted(edges, t, side="right") - 1
    inside = (c >= 0) & (c < m)
    c = c[inside]
    pulse = np.sin(np.pi * (t[inside] - edges[c]) / dur[c]) ** 2
    frames = np.flatnonzero(inside) + i0
    weights[frames, _B["mouth_open"]] += amp[c] * pulse
    weights[frames, _B["mouth_narrow"]] += narrow[c] * pulse


def _blinks(eyes: np.ndarray, rng: np.random.Generator) -> None:
    """Blinks every few seconds (gamma intervals, mean 3.6 s) into ``eyes`` (T, 2: left, right).

    A blink closes in 70-100 ms, stays shut 2-5 frames and reopens in 130-220 ms;
    the second eye follows 1-2 frames later; one blink in five is incomplete.
    """
    t_total = len(eyes) / FPS
    n = int(t_total / 3.0) + 10
    times = np.cumsum(0.4 + rng.gamma(2.0, 1.6, n))
    times = times[times < t_total - 0.5]
    for t in times:
        env = _ramp_envelope(
            int(rng.uniform(0.07, 0.1) * FPS),
            int(rng.integers(2, 6)),
            int(rng.uniform(0.13, 0.22) * FPS),
        )
        depth = 1.0 if rng.random() < 0.8 else rng.uniform(0.5, 0.9)
        lead = int(rng.integers(2))
        lag = int(rng.integers(1, 3))
        start = int(t * FPS)
        _stamp_max(eyes, lead, start, depth * env)
        _stamp_max(eyes, 1 - lead, start + lag, depth * rng.uniform(0.9, 1.0) * env)


_SURPRISE_RATE = 0.03  # brief surprise reactions per second of any turn (about 2 a minute)


def _surprise(layer: np.ndarray, i0: int, i1: int, rng: np.random.Generator) -> None:
    """Brief surprise reactions between frames i0 and i1, whatever the turn's label.

    Real dialogs are full of short raised-brow, widened-eye moments that no
    turn label describes; without them the ``surprised`` shape would only move
    in the rare turns labelled ``sur``.
    """
    for t in i0 + rng.uniform(0, max(i1 - i0, 1), rng.poisson(_SURPRISE_RATE * (i1 - i0) / FPS)):
        on, hold, off = (int(rng.uniform(*r) * FPS) for r in ((0.2, 0.35), (0.2, 0.8), (0.3, 0.6)))
        env = _ramp_envelope(on, hold, off)
        amp = rng.uniform(0.3, 0.9)
        _stamp_max(layer, _B["surprised"], int(t), amp * env)
        for brow in _BROWS:
            _stamp_max(layer, _B[brow], int(t), 0.5 * amp * rng.uniform(0.85, 1.0) * env)


def performance_weights(plan: DialogPlan, rng: np.random.Generator) -> np.ndarray:
    """The actor F's true blendshape weights ``(T, 14)`` in [0, 1] for a dialog plan.

    F shows the label of her own turns (with speech and brow flashes); while M
    speaks she listens, showing her own last mood at about half the intensity
    and with the mouth nearly still; between turns the face relaxes to exactly 0.
    """
    n_frames = round(plan.duration * FPS)
    emotion = np.zeros((n_frames, len(BLENDSHAPES)))
    speech = np.zeros((n_frames, len(BLENDSHAPES)))
    flashes = np.zeros((n_frames, 2))  # left, right brow
    mood = plan.theme if plan.theme in _PROFILES else "neu"
    for turn in plan.turns:
        i0, i1 = int(turn.start * FPS), min(int(turn.end * FPS), n_frames)
        if turn.speaker == "F":
            mood = turn.label
            strong = turn.end - turn.start >= 24.0
            _episodes(emotion, i0, i1, turn.label, turn.intensity, rng, strong)
            _surprise(emotion, i0, i1, rng)
            _speech(speech, i0, i1, _LOUDNESS.get(turn.label, 1.0), rng)
            # Brow flashes stress words: about one every 5-6 s of speech, 0.3-0.8 s long.
            for t in i0 + rng.uniform(0, i1 - i0, rng.poisson(0.18 * (i1 - i0) / FPS)):
                on, hold, off = (
                    int(rng.uniform(*r) * FPS) for r in ((0.1, 0.2), (0.05, 0.3), (0.15, 0.3))
                )
                env = _ramp_envelope(on, hold, off)
                amp = rng.uniform(0.25, 0.6)
                _stamp_max(flashes, 0, int(t), amp * env)
                _stamp_max(flashes, 1, int(t), amp * rng.uniform(0.8, 1.0) * env)
        else:
            _episodes(emotion, i0, i1, mood, 0.6 * turn.intensity, rng)
            _surprise(emotion, i0, i1, rng)
            if rng.random() < 0.3:  # a short back-channel "mm-hm"
                j = i0 + int(rng.uniform(0, max(i1 - i0 - 60, 1)))
                _speech(speech, j, j + 60, 0.3, rng)
    eyes = emotion[:, [_B["left_eye_closed"], _B["right_eye_closed"]]]
    _blinks(eyes, rng)
    w = emotion + speech
    w[:, [_B["left_eye_closed"], _B["right_eye_closed"]]] = eyes
    brows = [_B["left_brow_up"], _B["right_brow_up"]]
    w[:, brows] = np.maximum(w[:, brows], flashes)
    return np.clip(w, 0.0, 1.0)


def _evaluations(
    label: str, rng: np.random.Generator
) -> tuple[float, float, float, tuple[str, ...]]:
    """(valence, arousal, dominance) and evaluator lines for a turn with consensus ``label``."""
    cats = list(_CATEGORY.values())
    if label == "xxx":  # no majority: three different opinions
        said = [cats[i] for i in rng.choice(len(cats), 3, replace=False)]
    else:
        said = [_CATEGORY[label]] * 3
        if rng.random() < 0.5:
            said[2] = cats[int(rng.integers(len(cats)))]
    evaluators = sorted(rng.choice([1, 2, 3, 4, 5], 3, replace=False).tolist())
    votes = [f"C-E{e}:\t{c};\t()" for e, c in zip(evaluators, said, strict=True)]
    ratings = np.round(np.array(_VAD[label]) + rng.normal(0, 0.6, (2, 3)))
    ratings = np.clip(ratings, 1, 5).astype(int)
    raters = sorted(rng.choice([1, 2, 3, 4], 2, replace=False).tolist())
    for e, (v, a, d) in zip(raters, ratings, strict=True):
        votes.append(f"A-E{e}:\tval {v}; act {a}; dom  {d};\t()")
    vad = ratings.mean(axis=0)
    return float(vad[0]), float(vad[1]), float(vad[2]), tuple(votes)


def plan_turns(plan: DialogPlan, rng: np.random.Generator) -> list[Turn]:
    """The plan's turns as :class:`~retarget_lib.iemocap.Turn` records with evaluator votes."""
    out = []
    for t in plan.turns:
        v, a, d, votes = _evaluations(t.label, rng)
        out.append(Turn(t.start, t.end, t.name, t.label, v, a, d, votes))
    return out


# ---------------------------------------------------------------------------
# 4. Sensor faults
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SensorFaults:
    """Rates and sizes of simulated sensor faults (per minute of recording).

    The numbers are judgement, not statistics of IEMOCAP: noise of 0.1-0.15 mm
    (each marker its own level; at 0.2 mm frame-to-frame noise alone would
    break the thesis's 0.5 mm rule in about 8 % of coordinate steps, at
    0.1-0.15 mm in 0.04-2 %), eyelid dropouts far more often than others
    (the format reference says they drop out most, sometimes for whole turns),
    and rare spikes, swaps and eyelid-below-cheek frames (thesis section 4.1).
    """

    noise_mm: tuple[float, float] = (0.1, 0.15)
    lid_gaps_per_min: float = 2.5
    lid_turn_loss: float = 0.08  # chance that one eyelid is lost for a whole turn of F
    gaps_per_min_per_marker: float = 0.05
    spikes_per_min: float = 1.5
    swaps_per_min: float = 0.4
    eyelid_below_per_min: float = 0.5  # per eye


DEFAULT_FAULTS = SensorFaults()
NOISE_ONLY = SensorFaults(
    lid_gaps_per_min=0.0, lid_turn_loss=0.0, gaps_per_min_per_marker=0.0,
    spikes_per_min=0.0, swaps_per_min=0.0, eyelid_below_per_min=0.0,
)  # fmt: skip
"""Sensor noise without gross faults, as for the calibration recording."""

_GROSS = np.array([i for i, n in enumerate(MARKERS[:53]) if n != "TNOSE"])  # faults hit these


def _swap_pairs(neutral: np.ndarray, within_mm: float = 15.0) -> np.ndarray:
    """Pairs of face markers close enough for the tracker to confuse them."""
    d = np.linalg.norm(neutral[_GROSS, None] - neutral[None, _GROSS], axis=-1)
    a, b = np.nonzero(np.triu(d < within_mm, k=1))
    return np.stack([_GROSS[a], _GROSS[b]], axis=1)


def apply_faults(
    clean: np.ndarray,
    faults: SensorFaults,
    rng: np.random.Generator,
    own_turns: Sequence[tuple[int, int]] = (),
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Measured positions from clean ones: ``(xyz, masks, noise_sigma)``.

    Order: swaps, spikes, noise, eyelid-below, gaps; each mask ``(T, 55)`` is
    cleared where a later gap hides the fault, so ``masks["gap"]`` is exactly
    where the data is NaN. ``own_turns`` (frame ranges of F's turns) are where
    a whole-turn eyelid loss can happen.
    """
    t_len = len(clean)
    minutes = t_len / FPS / 60.0
    xyz = clean.copy()
    masks = {k: np.zeros((t_len, len(MARKERS)), dtype=bool) for k in FAULT_KINDS}

    def events(rate: float) -> np.ndarray:
        return rng.integers(0, max(t_len, 1), rng.poisson(rate * minutes))

    pairs = _swap_pairs(clean[0] if t_len else neutral_layout())
    for s in events(faults.swaps_per_min):
        a, b = pairs[rng.integers(len(pairs))]
        e = min(s + int(rng.integers(2, 9)), t_len)
        xyz[s:e, [a, b]] = xyz[s:e, [b, a]]
        masks["swap"][s:e, [a, b]] = True
    for s in events(faults.spikes_per_min):
        m = _GROSS[rng.integers(len(_GROSS))]
        e = min(s + int(rng.integers(1, 4)), t_len)
        v = rng.normal(size=3)
        xyz[s:e, m] += v / np.linalg.norm(v) * rng.uniform(3.0, 12.0)
        masks["spike"][s:e, m] = True
    sigma = rng.uniform(*faults.noise_mm, len(MARKERS))
    xyz += rng.standard_normal(xyz.shape, dtype=np.float32) * sigma[:, None]
    for lid, cheek in EYELID_RULE:
        li, ci = MARKERS.index(lid), MARKERS.index(cheek)
        for s in events(faults.eyelid_below_per_min):
            e = min(s + int(rng.integers(1, 21)), t_len)
            xyz[s:e, li, 2] = xyz[s:e, ci, 2] - rng.uniform(1.5, 5.0)  # the lid found on the cheek
            masks["eyelid_below"][s:e, li] = True
    gap = masks["gap"]
    for lid in ("LLID", "RLID"):
        li = MARKERS.index(lid)
        for s in events(faults.lid_gaps_per_min):
            gap[s : s + int(np.clip(rng.lognormal(np.log(18), 1.0), 2, 360)), li] = True
    for i0, i1 in own_turns:
        if rng.random() < faults.lid_turn_loss:
            gap[i0:i1, marker_index(EYELID_RULE[int(rng.integers(2))][0])] = True
    for s in events(faults.gaps_per_min_per_marker * len(_GROSS)):
        gap[s : s + int(rng.integers(1, 31)), _GROSS[rng.integers(len(_GROSS))]] = True
    xyz[gap] = np.nan
    for kind in ("spike", "swap", "eyelid_below"):
        masks[kind] &= ~gap
    return xyz, masks, sigma


# ---------------------------------------------------------------------------
# Ground truth, simulation and sessions on disk
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """What a real recording lacks: true weights ``(T, 14)``, fault-free positions
    ``(T, 55, 3)`` mm, a ``(T, 55)`` mask per fault kind and the per-marker noise sigma (mm)."""

    weights: np.ndarray
    xyz: np.ndarray
    masks: dict[str, np.ndarray]
    noise_sigma: np.ndarray


def _record(
    weights: np.ndarray,
    model: ExpressionModel,
    faults: SensorFaults,
    rng: np.random.Generator,
    own_turns: Sequence[tuple[int, int]] = (),
) -> tuple[Mocap, GroundTruth]:
    clean = model.positions(weights)
    xyz, masks, sigma = apply_faults(clean, faults, rng, own_turns)
    n = len(weights)
    frame = np.arange(1, n + 1, dtype=np.int64)
    mocap = Mocap(frame=frame, time=(frame - 1) / FPS, xyz=xyz, names=MARKERS, fps=FPS)
    return mocap, GroundTruth(weights, clean, masks, sigma)


def simulate_dialog(
    plan: DialogPlan,
    seed: int,
    dialog: int = 0,
    *,
    model: ExpressionModel | None = None,
    faults: SensorFaults = DEFAULT_FAULTS,
) -> tuple[Mocap, GroundTruth, list[Turn]]:
    """Simulate a planned dialog in memory: measured motion, ground truth and labelled turns."""
    model = model or ExpressionModel()
    perf = _rng(seed, dialog, 1)
    weights = performance_weights(plan, perf)
    own = [(int(t.start * FPS), int(t.end * FPS)) for t in plan.turns if t.speaker == "F"]
    mocap, truth = _record(weights, model, faults, _rng(seed, dialog, 2), own)
    return mocap, truth, plan_turns(plan, perf)


def simulate(
    duration_s: float,
    seed: int = DEFAULT_SEED,
    *,
    theme: str = "mixed",
    name: str = "Ses01F_impro01",
    long_label: str | None = None,
    model: ExpressionModel | None = None,
    faults: SensorFaults = DEFAULT_FAULTS,
) -> tuple[Mocap, GroundTruth, list[Turn]]:
    """Simulate one dialog of ``duration_s`` seconds in memory, without writing anything.

    ``theme`` is one of the five codes or ``"mixed"`` (all labels);
    ``long_label`` asks for one 25-30 s turn of F with that label.
    """
    plan = plan_dialog(name, theme, _rng(seed, 0, 0), float(duration_s), long_label)
    plan = DialogPlan(plan.name, plan.theme, float(duration_s), plan.turns)
    return simulate_dialog(plan, seed, 0, model=model, faults=faults)


def calibration_weights(
    hold_s: float = 1.0, ramp_s: float = 0.3, rest_s: float = 0.4
) -> tuple[np.ndarray, dict[str, list[int]]]:
    """Weights of the calibration take and each pose's held frames (1-based, inclusive).

    Neutral is held first for ``hold_s + 0.5`` s; then each blendshape ramps to
    1, holds ``hold_s``, ramps back and rests ``rest_s``.
    """
    n_hold, n_ramp, n_rest = (round(s * FPS) for s in (hold_s, ramp_s, rest_s))
    first = n_hold + int(0.5 * FPS)
    per = 2 * n_ramp + n_hold + n_rest
    w = np.zeros((first + per * len(BLENDSHAPES), len(BLENDSHAPES)))
    poses = {"neutral": [1, first]}
    env = _ramp_envelope(n_ramp - 1, n_hold, n_ramp - 1)
    for k, shape in enumerate(BLENDSHAPES):
        s = first + k * per
        w[s : s + len(env), k] = env
        poses[shape] = [s + n_ramp + 1, s + n_ramp + n_hold]
    return w, poses


def _save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """numpy's .npz format with fixed timestamps, so equal arrays give equal bytes."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key, value in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


def write_ground_truth(path: str | Path, truth: GroundTruth) -> Path:
    """Write ``truth`` as an ``.npz`` that :func:`load_ground_truth` reads (same bytes for same data).

    Positions are stored as float32 offsets from the neutral layout (exact
    zeros at rest compress well; float32 is exact to about 1e-5 mm here), masks
    as packed bits.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    neutral = neutral_layout()
    arrays = {
        "weights": truth.weights,
        "offset": (truth.xyz - neutral).astype(np.float32),
        "neutral": neutral,
        "noise_sigma": truth.noise_sigma,
        **{f"mask_{k}": np.packbits(v, axis=0) for k, v in truth.masks.items()},
    }
    _save_npz(path, arrays)
    return path


def load_ground_truth(root: str | Path, dialog: str) -> GroundTruth:
    """The ground truth of ``dialog`` (or ``"calibration"``) of a generated session."""
    with np.load(Path(root) / "ground_truth" / f"{dialog}.npz") as z:
        weights = z["weights"]
        xyz = z["offset"].astype(np.float64) + z["neutral"]
        n = len(weights)
        masks = {
            k: np.unpackbits(z[f"mask_{k}"], axis=0, count=n).astype(bool) for k in FAULT_KINDS
        }
        return GroundTruth(weights, xyz, masks, z["noise_sigma"])


def generate_session(
    root: str | Path, seed: int = DEFAULT_SEED, config: SessionConfig = DEFAULT_CONFIG
) -> Path:
    """Write a synthetic session under ``root`` and return ``root``.

    Layout: ``Session1/dialog/MOCAP_rotated/<dialog>.txt`` and
    ``Session1/dialog/EmoEvaluation/<dialog>.txt`` as in IEMOCAP;
    ``ground_truth/<dialog>.npz`` (see :func:`load_ground_truth`);
    ``calibration/calibration.txt`` (each blendshape held at weight 1, noise
    only) with ``calibration/poses.json`` (held frame range per pose, 1-based
    inclusive file frame numbers) and ``ground_truth/calibration.npz``.
    Motion files carry 4 decimals.
    """
    root = Path(root)
    dialog_dir = root / "Session1" / "dialog"
    truth_dir = root / "ground_truth"
    model = ExpressionModel()
    for k, plan in enumerate(session_plan(seed, config)):
        mocap, truth, turns = simulate_dialog(plan, seed, k, model=model)
        write_mocap(dialog_dir / "MOCAP_rotated" / f"{plan.name}.txt", mocap, decimals=4)
        write_emo_evaluation(dialog_dir / "EmoEvaluation" / f"{plan.name}.txt", turns)
        write_ground_truth(truth_dir / f"{plan.name}.npz", truth)
    weights, poses = calibration_weights()
    k = len(config.dialogs)
    mocap, truth = _record(weights, model, NOISE_ONLY, _rng(seed, k, 2))
    write_mocap(root / "calibration" / "calibration.txt", mocap, decimals=4)
    lines = [f"  {json.dumps(name)}: {json.dumps(rows)}" for name, rows in poses.items()]
    (root / "calibration" / "poses.json").write_text("{\n" + ",\n".join(lines) + "\n}\n")
    write_ground_truth(truth_dir / "calibration.npz", truth)
    return root


def load_calibration(root: str | Path) -> tuple[Mocap, dict[str, np.ndarray]]:
    """The calibration take of a session: its motion and, per pose, the row indices it holds.

    Returns the ``Mocap`` of ``calibration/calibration.txt`` and a dict from
    ``"neutral"`` and each blendshape name to the 0-based rows of that pose
    (read from ``poses.json``, whose ranges are 1-based inclusive frame numbers).
    """
    from .iemocap import read_mocap

    root = Path(root)
    mocap = read_mocap(root / "calibration" / "calibration.txt")
    ranges = json.loads((root / "calibration" / "poses.json").read_text())
    rows = {}
    for name, (first, last) in ranges.items():
        rows[name] = np.flatnonzero((mocap.frame >= first) & (mocap.frame <= last))
        if len(rows[name]) != last - first + 1:
            raise ValueError(
                f"{root / 'calibration' / 'poses.json'}: pose {name!r} names frames {first}-{last}, "
                f"which calibration.txt does not hold"
            )
    return mocap, rows


def generator_fingerprint() -> str:
    """A short hash of the code that produces a session (this module and all it imports).

    Part of the cache folder's name, so that any change to the generator, even
    one that forgot to bump :data:`SYNTH_FORMAT_VERSION`, builds a new session
    instead of reading a stale one.
    """
    from . import store

    return store.source_fingerprint(__name__.rsplit(".", 1)[1])[:10]


def session_name(seed: int = DEFAULT_SEED) -> str:
    """The cache folder's name of the session of ``seed`` that this code generates."""
    return f"synth-v{SYNTH_FORMAT_VERSION}-{generator_fingerprint()}-seed{seed}"


def default_session(seed: int = DEFAULT_SEED) -> Path:
    """The root of the book's default session, generated (about 20 s) on first use.

    It lies in the ``synth`` folder of the local cache
    (:func:`retarget_lib.store.cache_dir`), named by :func:`session_name`.
    Generation writes into a temporary sibling and renames it into place, so
    an interrupted run never leaves a half-written session behind. Sessions
    of other generators are left alone (another checkout may use them);
    ``scripts/prune_cache.py`` deletes those unused for a while.
    """
    from . import store

    final = store.cache_dir("synth") / session_name(seed)
    if final.is_dir():
        store.touch(final)
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
    try:
        generate_session(tmp, seed)
        os.rename(tmp, final)
    except OSError:
        if not final.is_dir():  # not a lost race with another process: a real failure
            raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final
