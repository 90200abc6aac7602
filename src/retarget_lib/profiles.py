"""The two profiles that size every experiment of section 5.3, and the thesis's own setup.

Chapters describe every experiment at the thesis's own sizes
(:func:`thesis_config`) and run it at the sizes of a profile, chosen with the
environment variable ``RETARGET_PROFILE``:

* ``book`` (the default) scales hidden units, iterations, batch sizes and the
  number of training windows down so that an ablation chapter executes in
  about two minutes on a 2-core CPU;
* ``paper`` runs the thesis's sizes unchanged (20 000 windows per expression,
  400 to 800 hidden units, 10 000 to 100 000 iterations): hours to days on a
  CPU, meant for a GPU (``device="cuda"``). An expression with fewer
  distinct windows in its pool gives all it has, with a warning
  (:attr:`Profile.windows_at_most`).

The ablations of sections 5.3.4 to 5.3.8 run grids of up to 20 BLSTM
configurations; in the ``book`` profile they train four of the 14
blendshapes (:data:`ABLATION_SUBSET`, one per kind of input) and score the
others at their solved weights. Each trained model is the same as in a run
of all 14 (its seed depends on its own blendshape only), so this measures
the same networks at about a third of the cost.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from .markers import BLENDSHAPES, input_features
from .rnn import RNNConfig
from .rnn.batched import window_flops
from .source import DIALOGS, ENV_PROFILE, profile_name


@dataclass(frozen=True)
class Profile:
    """How far a profile scales the thesis's sizes down (1 everywhere for ``paper``).

    Attributes:
        name: ``"book"`` or ``"paper"``.
        windows_per_expression: RNN training windows per expression (20 000 in the thesis).
        hidden: factor on hidden units.
        first_iterations, second_iterations: factors on each stage's iterations.
        batch: factor on both batch sizes.
        ablation_blendshapes: the blendshapes that the ablations of sections
            5.3.4 to 5.3.8 train (their grids are too large to train all 14
            in a chapter's time budget; ``paper`` trains all of them).
        windows_at_most: take every window of an expression whose pool
            holds fewer than ``windows_per_expression`` (with a warning that
            names it) instead of stopping with an error. ``paper`` needs it
            on the synthetic sessions: with IEMOCAP's label shares, an
            actor's rarest expression in an hour (for Session 1's woman,
            happy) holds fewer than 20 000 distinct 11-frame windows.
        dialogs: how many dialogs the scanned actor records under this profile
            (:data:`retarget_lib.source.DIALOGS`, where the data's side reads
            it without the networks' modules). It stays a field, and so part
            of every record's key, so that the results store's records keep
            their names.
    """

    name: str
    windows_per_expression: int
    hidden: float
    first_iterations: float
    second_iterations: float
    batch: float
    ablation_blendshapes: tuple[str, ...] = BLENDSHAPES
    windows_at_most: bool = False
    dialogs: int = DIALOGS["paper"]

    def scale(self, config: RNNConfig) -> RNNConfig:
        """``config`` (at the thesis's sizes) at this profile's sizes; rounded, at least 1."""

        def times(value: int, factor: float) -> int:
            return max(1, round(value * factor))

        return replace(
            config,
            hidden=times(config.hidden, self.hidden),
            first_iterations=times(config.first_iterations, self.first_iterations),
            second_iterations=times(config.second_iterations, self.second_iterations),
            first_batch=times(config.first_batch, self.batch),
            second_batch=times(config.second_batch, self.batch),
        )


ABLATION_SUBSET = ("smile", "mouth_open", "left_eye_closed", "left_brow_up")
"""Four blendshapes, one for each kind of input of Table 2: a whole-face
expression (all 53 markers), the mouth, the eyes and the brows."""

PROFILES: dict[str, Profile] = {
    "book": Profile("book", 1_000, hidden=0.08, first_iterations=0.03, second_iterations=0.04, batch=0.5,
                    ablation_blendshapes=ABLATION_SUBSET, dialogs=DIALOGS["book"]),
    "paper": Profile("paper", 20_000, hidden=1.0, first_iterations=1.0, second_iterations=1.0, batch=1.0,
                     windows_at_most=True),
}  # fmt: skip
"""The two profiles. ``book``: 400 hidden units become 32, 10 000 iterations 300, batch 200 100."""


def profile(name: str | None = None) -> Profile:
    """The profile called ``name``, or the one ``RETARGET_PROFILE`` names (default ``book``,
    :func:`retarget_lib.source.profile_name`)."""
    chosen = name or profile_name()
    if chosen not in PROFILES:
        raise ValueError(
            f"unknown profile {chosen!r} (from {ENV_PROFILE} or the argument); "
            f"expected one of {sorted(PROFILES)}"
        )
    return PROFILES[chosen]


def thesis_config(**changes: Any) -> RNNConfig:
    """Section 5.3.1's setup at the thesis's sizes (ceil, LSTM, 2 time steps, 400 units ...), changed."""
    return replace(RNNConfig(), **changes)


def training_flops(config: RNNConfig) -> float:
    """Floating-point operations to train one retargeter of ``config`` (forward and backward).

    Counts the LSTM's matrix products (3 times the forward products, for the
    backward pass) of every first-stage model and of ten second-stage models
    per blendshape and side (the thesis's count for the split schemes). With
    the thesis's best setup this gives about 4e16, the figure quoted for its
    19 h 38 min of training.
    """
    h = config.hidden
    sides = len(config.sides)
    bidirectional = config.direction == "bidirectional"

    def stage(iterations: int, batch: int) -> float:
        total = 0.0
        for b in config.blendshapes:
            d = len(input_features(b, config.inputs))
            window = window_flops(d, h, config.layers, config.steps, bidirectional=bidirectional)
            total += 3 * window * batch * iterations * sides
        return total

    first = stage(config.first_iterations, config.first_batch)
    second = (
        0.0
        if config.scheme == "basic"
        else 10 * stage(config.second_iterations, config.second_batch)
    )
    return first + second


def window_steps(config: RNNConfig) -> int:
    """Frames per training window: 11 as in the thesis, longer when the time steps need it."""
    return max(11, 2 * config.steps - 1)
