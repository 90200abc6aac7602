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
    Step("data", "motion capture\nIEMOCAP or synthetic\n(iemocap, synth)", 0.09, 0.80, "data"),
    Step("clean", "preprocessing §4.1\n(clean)", 0.09, 0.50),
    Step(
        "split",
        "hold out a 20 s test\nsequence per expression;\nthe rest trains (protocol)",
        0.30,
        0.80,
    ),
    Step("solve", "blendshape solve §5.1\ntraining targets\n(solve, rig)", 0.30, 0.20),
    Step("rbf_set", "RBFN set: 20 frames\nper expression\n(protocol)", 0.52, 0.80),
    Step("rnn_set", "RNN set: 20 000 windows\nof 11 frames per\nexpression (protocol)", 0.52, 0.50),
    Step("rbf", "RBFN §5.2\n(rbf)", 0.73, 0.80, "model"),
    Step("rnn", "LSTM / BLSTM §5.3\n(rnn)", 0.73, 0.50, "model"),
    Step("post", "post-processing §4.2\n(rnn)", 0.73, 0.20),
    Step("cost", "cost §6.1\n(evaluate)", 0.93, 0.65, "result"),
    Step(
        "render", "rendered characters\nand survey §6.2\n(render, evaluate)", 0.93, 0.28, "result"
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
    ("rbf", "cost"),
    ("post", "cost"),
    ("rbf", "render"),
    ("post", "render"),
)
"""Arrows of the pipeline figure: (from, to) keys of ``PIPELINE_STEPS``."""

_COLOURS = {"data": "#dbe9f6", "process": "#f2f2f2", "model": "#fde2c8", "result": "#d9f0d3"}


def pipeline_figure(width: float = 10.0, height: float = 5.2) -> Figure:
    """The experiment pipeline of the thesis's Appendix A as a matplotlib figure."""
    fig, ax = plt.subplots(figsize=(width, height))
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0.02, 0.98)
    ax.axis("off")
    box_w, box_h = 0.16, 0.17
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
        ax.text(s.x, s.y, s.text, ha="center", va="center", fontsize=8)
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
