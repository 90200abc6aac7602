"""Diagrams drawn with matplotlib: the thesis's experiment pipeline (its Appendix A).

Boxes carry the thesis section they come from and the module of this library
that implements them, so the figure doubles as a map of the code.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch


@dataclass(frozen=True)
class Step:
    """One box of the pipeline: its label, where it sits, and its colour role."""

    key: str
    text: str
    x: float
    y: float
    role: str = "process"


PIPELINE_STEPS: tuple[Step, ...] = (
    Step("data", "motion capture\n(iemocap, synth)", 0.09, 0.80, "data"),
    Step("clean", "preprocessing\n§4.1 (clean)", 0.09, 0.45),
    Step("split", "hold out 20 s\nper expression\n(protocol)", 0.31, 0.80),
    Step("solve", "blendshape solve\n§5.1 (solve)", 0.31, 0.15),
    Step("rbf_set", "20 frames per\nexpression\n(protocol)", 0.53, 0.80),
    Step("rnn_set", "20 000 windows\nper expression\n(protocol)", 0.53, 0.45),
    Step("rbf", "RBFN\n§5.2 (rbf)", 0.75, 0.80, "model"),
    Step("rnn", "LSTM / BLSTM\n§5.3 (rnn)", 0.75, 0.45, "model"),
    Step("post", "post-processing\n§4.2 (rnn)", 0.75, 0.15),
    Step(
        "evaluate",
        "cost §6.1,\nrenders and\nsurvey §6.2\n(evaluate,\nrender)",
        0.925,
        0.47,
        "result",
    ),
)
"""The boxes of the pipeline figure, in reading order."""

PIPELINE_EDGES: tuple[tuple[str, str], ...] = (
    ("data", "clean"),
    ("clean", "split"),
    ("clean", "solve"),
    ("split", "rbf_set"),
    ("split", "rnn_set"),
    ("solve", "rbf_set"),
    ("solve", "rnn_set"),
    ("rbf_set", "rbf"),
    ("rnn_set", "rnn"),
    ("rnn", "post"),
    ("rbf", "evaluate"),
    ("post", "evaluate"),
)
"""Arrows of the pipeline figure: (from, to) keys of ``PIPELINE_STEPS``."""

_COLOURS = {"data": "#dbe9f6", "process": "#f2f2f2", "model": "#fde2c8", "result": "#d9f0d3"}


def pipeline_figure(width: float = 8.0, height: float = 4.4) -> Figure:
    """The experiment pipeline of the thesis's Appendix A as a matplotlib figure."""
    fig, ax = plt.subplots(figsize=(width, height))
    ax.set_xlim(0, 1.03)
    ax.set_ylim(0.02, 0.98)
    ax.axis("off")
    box_w, box_h = 0.15, 0.19
    where = {s.key: s for s in PIPELINE_STEPS}
    for s in PIPELINE_STEPS:
        ax.add_patch(
            FancyBboxPatch(
                (s.x - box_w / 2, s.y - box_h / 2),
                box_w,
                box_h,
                boxstyle="round,pad=0.01",
                facecolor=_COLOURS[s.role],
                edgecolor="#555555",
                linewidth=1.0,
                gid=f"step-{s.key}",
            )
        )
        ax.text(s.x, s.y, s.text, ha="center", va="center", fontsize=8.5)
    half_w, half_h = box_w / 2 + 0.015, box_h / 2 + 0.015
    for a, b in PIPELINE_EDGES:
        sa, sb = where[a], where[b]
        dx, dy = sb.x - sa.x, sb.y - sa.y
        # leave and enter each box at its border, not its centre
        t = min(half_w / abs(dx) if dx else float("inf"), half_h / abs(dy) if dy else float("inf"))
        ax.add_patch(
            FancyArrowPatch(
                (sa.x + t * dx, sa.y + t * dy),
                (sb.x - t * dx, sb.y - t * dy),
                arrowstyle="-|>",
                mutation_scale=10,
                color="#444444",
                linewidth=0.9,
                shrinkA=0,
                shrinkB=0,
                gid=f"edge-{a}-{b}",
            )
        )
    ax.set_title("Experiment pipeline (after the thesis's Appendix A, Figure 21)", fontsize=10)
    fig.tight_layout()
    return fig
