"""Benchmark: training the RNN's many small LSTM classifiers as one stack, and inference.

Targets (issue 5): training throughput at least 3 times that of a loop over
independent ``torch.nn.LSTM`` models of the same sizes trained one after
another (the thesis's way), with the achieved GFLOP/s beside a torch matrix
product measured in the same run; inference for 12 000 frames and all 14
blendshapes in at most 1 s.

Workloads: ``book``, the first-stage models of one cross-validation run of
section 5.3.1 at the book profile (5 folds x 14 blendshapes, 32 hidden
units, batch 100, 2 time steps, all 159 inputs); ``paper``, the first stage
of one fold of the thesis's best setup (14 blendshapes x 2 sides, 700 units,
2 cells, batch 200). The loop trains every one of the workload's models, as
the stack does. Both sides are first trained for a few warm-up iterations
from the same starting weights, and their trained weights compared (the loop
must do the stack's work: the same models on the same mini-batches); then
each side is timed on the full iterations, best of the same number of
repeats taken in turn (:func:`retarget_lib.report.timed_in_turn`). Both sides run with the allocator that training sets up
(:func:`~retarget_lib.rnn.batched.keep_freed_memory`, which acts on the whole
process): it is switched on before anything is timed, so the loop is not
timed with glibc's defaults on one side and without them on the other.
Run: ``python benchmarks/bench_rnn.py [--paper]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import torch

from retarget_lib import experiments, report
from retarget_lib.rnn import RNNConfig, RNNRetargeter
from retarget_lib.rnn.batched import (
    ModelSpec,
    StackedLSTM,
    keep_freed_memory,
    train,
    train_one_by_one,
    window_flops,
)


def matmul_gflops(size: int = 2048, repeats: int = 5) -> float:
    """GFLOP/s of a float32 ``size x size`` matrix product, the machine's reference."""
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    t0 = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * size**3 * repeats / (time.perf_counter() - t0) / 1e9


WARM_UP = 2
"""Iterations of the warm-up training whose weights the two sides compare."""


def _weight_difference(stack: StackedLSTM, loop: list[torch.nn.Module]) -> tuple[float, float]:
    """The median and the largest absolute difference between the stack's and the loop's weights."""
    diffs = [
        (a - b).abs().flatten()
        for i, model in enumerate(loop)
        for a, b in zip(
            stack.export(i).state_dict().values(), model.state_dict().values(), strict=True
        )
    ]
    every = torch.cat(diffs)
    return float(every.median()), float(every.max())


def training(models: int, hidden: int, layers: int, batch: int, iterations: int, repeats: int) -> None:  # fmt: skip
    """Time the stack against the loop on one workload and print both."""
    rng = np.random.default_rng(0)
    n_frames, n_in, steps = 20_000, 159, 2
    feats = torch.from_numpy(
        np.hstack([rng.normal(size=(n_frames, n_in)), np.zeros((n_frames, 1))]).astype(np.float32)
    )
    specs = [
        ModelSpec(
            rng.choice(np.arange(5, n_frames), 8000),
            rng.integers(0, 11, 8000),
            11,
            np.array([-1, 0]),
            np.arange(n_in),
            seed=i,
        )
        for i in range(models)
    ]
    stack = StackedLSTM([n_in] * models, [11] * models, hidden, layers, seeds=list(range(models)))
    loop = [stack.export(i) for i in range(models)]
    train(stack, specs, feats, iterations=WARM_UP, batch=batch, progress=False)
    train_one_by_one(loop, specs, feats, iterations=WARM_UP, batch=batch)
    median, largest = _weight_difference(stack, loop)
    # float32 Adam: a gradient near 0 may take either sign on the two sides, so a few
    # weights differ by up to about the learning rate per step; other work (other
    # models or mini-batches) would move most of them apart
    if median > 1e-6:
        raise SystemExit(f"the loop's weights differ from the stack's (median {median:.2g})")
    best = report.timed_in_turn(
        {
            "stacked": lambda: train(
                stack, specs, feats, iterations=iterations, batch=batch, progress=False
            ),
            "loop": lambda: train_one_by_one(
                loop, specs, feats, iterations=iterations, batch=batch
            ),
        },
        repeats,
        warm_up=False,
    )
    stacked_s, loop_s = best["stacked"], best["loop"]
    flops = (
        3.0 * window_flops(n_in, hidden, layers, steps) * batch * iterations * models
    )  # + backward
    print(
        f"  {models} models, {hidden} units x {layers}, batch {batch}, {iterations} iterations: "
        f"stacked {stacked_s:.2f} s ({flops / stacked_s / 1e9:.1f} GFLOP/s), "
        f"loop of {models} nn.LSTM {loop_s:.2f} s ({flops / loop_s / 1e9:.1f} GFLOP/s); "
        f"best of {repeats}, after {WARM_UP} warm-up iterations whose weights agree "
        f"(median difference {median:.1g}, largest {largest:.1g})"
    )
    print(f"  throughput ratio stacked / loop: {loop_s / stacked_s:.1f}x (target >= 3x)")


def inference(config: RNNConfig, label: str) -> None:
    """Time predicting 12 000 frames for all 14 blendshapes with (untrained-size) models."""
    rng = np.random.default_rng(1)
    frames = rng.normal(0, 30, size=(12_000, 53, 3))
    weights = rng.uniform(size=(12_000, 14))
    tiny = replace(config, first_iterations=1, second_iterations=1)
    rnn = RNNRetargeter(tiny).fit(frames, weights, np.arange(20, 11_980, 7), progress=False)
    rnn.predict(frames[:500])
    best = report.timed_in_turn({"predict": lambda: rnn.predict(frames)}, 3, warm_up=False)
    print(f"  {label}: predicting 12 000 frames x 14 blendshapes took {best['predict']:.2f} s, best of 3 (target <= 1 s)")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--paper", action="store_true", help="also time the thesis-sized workload")
    args = parser.parse_args()
    torch.manual_seed(0)
    kept = keep_freed_memory()
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads; freed memory kept: {kept}"
    )
    print(f"reference: float32 2048 x 2048 matrix product {matmul_gflops():.1f} GFLOP/s")
    book = experiments.profile("book").scale(experiments.thesis_config())
    print("training, book workload (one cross-validation run of 5.3.1, first stage):")
    training(5 * 14, book.hidden, 1, book.first_batch, 100, repeats=3)
    if args.paper:
        print("training, paper workload (one fold of the best setup, first stage):")
        training(28, 700, 2, 200, 5, repeats=1)
    print("inference:")
    inference(book, "book profile, section 5.3.1 setup (LSTM)")
    best = experiments.thesis_config(direction="blstm", inputs="regions", layers=2, hidden=700)
    inference(
        experiments.profile("book").scale(best),
        "book profile, best setup (BLSTM, regions, 2 cells)",
    )
    if args.paper:
        inference(best, "paper sizes, best setup")


if __name__ == "__main__":
    main()
