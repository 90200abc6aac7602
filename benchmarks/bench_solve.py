"""Benchmark: the exact blendshape solve on 100 000 frames.

Target (issue 3): at most 2 s for 100 000 frames, at least 100 times faster
than calling ``scipy.optimize.lsq_linear(method="bvls")`` frame by frame (the
solver a user would pick for a bounded least-squares problem), and never a
cost above BVLS's by more than 1e-9 relative. The frames are the cleaned face
markers of the book's session and the rig is the book's
(``data.book_rig``).

BVLS runs on every frame: it takes well under a minute, so nothing is
extrapolated. The two answers are compared, frame by frame, before any time
is reported. Each side is warmed up once and timed ``--repeats`` times, in
turn; the best of each is reported. Run: ``python benchmarks/bench_solve.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import lsq_linear

from retarget_lib import data
from retarget_lib.clean import clean
from retarget_lib.report import timed_in_turn
from retarget_lib.solve import fit_cost, solve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    session = data.book_session()
    rig = data.book_rig(session)
    frames = np.concatenate([clean(d.mocap)[0].face for d in session])[: args.frames]
    if np.isnan(frames).any():
        raise SystemExit("the cleaned frames hold NaN; BVLS here takes complete frames")
    offsets = frames.reshape(len(frames), -1) - rig.neutral.reshape(-1)

    def bvls() -> np.ndarray:
        return np.array([lsq_linear(rig.basis, b, bounds=(0, 1), method="bvls").x for b in offsets])

    weights, reference = solve(frames, rig), bvls()
    ours_cost, their_cost = fit_cost(frames, rig, weights), fit_cost(frames, rig, reference)
    excess = (ours_cost - their_cost) / np.maximum(their_cost, 1e-300)
    if excess.max() > 1e-9:
        raise SystemExit(
            f"the solve's cost exceeds BVLS's by {excess.max():.1e} relative on some frame"
        )
    best = timed_in_turn({"solve": lambda: solve(frames, rig), "bvls": bvls}, args.repeats)
    t0 = time.perf_counter()
    climbed = solve(frames, rig, "hill_climb")
    climb_time = time.perf_counter() - t0
    kind = "scanned" if data.is_scanned(session.root) else "procedural"
    print(f"frames: {len(frames)} (the cleaned book session, {kind} actor; the book's rig)")
    print(f"largest relative cost above BVLS, over all {len(frames)} frames: {excess.max():.1e} "
          "(target <= 1e-9)")  # fmt: skip
    print(f"solve exact: {best['solve']:.2f} s (target <= 2 s; best of {args.repeats}, in turn)")
    print(
        f"lsq_linear bvls, frame by frame over the same {len(frames)} frames: {best['bvls']:.1f} s"
    )
    print(
        f"speed-up over lsq_linear: {best['bvls'] / best['solve']:.0f}x (target >= 100x; best against best)"
    )
    gap = np.median(fit_cost(frames, rig, climbed) / ours_cost - 1)
    print(
        f"hill climber (once): {climb_time:.2f} s; median cost {100 * gap:.2f} % above the optimum"
    )


if __name__ == "__main__":
    main()
