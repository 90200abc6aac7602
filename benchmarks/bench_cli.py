"""Benchmark: ``retarget solve`` of a 10-minute capture (72,000 frames), C3D to CSV and ``.glb``.

Target: at most 10 s on the project's machine, rendering excluded, with the
exact solve. The capture is the first 72,000 frames of the book's session
written as a C3D file. The command runs in this process (``cli.main``), so
Python's start-up is left out; it reads the file, removes head motion,
cleans, builds the rig, solves every frame and writes both files.

Beside it, the time to only *read* the same file with the pure-Python ``c3d``
package, the reader a user might reach for first. Both readers' markers are
compared before any time is reported (on the first 65,535 frames: the ``c3d``
package, like ``ezc3d``, stops where the C3D header's 16-bit frame count
ends; ``retarget_lib.capture`` reads the rest from the data block). Each side is run once to warm up, then
three times in turn; the best of each is reported.

Run: ``python benchmarks/bench_cli.py`` (``--frames`` to change the length,
``--shapes arkit`` for the 53 ARKit-style controls, which the target does not cover).
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from retarget_lib import cli, data
from retarget_lib.capture import read_capture
from retarget_lib.export import write_c3d
from retarget_lib.iemocap import Mocap

TARGET_S = 10.0


def _take(frames: int) -> Mocap:
    """The first ``frames`` frames of the book's session, dialogs end to end."""
    pieces = []
    for d in data.book_session():
        pieces.append(d.mocap.xyz)
        if sum(len(p) for p in pieces) >= frames:
            break
    xyz = np.concatenate(pieces)[:frames]
    if len(xyz) < frames:
        raise SystemExit(f"the session holds only {len(xyz)} frames")
    frame = np.arange(1, frames + 1, dtype=np.int64)
    return Mocap(frame, (frame - 1) / 120.0, xyz)


def _read_with_c3d(path: Path) -> np.ndarray:
    import c3d

    with path.open("rb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found in file."
        reader = c3d.Reader(handle)
        return np.array([points[:, :3] for _, points, _ in reader.read_frames()])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=72_000)
    parser.add_argument("--shapes", choices=cli.SHAPES, default="thesis",
                        help="the shapes solved for (the target is for the thesis's 14)")  # fmt: skip
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        capture = write_c3d(folder / "take.c3d", _take(args.frames))
        ours = read_capture(capture).xyz
        theirs = _read_with_c3d(capture)  # the c3d package stops at the header's 65,535 frames
        ours = ours[: len(theirs)]
        ok = np.isfinite(ours).all(axis=2)
        diff = float(np.abs(ours[ok] - theirs[ok]).max())
        if diff > 1e-3:
            raise SystemExit(f"the two C3D readers disagree by {diff:.3g} mm")
        argv = [
            "solve",
            str(capture),
            "-o",
            str(folder / "take.csv"),
            "-o",
            str(folder / "take.glb"),
            "--shapes",
            args.shapes,
            "-q",
        ]

        def solve() -> None:
            if cli.main(argv) != 0:
                raise SystemExit("retarget solve failed")

        def read() -> None:
            _read_with_c3d(capture)

        solve()  # warm-up
        read()
        best = {"solve": float("inf"), "read": float("inf")}
        for _ in range(3):
            for name, fn in (("solve", solve), ("read", read)):
                t0 = time.perf_counter()
                fn()
                best[name] = min(best[name], time.perf_counter() - t0)
        sizes = {p.suffix: p.stat().st_size / 1e6 for p in folder.glob("take.*")}
    print(f"capture: {args.frames} frames ({args.frames / 120 / 60:.1f} min), C3D {sizes['.c3d']:.0f} MB; "
          f"the two readers agree to {diff:.1e} mm")  # fmt: skip
    print(f"retarget solve --shapes {args.shapes} -> CSV ({sizes['.csv']:.1f} MB) and .glb ({sizes['.glb']:.1f} MB), best of 3: "
          f"{best['solve']:.2f} s (target <= {TARGET_S:g} s, {TARGET_S / best['solve']:.1f}x headroom)")  # fmt: skip
    print(f"baseline, only reading the file with the c3d package (its first 65,535 frames), best of 3: "
          f"{best['read']:.2f} s")  # fmt: skip
    print(
        f"ratio: the whole retarget takes {best['solve'] / best['read']:.2f}x the c3d package's read alone"
    )


if __name__ == "__main__":
    main()
