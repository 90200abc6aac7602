"""Benchmark: the RNN's stacked LSTM against an earlier version of itself, and prediction's chunk size.

Baseline: ``retarget_lib/rnn/batched.py`` as it was at an earlier commit
(default ``23f3140``, the last one whose LSTM steps ran as torch operations
only; ``6c9e798`` is the last whose layer autograd recorded operation by
operation). It is read with ``git show`` and loaded as a module of its own,
so the versions run in this process, in turn, on the same data; each time
is the best of ``--repeats``. This version runs twice: with its compiled
gate arithmetic (:mod:`retarget_lib.rnn.kernel`) and with torch's
operations for the same steps ("torch steps").

* Training: ``train`` on stacks of the sizes the book's chapters use (40
  models, batch 100, 60 iterations).
* Prediction: a retargeter of the 5.3.1 and of the best setup at book sizes
  predicting 12 000 frames; the old version gets the same weights. The
  printed weight difference shows how far apart their predictions are
  (float32 rounding can move an argmax between neighbouring classes).
* Chunks: this version's prediction with its default chunks
  (``CHUNK_FLOATS``) against chunks of 2048 frames.

All versions run with the allocator that training sets up
(:func:`~retarget_lib.rnn.batched.keep_freed_memory`, which acts on the whole
process), switched on before anything is timed; what it gains by itself is
not in these ratios (it needs a process with glibc's defaults to compare).

Run from the repository root: ``python benchmarks/bench_rnn_versions.py [--against REV]``.
"""

from __future__ import annotations

import argparse
import copy
import functools
import subprocess
import sys
import time
import types
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from retarget_lib import experiments
from retarget_lib.rnn import RNNRetargeter, batched, kernel
from retarget_lib.rnn import model as rnn_model

ROOT = Path(__file__).resolve().parents[1]


def load_version(rev: str) -> types.ModuleType:
    """``retarget_lib.rnn.batched`` at commit ``rev``, as a separate module."""
    show = ["git", "show", f"{rev}:src/retarget_lib/rnn/batched.py"]
    source = subprocess.run(show, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    module = types.ModuleType(f"batched_{rev}")
    sys.modules[module.__name__] = module  # dataclasses look their module up there
    exec(compile(source, f"batched.py@{rev}", "exec"), module.__dict__)  # our own file, from git
    return module


def best_in_turn(repeats: int, runs: dict[str, Callable[[], object]]) -> dict[str, float]:
    """The shortest of ``repeats`` timed calls of each run, the runs taking turns.

    Taking turns spreads this machine's slow spells over all of them alike.
    """
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            t0 = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - t0)
    return {name: min(values) for name, values in times.items()}


def torch_steps(run: Callable[[], object]) -> Callable[[], object]:
    """``run`` with this version's LSTM steps as torch operations instead of the compiled kernel."""

    def wrapped() -> object:
        with kernel.torch_steps():
            return run()

    return wrapped


def ratios(times: dict[str, float]) -> str:
    """Each run's time and how many times faster than the previous version it ran."""
    base = times["previous"]
    return ", ".join(f"{name} {t:.2f} s ({base / t:.2f}x)" for name, t in times.items())


def train_once(module: types.ModuleType, shape: tuple, specs: list, feats: torch.Tensor) -> None:
    """Train a fresh stack of ``shape`` (input sizes, class counts, units, layers) with ``module``."""
    stack = module.StackedLSTM(*shape, seeds=list(range(len(specs))))
    module.train(stack, specs, feats, iterations=60, batch=100, progress=False)


