"""A synthetic actor: the default data of the book, in IEMOCAP's file layout.

IEMOCAP is licence-restricted, so the book runs on a simulated recording of one
marker-wearing actor ("F") in dialogs with a partner ("M"). The simulation has
four parts, each a module of this package:

1. **Layout** (:mod:`retarget_lib.markers`). :func:`~retarget_lib.markers.neutral_layout` places the 55 markers in millimetres,
   nose tip at the origin, +X to the subject's left, +Y backwards, +Z up. The
   numbers follow the averaged real placements in the format reference,
   rounded and made exactly left/right symmetric.
2. **Expression model.** :class:`ExpressionModel` turns the thesis's 14
   blendshape weights into marker positions. It is deliberately *not* the
   linear rig the thesis solves with (neutral + weights @ deltas): weights
   first feed a few muscle-like drivers that saturate when shapes stack, and
   the drivers move markers along curves: the jaw rotates about a pivot near
   the ear, lip corners slide on an arc around the face, the upper eyelid
   rotates over a spherical eyeball, brows slide up a curved forehead, and
   some effects multiply (a pucker damps a smile, a raised brow plus a knit
   lifts the inner brow). A linear fit therefore leaves a real residual.
3. **Performance.** Dialogs of labelled turns (IEMOCAP consensus codes) drive
   the weights: expression episodes typical of each label with smooth ramps,
   syllable-rate mouth motion during F's own turns only, blinks of both eyes
   (the second eye a frame or two late, some incomplete), brow flashes while
   speaking and a damped "listening" face during M's turns. Weights rest at
   exactly 0 much of the time (about three values in four; in the thesis the
   solved training targets are 0 in 39 % of cases).
4. **Sensor faults.** Noise everywhere, then NaN gaps (eyelids most often,
   sometimes a whole turn), spikes, short swaps of neighbouring markers and
   eyelid markers reconstructed below their cheek marker.

:func:`generate_session` writes all of it in the IEMOCAP folder layout, with
the ground truth real data lacks (true weights, fault-free positions, fault
masks) kept apart under ``ground_truth/``, and a calibration recording of each
blendshape held at weight 1. :func:`default_session` builds the book's session
once and caches it. :func:`simulate` does the same in memory.

Where the synthetic actor differs from a real one, plainly:

* The face is a hand-made model, not a measured one: every number (pivot
  positions, travel in mm, saturation) is a plausible guess, and the actor
  moves only along the 14 blendshapes' drivers, so there is no motion the rig
  cannot express in principle (real faces have more). Head motion is absent,
  as in the rotated files, with no residual head-removal error.
* Emotion is shown by scripted episodes whose statistics we chose; labels are
  therefore more faithful to the face than human evaluators' labels are to a
  real actor, although the listening face during M's turns shows F's own mood,
  not M's label.
* Speech is a syllable rhythm, not phonetics; there is no audio.
* Fault rates and shapes imitate what the thesis and the format reference
  describe (section 4.1), not measured statistics of IEMOCAP.
"""

from __future__ import annotations

from .episodes import FPS
from .expression import ExpressionModel, linear_residual
from .faults import DEFAULT_FAULTS, FAULT_KINDS, NOISE_ONLY, SensorFaults, apply_faults
from .performance import (
    DEFAULT_CONFIG,
    DEFAULT_SEED,
    EXPRESSION_CODES,
    DialogPlan,
    DialogSpec,
    PlannedTurn,
    SessionConfig,
    performance_weights,
    plan_dialog,
    plan_turns,
    session_plan,
)
from .session import (
    SYNTH_FORMAT_VERSION,
    GroundTruth,
    calibration_weights,
    default_session,
    generate_session,
    generator_fingerprint,
    load_calibration,
    load_ground_truth,
    session_name,
    simulate,
    simulate_dialog,
    write_ground_truth,
)

__all__ = [
    "DEFAULT_CONFIG", "DEFAULT_FAULTS", "DEFAULT_SEED", "EXPRESSION_CODES", "FAULT_KINDS", "FPS",
    "NOISE_ONLY", "SYNTH_FORMAT_VERSION", "DialogPlan", "DialogSpec", "ExpressionModel",
    "GroundTruth", "PlannedTurn", "SensorFaults", "SessionConfig", "apply_faults",
    "calibration_weights", "default_session", "generate_session", "generator_fingerprint",
    "linear_residual", "load_calibration", "load_ground_truth", "performance_weights",
    "plan_dialog", "plan_turns", "session_name", "session_plan", "simulate", "simulate_dialog",
    "write_ground_truth",
]  # fmt: skip
