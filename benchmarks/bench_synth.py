"""Benchmark: simulating one hour of the synthetic actor at 120 fps, and writing it.

Target: ``synth.simulate`` of one hour in memory in at most 20 s. Writing has
no target; it is timed because the default session is written once per cache.
Run: ``python benchmarks/bench_synth.py`` (``--seconds`` to change the length).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from retarget_lib import synth
from retarget_lib.iemocap import write_mocap

TARGET_S = 20.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=3600.0, help="simulated length")
    args = parser.parse_args()
    label = "1h" if args.seconds == 3600.0 else f"{args.seconds:g}s"
    target = TARGET_S * args.seconds / 3600.0

    t0 = time.perf_counter()
    mocap, truth, turns = synth.simulate(args.seconds, seed=0)
    sim = time.perf_counter() - t0
    print(f"frames: {len(mocap)}, turns: {len(turns)}")
    print(
        f"synth.simulate {label}: {sim:.1f} s (target <= {target:g} s, {target / sim:.1f}x headroom)"
    )

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = write_mocap(Path(tmp) / "Ses01F_impro01.txt", mocap, decimals=4)
        write = time.perf_counter() - t0
        size = path.stat().st_size / 1e6
        t0 = time.perf_counter()
        synth.write_ground_truth(Path(tmp) / "truth.npz", truth)
        save = time.perf_counter() - t0
        truth_mb = (Path(tmp) / "truth.npz").stat().st_size / 1e6
    print(f"write_mocap {label} (4 decimals, {size:.0f} MB): {write:.1f} s")
    print(f"ground truth {label} ({truth_mb:.0f} MB npz): {save:.1f} s")


if __name__ == "__main__":
    main()
