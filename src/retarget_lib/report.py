"""Small helpers for chapters and benchmarks: tables as Markdown, timings."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from IPython.display import Markdown

from .evaluate import paired_difference
from .markers import BLENDSHAPES

if TYPE_CHECKING:
    from .experiments import CVResult
    from .rnn import RNNConfig


def _cell(value: object, digits: int) -> str:
    if isinstance(value, bool) or value is None:
        return "" if value is None else str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return "–" if value != value else f"{value:,.{digits}f}"
    return str(value).replace("|", "\\|")


def markdown_table(
    header: Sequence[str],
    rows: Sequence[Sequence[object]],
    digits: int = 2,
    align: str | None = None,
) -> Markdown:
    """A Markdown table for a notebook cell: ints get thousands separators, floats ``digits`` decimals.

    ``align`` is one character per column (``l``, ``r`` or ``c``); by default
    the first column is left-aligned and the others right-aligned. NaN shows as a dash.
    """
    if any(len(r) != len(header) for r in rows):
        raise ValueError(f"every row needs {len(header)} cells, one per header: {list(header)}")
    align = align or "l" + "r" * (len(header) - 1)
    if len(align) != len(header) or set(align) - set("lrc"):
        raise ValueError(f"align must be {len(header)} characters of l, r, c; got {align!r}")
    rule = {"l": ":--", "r": "--:", "c": ":-:"}
    lines = [
        "| " + " | ".join(map(str, header)) + " |",
        "|" + "|".join(rule[a] for a in align) + "|",
        *("| " + " | ".join(_cell(v, digits) for v in r) + " |" for r in rows),
    ]
    return Markdown("\n".join(lines))


def best_time(fn: Callable[[], object], repeats: int = 5, *, warm_up: bool = True) -> float:
    """The fastest of ``repeats`` calls of ``fn``, in seconds (after one untimed call if ``warm_up``).

    The minimum is the usual estimate of a function's own cost: slower runs
    are slower because something else took the machine.
    """
    if repeats < 1:
        raise ValueError(f"best_time: repeats must be at least 1, got {repeats}")
    if warm_up:
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def timed_in_turn(
    functions: Mapping[str, Callable[[], object]], repeats: int = 3, *, warm_up: bool = True
) -> dict[str, float]:
    """The best of ``repeats`` timed calls of each function, the calls taken in turn.

    Every function is called once untimed first (imports, caches, the
    allocator; ``warm_up=False`` for a caller that warmed them up with a
    smaller task), then each round calls every function once, in the order
    given, so that a slower spell of the machine hits all of them alike.
    The same number of repeats for every side, best against best: what the
    benchmarks report.
    """
    if repeats < 1:
        raise ValueError(f"timed_in_turn: repeats must be at least 1, got {repeats}")
    for fn in functions.values() if warm_up else ():
        fn()
    best = dict.fromkeys(functions, float("inf"))
    for _ in range(repeats):
        for name, fn in functions.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def fold_table(
    columns: Mapping[str, Sequence[float]], corner: str = "", digits: int = 0
) -> Markdown:
    """The layout of the thesis's Tables 7 to 16: rows Fold 1-5 and Total, one column per setting.

    Each column is the five fold costs followed by their total, as
    :meth:`retarget_lib.experiments.CVResult.column` returns them and as the
    tables of :mod:`retarget_lib.thesis` store them.
    """
    names = list(columns)
    for n in names:
        if len(columns[n]) != 6:
            raise ValueError(
                f"fold_table: column {n!r} has {len(columns[n])} values; "
                "every column needs 6 values (folds 1-5 and the total)"
            )
    rows = [[f"Fold {k + 1}", *(float(columns[n][k]) for n in names)] for k in range(5)]
    rows.append(["Total", *(float(columns[n][5]) for n in names)])
    return markdown_table([corner, *names], rows, digits=digits)


_Folds = Sequence[float]


def paired_table(
    ours: Mapping[str, tuple[_Folds, _Folds]],
    thesis: Mapping[str, tuple[_Folds, _Folds]] | None = None,
    corner: str = "setting vs base",
) -> Markdown:
    """Each comparison's change of the mean fold cost (%), paired t and folds better, side by side.

    ``ours`` (and ``thesis``, with the same keys, when given) maps a row name
    to ``(setting, base)`` fold costs; only the first five values of each are
    used, so table columns with their total can be passed as they are. See
    :func:`retarget_lib.evaluate.paired_difference`.
    """

    def cells(pair: tuple[_Folds, _Folds]) -> list[object]:
        a, b = (list(map(float, x))[:5] for x in pair)
        d = paired_difference(a, b)
        return [100 * d.mean / (sum(b) / len(b)), d.t, d.wins]

    if thesis is not None and set(thesis) != set(ours):
        raise ValueError(
            f"paired_table: thesis rows {sorted(thesis)} differ from ours {sorted(ours)}"
        )
    header = [corner, "this book: change (%)", "paired t", "folds better"]
    if thesis is not None:
        header += ["thesis: change (%)", "paired t", "folds better"]
    rows = [
        [name, *cells(pair), *(cells(thesis[name]) if thesis is not None else [])]
        for name, pair in ours.items()
    ]
    return markdown_table(header, rows, digits=1)


def achieved_rate(result: CVResult) -> float:
    """Floating-point operations per second of the matrix products in ``result``'s training."""
    from .experiments import FOLDS, training_flops  # torch: loaded only when asked for

    if result.train_s <= 0:
        raise ValueError("achieved_rate: the result has no training time (train_s <= 0)")
    return FOLDS * training_flops(result.config) / result.train_s


def paper_hours(config: RNNConfig, result: CVResult) -> float:
    """Hours this machine would need for ``config`` in the ``paper`` profile, from ``result``'s speed.

    ``config`` is the experiment at the thesis's sizes; the estimate trains
    all 14 blendshapes in five folds at the rate :func:`achieved_rate` that
    ``result``, a run of the same experiment at a smaller profile, achieved
    (counting the matrix products, :func:`retarget_lib.experiments.training_flops`).
    Small models waste more of their time outside the products than large
    ones, so this errs on the slow side.
    """
    from .experiments import training_flops

    if result.train_s <= 0:
        raise ValueError("paper_hours: the result has no training time (train_s <= 0)")
    full = replace(config, blendshapes=BLENDSHAPES)
    return training_flops(full) / training_flops(result.config) * result.train_s / 3600


def loss_fall(result: CVResult, until: int | None = None, share: float = 0.2) -> float:
    """How fast the first stage's training loss still falls, per 1000 iterations.

    A straight line is fitted to ``result.first_loss`` over the last ``share``
    of the iterations up to ``until`` (default: the end of training); the
    result is minus its slope, so a positive number means the loss is still
    falling there.
    """
    loss = np.asarray(result.first_loss, dtype=float)
    iterations = (np.arange(len(loss)) + 1) * result.loss_every
    end = iterations[-1] if until is None else until
    chosen = (iterations > (1 - share) * end) & (iterations <= end)
    if chosen.sum() < 2:
        raise ValueError(
            f"loss_fall: fewer than 2 loss entries between {(1 - share) * end:.0f} and {end} iterations"
        )
    return float(-1000 * np.polyfit(iterations[chosen], loss[chosen], 1)[0])
