"""What both synthetic actors' performances are made of: envelopes, episodes and blinks.

The procedural actor (:mod:`retarget_lib.synth.performance`, 14 weights) and
the scanned actor (:mod:`retarget_lib.synth.controls`, 53 controls) both move
their face in episodes: a shape rises along a smooth ramp, holds, and falls,
and overlapping episodes of one shape take their maximum. Both blink in the
same way. The pieces they share live here, so that the two actors cannot
drift apart where they are meant to agree; where they deliberately differ
(how long an episode lasts, how near a turn's end it may start), each names
its own :class:`EpisodeTiming`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FPS = 120.0
"""The frame rate of both actors' recordings, IEMOCAP's."""


def ramp_envelope(n_on: int, n_hold: int, n_off: int) -> np.ndarray:
    """0 -> 1 -> 0 with smoothstep ramps (zero slope at both ends of each ramp)."""
    up = np.linspace(0.0, 1.0, n_on + 1)[1:]
    down = np.linspace(1.0, 0.0, n_off + 1)[:-1]
    ramp = np.concatenate([up, np.ones(n_hold), down])
    return np.concatenate([[0.0], ramp * ramp * (3.0 - 2.0 * ramp), [0.0]])


def stamp_max(layer: np.ndarray, col: int, start: int, values: np.ndarray) -> None:
    """layer[start:start+len(values), col] = max(itself, values), clipped to the array."""
    lo, hi = max(start, 0), min(start + len(values), len(layer))
    if hi > lo:
        seg = layer[lo:hi, col]
        np.maximum(seg, values[lo - start : hi - start], out=seg)


@dataclass(frozen=True)
class EpisodeTiming:
    """When one expression episode of a turn starts and how long it lasts.

    Attributes:
        length_s: the range its intended length is drawn from, seconds.
        latest_s: it starts at least this long before the turn's end (or at its start).
        overrun_s: its hold may run this far past the turn's end, seconds.
    """

    length_s: tuple[float, float]
    latest_s: float
    overrun_s: float


def episode(
    rng: np.random.Generator, i0: int, i1: int, timing: EpisodeTiming
) -> tuple[int, np.ndarray]:
    """The first frame and the envelope of one episode in the turn of frames ``i0`` to ``i1``.

    It starts up to 0.3 s before the turn, rises in 0.15-0.5 s, holds for its
    length (cut at the turn's end plus ``timing.overrun_s``) and falls in
    0.25-0.8 s, so its ramps may spill over the turn's ends.
    """
    seconds = (i1 - i0) / FPS
    length = rng.uniform(*timing.length_s)
    start = i0 + int(rng.uniform(-0.3, max(seconds - timing.latest_s, 0.0)) * FPS)
    n_on, n_off = int(rng.uniform(0.15, 0.5) * FPS), int(rng.uniform(0.25, 0.8) * FPS)
    n_hold = max(int(min(length, (i1 - start) / FPS + timing.overrun_s) * FPS) - n_on, 1)
    return start, ramp_envelope(n_on, n_hold, n_off)


def blinks(eyes: np.ndarray, rng: np.random.Generator, mean_gap_s: float = 3.6) -> None:
    """Blinks every few seconds (gamma intervals, mean ``mean_gap_s``) into ``eyes`` (T, 2: left, right).

    A blink closes in 70-100 ms, stays shut 2-5 frames and reopens in 130-220 ms;
    the second eye follows 1-2 frames later; one blink in five is incomplete.
    """
    t_total = len(eyes) / FPS
    n = int(t_total / 3.0 * (3.6 / mean_gap_s)) + 10
    times = np.cumsum(0.4 + rng.gamma(2.0, (mean_gap_s - 0.4) / 2.0, n))
    times = times[times < t_total - 0.5]
    for t in times:
        env = ramp_envelope(
            int(rng.uniform(0.07, 0.1) * FPS),
            int(rng.integers(2, 6)),
            int(rng.uniform(0.13, 0.22) * FPS),
        )
        depth = 1.0 if rng.random() < 0.8 else rng.uniform(0.5, 0.9)
        lead = int(rng.integers(2))
        lag = int(rng.integers(1, 3))
        start = int(t * FPS)
        stamp_max(eyes, lead, start, depth * env)
        stamp_max(eyes, 1 - lead, start + lag, depth * rng.uniform(0.9, 1.0) * env)
