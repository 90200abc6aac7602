"""Time ``clean`` on 100 000 frames x 55 markers of realistic data against its 1 s target.

Run as ``python benchmarks/bench_clean.py``. The data is the project's
synthetic actor, ``synth.simulate`` with a fixed seed and the default sensor
faults: about 14 minutes of dialog at 120 frames a second, with measurement
noise, speech and blinks that break the 0.5 mm rule in a few percent of all
steps (hundreds of thousands of jump-rule runs), NaN gaps, spikes, swaps and
eyelids below their cheeks. The baseline is ``clean_reference``, the
per-value specification of the three rules that a user without ``clean``
would write: it runs on the same 100 000 frames (in seconds, so nothing is
extrapolated), the two results are compared value for value before any time
is reported, and both are warmed up once and timed ``--repeats`` times in
turn, best against best.
"""

from __future__ import annotations

import argparse

import numpy as np

from retarget_lib import synth
from retarget_lib.clean import clean, clean_reference
from retarget_lib.report import timed_in_turn

FRAMES = 100_000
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
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=FRAMES)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    xyz = realistic_mocap(args.frames)
    out, report = clean(xyz)
    ref, ref_report = clean_reference(xyz)
    same = np.array_equal(out, ref) and all(
        np.array_equal(getattr(report, mask), getattr(ref_report, mask))
        for mask in ("missing", "eyelid", "jump")
    )
    if not same:
        raise SystemExit("clean and clean_reference disagree: no time is reported")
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
    print("clean and clean_reference agree on every value and every rule's mask")
    best = timed_in_turn(
        {"clean": lambda: clean(xyz), "clean_reference": lambda: clean_reference(xyz)},
        args.repeats,
    )
    verdict = "ok" if best["clean"] <= TARGET_S else "TOO SLOW"
    print(
        f"clean: {best['clean']:.3f} s (target <= {TARGET_S:g} s; best of {args.repeats}, "
        f"in turn): {verdict}"
    )
    print(f"clean_reference, same frames: {best['clean_reference']:.2f} s")
    print(f"speed-up over clean_reference: {best['clean_reference'] / best['clean']:.0f}x")


if __name__ == "__main__":
    main()
