"""Section 6.1: the methods side by side on the five held-out test sequences.

:func:`thesis_retargeters` builds the two retargeters section 6 compares: the
RBFN on 100 random training frames and the final RNN of section 5.3.9 (from
:func:`retarget_lib.experiments.final_retargeter`, read from the results store);
:meth:`Retargeters.methods` gives them, with the solve, as functions of frames.
:func:`run_tests` runs each method (any function from frames ``(T, 53, 3)``
to weights ``(T, 14)``) on every test sequence of a split and times it.
The :class:`TestRun` it returns gives the thesis's Table 3 on the frames
every method predicted (:meth:`TestRun.cost_tables`), the percentages section
6.1 quotes (:func:`percent_more`), and the measures the cost cannot see
(:meth:`TestRun.quality`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from . import evaluate, experiments, protocol, thesis
from .markers import EXPRESSIONS
from .rbf import RBFN
from .rig import Rig
from .rnn import RNNConfig, postprocess
from .solve import solve

QUALITY_MEASURES: tuple[str, ...] = (
    "error",
    "jitter",
    "eye asynchrony",
    "plateau (frames)",
    "jumps > 0.1 (%)",
)
"""The columns of :meth:`TestRun.quality`; ``"error"`` only when true weights are given."""


@dataclass(frozen=True)
class Retargeters:
    """The two retargeters of section 6.

    Attributes:
        rbfn: the RBFN, fitted to ``rbfn_rows`` of the corpus and their solved weights.
        rbfn_rows: its training frames (20 random frames per expression).
        rbfn_train_s: seconds the fit took.
        final: the final RNN of section 5.3.9 with its training time.
    """

    rbfn: RBFN
    rbfn_rows: np.ndarray
    rbfn_train_s: float
    final: experiments.FinalModel

    def methods(self, rig: Rig) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
        """Frames to weights: ``solved`` (section 5.1), ``RBFN``, ``RNN`` (post-processed as
        section 4.2 prescribes, the output the thesis's videos show) and ``RNN, raw``.

        The RNN's raw weights on a test sequence are the ones its record keeps
        (:meth:`~retarget_lib.experiments.FinalModel.predict`), so they are the
        same on every machine; :meth:`recorded_seconds` gives the time the
        network took to predict them.
        """
        rnn = self.final
        return {
            "solved": lambda f: solve(f, rig),
            "RBFN": self.rbfn.predict,
            "RNN": lambda f: postprocess(rnn.predict(f)),
            "RNN, raw": rnn.predict,
        }

    def recorded_seconds(self) -> dict[str, float]:
        """Per method of :meth:`methods`, prediction time measured when its outputs were recorded."""
        return {"RNN": self.final.predict_s, "RNN, raw": self.final.predict_s}


def thesis_retargeters(
    run: experiments.RunData, split: protocol.Split, *, seed: int = 0
) -> Retargeters:
    """Fit the RBFN (random 100, ``seed``) on ``run``'s corpus and read (or train) the final RNN.

    ``split`` holds out the test sequences; the RNN uses the profile's
    windows of the same corpus (:func:`retarget_lib.experiments.final_retargeter`).
    """
    rbfn, rows, fit_s = thesis_rbfn(run, split, seed=seed)
    final = experiments.final_retargeter(RNNConfig(**thesis.BEST_SETUP), run_data=run)
    return Retargeters(rbfn, rows, fit_s, final)


def thesis_rbfn(
    run: experiments.RunData, split: protocol.Split, *, seed: int = 0
) -> tuple[RBFN, np.ndarray, float]:
    """The RBFN of section 6, fitted to 20 random training frames per expression (``seed``).

    Returns the network, its training rows of ``run.corpus`` and the seconds the fit took.
    """
    corpus = run.corpus
    rows = protocol.rbfn_frames(
        corpus, split, per_expression=thesis.RBFN_FRAMES_PER_EXPRESSION, seed=seed
    )
    t0 = time.perf_counter()
    rbfn = RBFN().fit(corpus.frames[rows], corpus.weights[rows])
    return rbfn, rows, time.perf_counter() - t0


@dataclass(frozen=True)
class TestRun:
    """Every method's weights on every test sequence.

    Attributes:
        frames: per expression, the sequence's cleaned face markers ``(T, 53, 3)``.
        weights: ``weights[method][expression]``, ``(T, 14)`` (NaN rows where a
            method gave no answer).
        seconds: per method, the time it took to predict all the sequences.
        keep: per expression, the frames every method predicted (section 6.1
            skips the others for all methods).
    """

    frames: dict[str, np.ndarray]
    weights: dict[str, dict[str, np.ndarray]]
    seconds: dict[str, float]
    keep: dict[str, np.ndarray]

    @property
    def methods(self) -> list[str]:
        """The methods' names, in the order given."""
        return list(self.weights)

    def kept(self, method: str) -> dict[str, np.ndarray]:
        """``method``'s weights on the kept frames of each sequence."""
        return {e: w[self.keep[e]] for e, w in self.weights[method].items()}

    def cost_tables(self, rig: Rig) -> dict[str, dict[str, dict[str, float]]]:
        """Table 3: ``tables[method][expression or "total"][region]``, on the kept frames."""
        frames = {e: f[self.keep[e]] for e, f in self.frames.items()}
        return {m: evaluate.cost_table(self.kept(m), frames, rig) for m in self.weights}

    def quality(self, truth: Mapping[str, np.ndarray] | None = None) -> dict[str, dict[str, float]]:
        """Per method, what the cost cannot see, pooled over the sequences' kept frames.

        * ``error``: mean absolute difference from ``truth`` (per expression,
          the true weights of the same frames), when given;
        * ``jitter``: mean absolute second difference (:func:`evaluate.jitter`),
          each sequence on its own, weighted by its length;
        * ``eye asynchrony``: mean of ``|left - right|`` eye-closed weight;
        * ``plateau (frames)`` and ``jumps > 0.1 (%)``: the stepwise look of a
          classifier (:func:`evaluate.plateau_length`, :func:`evaluate.jump_share`).

        All are means over the 14 blendshapes (the eye measure over frames).
        """
        if truth is not None and set(truth) != set(self.frames):
            raise ValueError(
                f"truth must cover the sequences {sorted(self.frames)}, got {sorted(truth)}"
            )
        measures: dict[str, Callable[[str, np.ndarray], float]] = {
            "jitter": lambda e, w: evaluate.jitter(w).mean(),
            "eye asynchrony": lambda e, w: np.abs(evaluate.eye_asymmetry(w)).mean(),
            "plateau (frames)": lambda e, w: evaluate.plateau_length(w).mean(),
            "jumps > 0.1 (%)": lambda e, w: 100 * evaluate.jump_share(w).mean(),
        }
        if truth is not None:
            measures = {
                "error": lambda e, w: evaluate.weight_error(w, truth[e][self.keep[e]]).mean(),
                **measures,
            }
        out = {}
        for m in self.weights:
            seqs = self.kept(m)
            lengths = [len(w) for w in seqs.values()]
            out[m] = {
                name: float(np.average([fn(e, w) for e, w in seqs.items()], weights=lengths))
                for name, fn in measures.items()
            }
        return out


def run_tests(
    corpus: protocol.Corpus,
    split: protocol.Split,
    methods: Mapping[str, Callable[[np.ndarray], np.ndarray]],
    recorded: Mapping[str, float] | None = None,
) -> TestRun:
    """Run and time each of ``methods`` on every test sequence of ``split``.

    ``recorded`` adds, per method, seconds spent before (a network's
    prediction of outputs that its record keeps) to the time measured here.
    """
    if not methods:
        raise ValueError("run_tests: give at least one method")
    frames = {e: corpus.frames[t.index] for e, t in split.tests.items()}
    weights, seconds = {}, {}
    for name, method in methods.items():
        t0 = time.perf_counter()
        weights[name] = {e: np.asarray(method(f), dtype=np.float64) for e, f in frames.items()}
        seconds[name] = time.perf_counter() - t0 + (recorded or {}).get(name, 0.0)
        for e, w in weights[name].items():
            if w.shape != (len(frames[e]), 14):
                raise ValueError(
                    f"run_tests: method {name!r} gave {w.shape} for the {e} sequence, "
                    f"expected ({len(frames[e])}, 14)"
                )
    keep = {e: evaluate.common_frames(*(weights[m][e] for m in methods)) for e in frames}
    return TestRun(frames, weights, seconds, keep)


def thesis_cost_tables() -> dict[str, dict[str, dict[str, float]]]:
    """The thesis's Table 3 in the layout of :meth:`TestRun.cost_tables`.

    ``tables[method][expression or "total"][region]`` for the RBFN and the
    RNN; the ``"total"`` row sums the five sequences, as
    :func:`~retarget_lib.cost.cost_table` does for measured costs.
    """
    tables = {}
    for method, regions in thesis.TABLE_3.items():
        rows = {
            e: {r: float(values[i]) for r, values in regions.items()}
            for i, e in enumerate(EXPRESSIONS)
        }
        rows["total"] = {r: sum(row[r] for row in rows.values()) for r in regions}
        tables[method] = rows
    return tables


def percent_more(
    base: Mapping[str, Mapping[str, float]], other: Mapping[str, Mapping[str, float]]
) -> dict[str, dict[str, float]]:
    """``100 * (other / base - 1)`` per row and region: how much more ``other`` costs.

    With the RBFN as ``base`` and the RNN as ``other`` these are the
    percentages of section 6.1 (negative: the RNN costs less).
    """
    if set(base) != set(other):
        raise ValueError(f"the tables have different rows: {sorted(base)} and {sorted(other)}")
    return {
        row: {r: 100.0 * (other[row][r] / base[row][r] - 1.0) for r in base[row]} for row in base
    }
