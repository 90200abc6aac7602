"""Benchmark: reading a 100 000-frame MOCAP_rotated file.

Target (issue 2): at most 3 s, and at least 5 times less than
``numpy.genfromtxt`` on the same file. Two baselines are timed beside
``read_mocap``:

* ``numpy.genfromtxt``, the reader the target names: a user with a text
  table of numbers and NaN might reach for it first;
* ``numpy.loadtxt``, the C parser ``read_mocap`` itself builds on (with the
  same arguments). The ratio to it is what ``read_mocap`` adds: the checks
  of every column and line, the marker order, the ``Mocap``. Most of the
  speed-up over ``genfromtxt`` is numpy's own difference between its two
  parsers, and this line says so.

All three read the same file and their numbers are compared before any time
is reported; each is warmed up once, then timed ``--repeats`` times in turn
(best of each). Run: ``python benchmarks/bench_read.py``. The file is written
once into a temporary folder (4 decimals, 1 % NaN markers).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from retarget_lib.iemocap import Mocap, read_mocap, write_mocap
from retarget_lib.report import timed_in_turn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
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
        sides = {
            "read_mocap": lambda: read_mocap(path),
            "loadtxt": lambda: np.loadtxt(
                path, dtype=np.float64, skiprows=2, ndmin=2, comments=None, encoding="latin-1"
            ),
            "genfromtxt": lambda: np.genfromtxt(path, skip_header=2),
        }
        ours = read_mocap(path).xyz.reshape(t, -1)
        for name in ("loadtxt", "genfromtxt"):
            theirs = sides[name]()[:, 2:]
            if not np.array_equal(ours, theirs, equal_nan=True):
                raise SystemExit(f"read_mocap and {name} read different numbers")
        best = timed_in_turn(sides, args.repeats)
    print(f"file: {t} frames, {size:.0f} MB; the three readers agree exactly")
    print(
        f"read_mocap: {best['read_mocap']:.2f} s (target <= 3 s; best of {args.repeats}, in turn)"
    )
    print(f"numpy.genfromtxt, same file: {best['genfromtxt']:.2f} s")
    print(f"numpy.loadtxt, the parser read_mocap builds on: {best['loadtxt']:.2f} s")
    print(
        f"speed-up over genfromtxt: {best['genfromtxt'] / best['read_mocap']:.1f}x (target >= 5x)"
    )
    print(f"against loadtxt: {best['loadtxt'] / best['read_mocap']:.2f}x its speed "
          "(the checks and the Mocap cost the difference)")  # fmt: skip


if __name__ == "__main__":
    main()