def training(old: types.ModuleType, repeats: int) -> None:
    """Both versions' ``train`` on the same stacks and batches, in turn."""
    rng = np.random.default_rng(0)
    n_frames, n_in = 20_000, 159
    feats = torch.from_numpy(
        np.hstack([rng.normal(size=(n_frames, n_in)), np.zeros((n_frames, 1))]).astype(np.float32)
    )
    for models, steps, width, hidden, layers in [
        (40, 2, 159, 32, 1), (40, 6, 159, 32, 1), (40, 6, 24, 32, 1), (40, 2, 159, 56, 2), (40, 11, 159, 32, 1),
    ]:  # fmt: skip
        columns = [np.sort(rng.choice(n_in, width, replace=False)) for _ in range(models)]
        middles = [rng.choice(np.arange(12, n_frames - 12), 4000) for _ in range(models)]
        labels = [rng.integers(0, 11, 4000) for _ in range(models)]
        shape = ([width] * models, [11] * models, hidden, layers)
        runs = {}
        for name, module in (("previous", old), ("this", rnn_model.batched)):
            specs = [
                module.ModelSpec(middles[i], labels[i], 11, np.arange(1 - steps, 1), columns[i], i)
                for i in range(models)
            ]
            runs[name] = functools.partial(train_once, module, shape, specs, feats)
        runs["torch steps"] = torch_steps(runs["this"])
        times = best_in_turn(repeats, runs)
        print(
            f"  {models} models, {steps} steps, {width} inputs, {hidden} units x {layers}: {ratios(times)}"
        )


def predict_with(
    module: types.ModuleType, model: RNNRetargeter, frames: np.ndarray, chunk: int | None = None
) -> np.ndarray:
    """``model.predict(frames)`` through ``module``'s functions (and chunks of ``chunk`` frames)."""
    this = rnn_model.batched
    module = types.SimpleNamespace(**vars(module))  # a copy, so that patching leaves it alone
    if chunk is not None:
        module.probabilities = functools.partial(module.probabilities, chunk=chunk)
    rnn_model.batched = module
    try:
        return model.predict(frames)
    finally:
        rnn_model.batched = this


def prediction(old: types.ModuleType, repeats: int) -> None:
    """Both versions predicting 12 000 frames with the same trained weights; then chunk sizes."""
    rng = np.random.default_rng(1)
    frames = rng.normal(0, 30, size=(12_000, 53, 3))
    weights = rng.uniform(size=(12_000, 14))
    book = experiments.profile("book")
    best = experiments.thesis_config(direction="blstm", inputs="regions", layers=2, hidden=700)
    setups = {"5.3.1 setup": experiments.thesis_config(), "best setup": best}
    this = rnn_model.batched
    for label, config in setups.items():
        cfg = replace(book.scale(config), first_iterations=1, second_iterations=1)
        rnn = RNNRetargeter(cfg).fit(frames, weights, np.arange(20, 11_980, 7), progress=False)
        before = copy.copy(rnn)
        before.stacks = []
        for s in rnn.stacks:
            twin = old.StackedLSTM(s.in_dims, s.n_classes, s.hidden, s.layers, initialise=False)
            twin.load_state_dict(s.state_dict())
            before.stacks.append(twin.eval())
        out = {"previous": predict_with(old, before, frames), "this": rnn.predict(frames)}
        times = best_in_turn(
            repeats,
            {
                "previous": functools.partial(predict_with, old, before, frames),
                "this": functools.partial(rnn.predict, frames),
                "torch steps": torch_steps(functools.partial(rnn.predict, frames)),
                "chunks of 2048": functools.partial(predict_with, this, rnn, frames, 2048),
            },
        )
        big = times.pop("chunks of 2048")
        gap = np.nanmax(np.abs(out["previous"] - out["this"]))
        share = np.mean(np.abs(out["previous"] - out["this"]) > 0)
        print(
            f"  {label}: {ratios(times)}; weights that differ from the previous version's: "
            f"{100 * share:.3f} %, by at most {gap:g}; "
            f"chunks of 2048 frames {big:.2f} s, {big / times['this']:.2f}x the default"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--against", default="23f3140", help="commit of the baseline")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.manual_seed(0)
    kept = batched.keep_freed_memory()
    old = load_version(args.against)
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads; baseline: commit {args.against}; "
        f"freed memory kept: {kept}"
    )
    print("training (60 iterations, batch 100):")
    training(old, args.repeats)
    print("prediction (12 000 frames x 14 blendshapes):")
    prediction(old, args.repeats)


if __name__ == "__main__":
    main()
