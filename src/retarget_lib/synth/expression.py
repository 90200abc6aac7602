"""The procedural actor's expression model: 14 blendshape weights to marker positions.

:class:`ExpressionModel` is deliberately *not* the linear rig the thesis
solves with (neutral + weights @ deltas): weights first feed a few
muscle-like drivers that saturate when shapes stack, and the drivers move
markers along curves: the jaw rotates about a pivot near the ear, lip corners
slide on an arc around the face, the upper eyelid rotates over a spherical
eyeball, brows slide up a curved forehead, and some effects multiply (a
pucker damps a smile, a raised brow plus a knit lifts the inner brow). A
linear fit therefore leaves a real residual (:func:`linear_residual`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..markers import BLENDSHAPES, MARKERS, marker_index, neutral_layout

_B = {name: i for i, name in enumerate(BLENDSHAPES)}


def _m(*names: str) -> np.ndarray:
    return marker_index(list(names))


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
