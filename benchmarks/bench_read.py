"""Benchmark: reading a 100 000-frame MOCAP_rotated file.

Target (issue 2): at most 3 s, and at least 5 times less than
``numpy.genfromtxt`` on the same file. Run: ``python benchmarks/bench_read.py``.
The file is written once into a temporary folder (4 decimals, 1 % NaN markers).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from retarget_lib.iemocap import Mocap, read_mocap, write_mocap
from retarget_lib.report import best_time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    t = args.frames
    xyz = rng.normal(0.0, 50.0, size=(t, 55, 3))
    xyz[rng.random((t, 55)) < 0.01] = np.nan
    mocap = Mocap(frame=np.arange(1, t + 1), time=np.arange(t) / 120.0, xyz=xyz)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_mocap(Path(tmp) / "bench.txt", mocap, decimals=4)
        size = path.stat().st_size / 1e6
        ours = best_time(lambda: read_mocap(path), args.repeats, warm_up=False)
        base = best_time(lambda: np.genfromtxt(path, skip_header=2), 1, warm_up=False)
        check = read_mocap(path)
        ref = np.genfromtxt(path, skip_header=2)
        assert np.array_equal(check.xyz.reshape(t, -1), ref[:, 2:], equal_nan=True)
    print(f"file: {t} frames, {size:.0f} MB")
    print(f"read_mocap {t} frames: {ours:.2f} s (target <= 3 s)")
    print(f"numpy.genfromtxt same file: {base:.2f} s")
    print(f"speed-up over genfromtxt: {base / ours:.1f}x (target >= 5x)")


if __name__ == "__main__":
    main()
