"""Time ``clean`` on 100 000 frames x 55 markers against its 1 s target.

Run as ``python benchmarks/bench_clean.py``. The data is synthetic but shaped
like IEMOCAP: a face layout in mm, slow smooth motion with head sway, eyelids
above their cheek markers with blinks, measurement noise, NaN gaps (eyelids
most often) and single-frame spikes; the seed is fixed. ``clean_reference``,
the per-value specification, is the named baseline; it is timed on the first
2 000 frames and extrapolated linearly to 100 000 (its cost is linear in the
number of frames).
"""

from __future__ import annotations

import time

import numpy as np

from retarget_lib.clean import clean, clean_reference
from retarget_lib.markers import MARKERS, marker_index

FRAMES = 100_000
REFERENCE_FRAMES = 2_000
TARGET_S = 1.0
FPS = 120.0


def synthetic_mocap(frames: int = FRAMES, seed: int = 0) -> np.ndarray:
    """``(frames, 55, 3)`` mm of smooth facial motion with NaN gaps and spikes."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    base = rng.uniform(-60.0, 60.0, size=(len(MARKERS), 3))
    lids, cheeks = marker_index(["LLID", "RLID"]), marker_index(["LC8", "RC8"])
    base[lids, 2], base[cheeks, 2] = 44.0, 22.0
    xyz = np.repeat(base[None], frames, axis=0)
    # Head sway shared by all markers, plus each coordinate's own slow motion:
    # a few sines of 0.05-1.5 Hz and 0.2-2 mm, mostly under 0.2 mm per frame.
    for _ in range(3):
        xyz += (
            rng.uniform(0.5, 3.0, 3)
            * np.sin(
                2 * np.pi * rng.uniform(0.02, 0.3, 3) * t[:, None] + rng.uniform(0, 2 * np.pi, 3)
            )[:, None, :]
        )
    for _ in range(3):
        amplitude = rng.uniform(0.2, 2.0, (len(MARKERS), 3))
        frequency = rng.uniform(0.05, 1.5, (len(MARKERS), 3))
        phase = rng.uniform(0, 2 * np.pi, (len(MARKERS), 3))
        xyz += amplitude * np.sin(2 * np.pi * frequency * t[:, None, None] + phase)
    # Blinks: the lids drop 8 mm and come back within 0.2 s, about every 4 s.
    for start in rng.choice(frames - 30, size=frames // 480, replace=False):
        xyz[start : start + 24, lids, 2] -= 8.0 * np.sin(np.linspace(0, np.pi, 24))[:, None]
    xyz += rng.normal(0.0, 0.02, xyz.shape)
    # Spikes: 3 000 single values off by 2-20 mm.
    idx = tuple(rng.integers(0, n, 3_000) for n in xyz.shape)
    xyz[idx] += rng.choice([-1.0, 1.0], 3_000) * rng.uniform(2.0, 20.0, 3_000)
    # NaN gaps of whole triples, 1-240 frames; the eyelids drop out most.
    for _ in range(400):
        marker = rng.choice(lids) if rng.random() < 0.3 else rng.integers(len(MARKERS))
        start = rng.integers(frames)
        xyz[start : start + rng.integers(1, 241), marker] = np.nan
    return xyz


def best_of(runs: int, func, *args) -> float:
    """The fastest of ``runs`` calls, in seconds."""
    best = float("inf")
    for _ in range(runs):
        start = time.perf_counter()
        func(*args)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    xyz = synthetic_mocap()
    _, report = clean(xyz)
    changed = {rule: int(count.sum()) for rule, count in report.counts().items()}
    print(f"data: {FRAMES} frames x {len(MARKERS)} markers; marker-frames replaced: {changed}")
    fast = best_of(5, clean, xyz)
    verdict = "ok" if fast <= TARGET_S else "TOO SLOW"
    print(f"clean {FRAMES} frames: {fast:.3f} s (target <= {TARGET_S:g} s, best of 5): {verdict}")
    part = xyz[:REFERENCE_FRAMES]
    reference = best_of(1, clean_reference, part) * FRAMES / REFERENCE_FRAMES
    fast_part = best_of(5, clean, part)
    print(
        f"clean_reference (extrapolated from {REFERENCE_FRAMES} frames): {reference:.0f} s; "
        f"speed-up {reference / fast:.0f}x "
        f"(clean on the same {REFERENCE_FRAMES} frames: {fast_part * 1e3:.1f} ms)"
    )


if __name__ == "__main__":
    main()
