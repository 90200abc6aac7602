"""Benchmark: training with freed memory kept for reuse against glibc's default allocator.

:func:`retarget_lib.rnn.batched.keep_freed_memory` changes how the whole
process allocates, so the two cannot take turns in one process: each run is
a fresh child process of this script, with ``RETARGET_MALLOC=system``
(the baseline: glibc's defaults) or without it (ours), the two alternating.
The workload is the size of ``rnn_steps``' largest configuration at the book
profile: a first stage of 40 models (4 blendshapes x 2 sides x 5 folds,
159 inputs, 6 time steps, 32 units, batch 100) and a second stage of 320
models at batch 50, as the runner stacks them. Each time is the best of
``--repeats``.

Run from the repository root: ``python benchmarks/bench_allocator.py``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np
import torch

from retarget_lib.rnn import batched


def workload(iterations: int) -> float:
    """Seconds to train both stages once (this process's allocator, whatever it is)."""
    rng = np.random.default_rng(0)
    n_frames, n_in, steps = 40_000, 159, 6
    feats = torch.from_numpy(
        np.hstack([rng.normal(size=(n_frames, n_in)), np.zeros((n_frames, 1))]).astype(np.float32)
    )
    t0 = time.perf_counter()
    for models, batch, its in ((40, 100, iterations), (320, 50, max(1, iterations // 8))):
        specs = [
            batched.ModelSpec(
                rng.choice(np.arange(steps, n_frames), 4000), rng.integers(0, 11, 4000), 11,
                np.arange(1 - steps, 1), np.arange(n_in), seed=i,
            )
            for i in range(models)
        ]  # fmt: skip
        stack = batched.StackedLSTM([n_in] * models, [11] * models, 32, seeds=list(range(models)))
        batched.train(stack, specs, feats, iterations=its, batch=batch, progress=False)
    return time.perf_counter() - t0


def child(env: dict[str, str], iterations: int) -> float:
    """One run in a fresh process with ``env``; its training seconds."""
    out = subprocess.run(
        [sys.executable, __file__, "--child", str(iterations)],
        env=env, check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    return float(out.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=120, help="first-stage iterations")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        kept = batched.keep_freed_memory()
        print(f"kept {kept} seconds {workload(args.child):.3f}")
        return
    plain = {k: v for k, v in os.environ.items() if k != batched.ENV_MALLOC}
    runs = {"glibc defaults": {**plain, batched.ENV_MALLOC: "system"}, "freed memory kept": plain}
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, env in runs.items():  # taking turns spreads the VM's slow spells over both
            times[name].append(child(env, args.iterations))
    best = {name: min(t) for name, t in times.items()}
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; best of {args.repeats}:")
    for name, t in best.items():
        print(f"  {name}: {t:.2f} s (all: {', '.join(f'{x:.2f}' for x in times[name])})")
    ratio = best["glibc defaults"] / best["freed memory kept"]
    print(f"  freed memory kept is {ratio:.2f}x as fast as glibc's defaults")


if __name__ == "__main__":
    main()
