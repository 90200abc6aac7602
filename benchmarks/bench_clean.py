"""Time ``clean`` on 100 000 frames x 55 markers of realistic data against its 1 s target.

Run as ``python benchmarks/bench_clean.py``. The data is the project's
synthetic actor, ``synth.simulate`` with a fixed seed and the default sensor
faults: about 14 minutes of dialog at 120 frames a second, with measurement
noise, speech and blinks that break the 0.5 mm rule in a few percent of all
steps (hundreds of thousands of jump-rule runs), NaN gaps, spikes, swaps and
eyelids below their cheeks. ``clean_reference``, the per-value specification,
is the named baseline; it is timed on 3 000 frames from the middle of the
recording and extrapolated linearly to 100 000 (its cost is linear in the
number of frames).
"""

from __future__ import annotations

import argparse

import numpy as np

from retarget_lib import synth
from retarget_lib.clean import clean, clean_reference
from retarget_lib.report import best_time

FRAMES = 100_000
REFERENCE_FRAMES = 3_000
TARGET_S = 1.0
SEED = 0


def realistic_mocap(frames: int = FRAMES, seed: int = SEED) -> np.ndarray:
    """``(frames, 55, 3)`` mm of the synthetic actor, with the default sensor faults."""
    mocap, _, _ = synth.simulate(frames / synth.FPS + 1.0, seed)
    return mocap.xyz[:frames]


def jump_runs(jump: np.ndarray) -> int:
    """The number of stretches of consecutive jump-rejected values, over all series."""
    starts = jump.copy()
    starts[1:] &= ~jump[:-1]
    return int(starts.sum())


def main() -> None:
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args()
    xyz = realistic_mocap()
    _, report = clean(xyz)
    steps = np.abs(np.diff(xyz, axis=0))
    big = float(np.mean(steps[~np.isnan(steps)] >= report.max_step))
    print(
        f"data: {len(xyz)} frames x {xyz.shape[1]} markers of synth.simulate (seed {SEED}); "
        f"coordinate steps >= {report.max_step:g} mm: {big:.1%}"
    )
    changed = {rule: int(count.sum()) for rule, count in report.counts().items()}
    print(
        f"jump rule: {jump_runs(report.jump)} runs of rejected values "
        f"({int(report.jump.sum())} coordinate values); marker-frames replaced: {changed}"
    )
    fast = best_time(lambda: clean(xyz), 5, warm_up=False)
    verdict = "ok" if fast <= TARGET_S else "TOO SLOW"
    print(f"clean {len(xyz)} frames: {fast:.3f} s (target <= {TARGET_S:g} s, best of 5): {verdict}")
    middle = (len(xyz) - REFERENCE_FRAMES) // 2
    part = xyz[middle : middle + REFERENCE_FRAMES]
    reference = (
        best_time(lambda: clean_reference(part), 1, warm_up=False) * len(xyz) / REFERENCE_FRAMES
    )
    fast_part = best_time(lambda: clean(part), 5, warm_up=False)
    print(
        f"clean_reference (timed on {REFERENCE_FRAMES} frames, extrapolated to {len(xyz)}): "
        f"{reference:.0f} s; speed-up {reference / fast:.0f}x "
        f"(clean on the same {REFERENCE_FRAMES} frames: {fast_part * 1e3:.1f} ms)"
    )


if __name__ == "__main__":
    main()
