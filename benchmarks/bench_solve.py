"""Benchmark: the exact blendshape solve on 100 000 frames.

Target (issue 3): at most 2 s for 100 000 frames, at least 100 times faster
than calling ``scipy.optimize.lsq_linear(method="bvls")`` frame by frame, and
never a cost above BVLS's by more than 1e-9 relative. Run:
``python benchmarks/bench_solve.py``. Frames are the cleaned synthetic
session's face markers; the rig is built from its calibration take.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import lsq_linear

from retarget_lib import data, synth
from retarget_lib.clean import clean
from retarget_lib.rig import Rig
from retarget_lib.solve import fit_cost, solve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--baseline-frames", type=int, default=2_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    root = data.session_root()
    calibration, poses = synth.load_calibration(root)
    rig = Rig.from_calibration(clean(calibration)[0], poses)
    faces = np.concatenate([clean(d.mocap)[0].face for d in data.book_session()])
    frames = faces[: args.frames]
    pick = np.random.default_rng(0).choice(len(frames), args.baseline_frames, replace=False)
    offsets = frames[pick].reshape(len(pick), -1) - rig.neutral.reshape(-1)
    # The two are timed in turn, each repeat one full solve and one slice of
    # the baseline, so that a slower spell of the machine hits both alike.
    ours_times, per_frame_times, ref = [], [], []
    for part in np.array_split(np.arange(len(pick)), args.repeats):
        t0 = time.perf_counter()
        weights = solve(frames, rig, "exact")
        ours_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref += [lsq_linear(rig.basis, offsets[i], bounds=(0, 1), method="bvls").x for i in part]
        per_frame_times.append((time.perf_counter() - t0) / len(part))
    ref = np.array(ref)
    ours, per_frame = min(ours_times), min(per_frame_times)
    baseline = per_frame * len(frames)
    ratios = np.array(per_frame_times) * len(frames) / np.array(ours_times)
    t0 = time.perf_counter()
    climbed = solve(frames, rig, "hill_climb")
    climb_time = time.perf_counter() - t0
    excess = (
        fit_cost(frames[pick], rig, weights[pick]) - fit_cost(frames[pick], rig, ref)
    ) / np.maximum(fit_cost(frames[pick], rig, ref), 1e-300)
    print(f"frames: {len(frames)} (cleaned synthetic session, rig from the calibration take)")
    print(f"solve exact {len(frames)} frames: {ours:.2f} s (target <= 2 s, best of {args.repeats})")
    print(
        f"lsq_linear bvls frame by frame: {1e3 * per_frame:.3f} ms a frame "
        f"(best of {args.repeats} slices of {len(pick)} frames), {baseline:.0f} s for {len(frames)}"
    )
    print(f"speed-up over lsq_linear: {baseline / ours:.0f}x (target >= 100x; best against best)")
    print(f"  repeat by repeat: {', '.join(f'{r:.0f}x' for r in ratios)}")
    print(f"largest relative cost above bvls on those frames: {excess.max():.1e} (target <= 1e-9)")
    gap = np.median(fit_cost(frames, rig, climbed) / fit_cost(frames, rig, weights) - 1)
    print(f"hill climber: {climb_time:.2f} s; median cost {100 * gap:.2f} % above the optimum")


if __name__ == "__main__":
    main()
