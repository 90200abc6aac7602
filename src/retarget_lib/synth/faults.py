"""Sensor faults: what a marker tracker does to clean positions.

Noise everywhere, then NaN gaps (eyelids most often, sometimes a whole turn),
spikes, short swaps of neighbouring markers and eyelid markers reconstructed
below their cheek marker.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..markers import EYELID_RULE, MARKERS, marker_index, neutral_layout
from .episodes import FPS

FAULT_KINDS: tuple[str, ...] = ("gap", "spike", "swap", "eyelid_below")
"""The gross sensor faults with a ground-truth mask (noise is on every value)."""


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
