"""Benchmark: configurations cross-validated together against one after another.

:func:`retarget_lib.experiments.cross_validate_many` trains a model that two
configurations hold only once: an LSTM's models are the backward models of
the BLSTM with the same settings, and runs that differ only in the first
stage's batch or iterations hold the same second-stage models. The baseline
is :func:`~retarget_lib.experiments.cross_validate` for each configuration
in turn, as the chapters called it before. Both train the book profile's
configurations on the book's session, without the result cache, and the
script checks that they score the same bit for bit.

``--grid steps`` is ``rnn_steps``' grid (LSTM, BLSTM and BLSTM with regions
at 2 to 6 time steps, 15 runs); ``--grid batch`` is ``rnn_batch``'s runs
that ``rnn_steps`` does not already hold (batches 10 and 50 at 2 to 6
steps, and the two constant-product runs). ``--steps`` keeps only some time
steps, for a shorter run. Both ways are warmed up on the grid's first
configuration and their scores compared before any timing; then each way
runs ``--repeats`` times, taking turns, and the best time of each is compared.

Run from the repository root: ``python benchmarks/bench_shared.py``.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from retarget_lib import experiments
from retarget_lib.report import timed_in_turn
from retarget_lib.rnn import RNNConfig


def grid(name: str, steps: tuple[int, ...]) -> dict[tuple, RNNConfig]:
    """The configurations of one chapter's grid, at the thesis's sizes."""
    subset = experiments.profile().ablation_blendshapes
    if name == "steps":
        variants = {"LSTM": {}, "BLSTM": {"direction": "blstm"},
                    "BLSTM, regions": {"direction": "blstm", "inputs": "regions"}}  # fmt: skip
        return {(v, s): experiments.thesis_config(steps=s, blendshapes=subset, **kw)
                for v, kw in variants.items() for s in steps}  # fmt: skip
    base = experiments.thesis_config(direction="blstm", inputs="regions", blendshapes=subset)
    out: dict[tuple, RNNConfig] = {
        (b, s): replace(base, first_batch=b, steps=s) for b in (20, 100) for s in steps
    }
    if 2 in steps:
        for b in (20, 100):
            iterations = base.first_iterations * 200 // b  # as many windows as batch 200
            out["constant", b] = replace(base, first_batch=b, first_iterations=iterations)
    return out


def _ways(setups: dict[tuple, RNNConfig], run: experiments.RunData, scores: dict) -> dict:
    """The two ways of training ``setups``, as functions that keep their fold costs in ``scores``."""

    def together() -> None:
        results = experiments.cross_validate_many(setups, use_cache=False, run_data=run)
        scores["together"] = {k: r.folds for k, r in results.items()}

    def one_after_another() -> None:
        results = {k: experiments.cross_validate(c, use_cache=False, run_data=run)
                   for k, c in setups.items()}  # fmt: skip
        scores["one after another"] = {k: r.folds for k, r in results.items()}

    return {"one after another": one_after_another, "together": together}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", choices=("steps", "batch"), default="steps")
    parser.add_argument("--steps", type=int, nargs="+", default=[2, 3, 4, 5, 6])
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    setups = grid(args.grid, tuple(args.steps))
    run = experiments.book_data()
    scores: dict = {}
    # Warm-up on the grid's first configuration alone: the kernel, the
    # allocator and the imports are paid by neither side of the comparison.
    first = dict(list(setups.items())[:1])
    for warm in _ways(first, run, scores).values():
        warm()
    ways = _ways(setups, run, scores)
    ways["one after another"]()  # the scores first: no time is reported for a wrong answer
    ways["together"]()
    same = scores["together"] == scores["one after another"]
    if not same:
        raise SystemExit("the shared runs scored differently from the separate ones")
    best = timed_in_turn(ways, args.repeats, warm_up=False)
    print(f"{args.grid} grid, {len(setups)} configurations, time steps {args.steps}; "
          "the two ways score the same, bit for bit")  # fmt: skip
    for way, seconds in best.items():
        print(f"  {way:>17}: {seconds:6.1f} s (best of {args.repeats}, in turn)")
    print(f"  ratio: {best['one after another'] / best['together']:.2f}x")


if __name__ == "__main__":
    main()
