"""Sessions of the scanned actors, in IEMOCAP's layout, with two kinds of ground truth.

Ten actors (:func:`retarget_lib.synth.scan.actor`: Session1 to Session5, a
female and a male in each) perform dialogs planned with IEMOCAP's statistics
(:mod:`retarget_lib.synth.controls`). Each dialog is simulated as:

1. the actor's 53 control curves for the plan;
2. the 55 markers on the moving skin (:meth:`ScannedActor.positions`);
3. the sensor faults of :mod:`retarget_lib.synth.faults`, as for the procedural actor;
4. the ground truth: the control curves, the fault-free markers, the fault
   masks, and the **14 thesis weights that explain the fault-free face
   markers best**: the exact box-constrained least-squares solve
   (:func:`retarget_lib.solve.solve`) on the actor's own linear rig, whose
   neutral is her face at rest and whose deltas are the marker displacements
   of the :data:`~retarget_lib.facekit.THESIS_MIX` combinations on her face.
   This is the mapping between the 53 controls and the 14 weights that the
   weight-error measures use. No rig a retargeter can build from the data is
   this rig, and no 14 weights reproduce every motion of 53 controls.

A session also holds a calibration take: each thesis blendshape's control
combination held at weight 1, as for the procedural actor.

:func:`scanned_session` writes a session once into the local cache and
returns its root; sessions are generated only when asked for.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import facekit
from ..iemocap import Mocap, Turn, write_emo_evaluation, write_mocap
from ..markers import FACE_MARKERS, MARKERS
from ..rig import Rig
from .controls import ActorStyle, performance_controls, plan_iemocap_dialog
from .episodes import FPS
from .faults import DEFAULT_FAULTS, NOISE_ONLY, SensorFaults, apply_faults
from .performance import DEFAULT_SEED, DialogPlan, plan_turns
from .scan import ACTOR_SEED, GENDERS, ScannedActor, actor
from .session import (
    GroundTruth,
    cached_session,
    calibration_weights,
    write_calibration,
    write_ground_truth,
)

SCANNED_FORMAT_VERSION = 2
"""Bumped whenever the scanned sessions' output changes."""

PAPER_DIALOGS = 14
"""Dialogs per actor in IEMOCAP (7 improvisations, 7 scripted), and in the thesis's session."""

DIALOG_S = (200.0, 340.0)
"""Range of dialog lengths (s): 4.5 minutes on average, so 14 dialogs last about an hour."""


def dialog_names(session: int, gender: str, n: int = PAPER_DIALOGS) -> tuple[str, ...]:
    """IEMOCAP's names of an actor's first ``n`` dialogs, improvisations and scripts alternating."""
    if not 1 <= n <= PAPER_DIALOGS:
        raise ValueError(f"n must be 1 to {PAPER_DIALOGS} dialogs, got {n}")
    stem = f"Ses{session:02d}{gender}"
    impro = [f"{stem}_impro{i:02d}" for i in range(1, 8)]
    script = [
        f"{stem}_script{a:02d}_{b}"
        for a, b in ((1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (3, 1), (3, 2))
    ]
    both = [name for pair in zip(impro, script, strict=True) for name in pair]
    return tuple(both[:n])


def _rng(seed: int, session: int, gender: str, dialog: int, stream: int) -> np.random.Generator:
    # One stream per (seed, actor, dialog, purpose): 0 plan, 1 performance, 2 faults.
    return np.random.default_rng([seed, session, GENDERS.index(gender), dialog, stream])


def style(session: int, gender: str) -> ActorStyle:
    """The actor's style (the same for every seed: it is part of who the actor is)."""
    return ActorStyle.draw(np.random.default_rng([ACTOR_SEED, session, GENDERS.index(gender), 1]))


def true_rig(who: ScannedActor) -> Rig:
    """The actor's own linear rig of the 14 thesis shapes: what the ground-truth weights solve."""
    n = len(FACE_MARKERS)
    return Rig(who.neutral()[:n], who.thesis_deltas())


def _record(
    who: ScannedActor,
    controls: np.ndarray,
    faults: SensorFaults,
    rng: np.random.Generator,
    own_turns: list[tuple[int, int]],
) -> tuple[Mocap, GroundTruth]:
    from ..solve import solve

    clean = who.positions(controls)
    xyz, masks, sigma = apply_faults(clean, faults, rng, own_turns)
    weights = solve(clean[:, : len(FACE_MARKERS)], true_rig(who))
    frame = np.arange(1, len(controls) + 1, dtype=np.int64)
    mocap = Mocap(frame=frame, time=(frame - 1) / FPS, xyz=xyz, names=MARKERS, fps=FPS)
    return mocap, GroundTruth(weights, clean, masks, sigma, controls)


def simulate_dialog(
    plan: DialogPlan,
    session: int = 1,
    gender: str = "F",
    seed: int = DEFAULT_SEED,
    dialog: int = 0,
    faults: SensorFaults = DEFAULT_FAULTS,
) -> tuple[Mocap, GroundTruth, list[Turn]]:
    """Simulate a planned dialog of a scanned actor in memory: motion, ground truth, turns."""
    who = actor(session, gender)
    perf = _rng(seed, session, gender, dialog, 1)
    controls = performance_controls(plan, perf, style(session, gender), gender)
    own = [(int(t.start * FPS), int(t.end * FPS)) for t in plan.turns if t.speaker == gender]
    mocap, truth = _record(who, controls, faults, _rng(seed, session, gender, dialog, 2), own)
    return mocap, truth, plan_turns(plan, perf)


def session_plans(
    session: int = 1, gender: str = "F", dialogs: int = PAPER_DIALOGS, seed: int = DEFAULT_SEED
) -> list[DialogPlan]:
    """The dialog plans of an actor's session (cheap: no frames are simulated)."""
    plans = []
    for k, name in enumerate(dialog_names(session, gender, dialogs)):
        rng = _rng(seed, session, gender, k, 0)
        plans.append(plan_iemocap_dialog(name, rng, float(rng.uniform(*DIALOG_S)), gender))
    return plans


@dataclass(frozen=True)
class ScannedSession:
    """Which scanned session: the actor (session 1-5, gender), how many dialogs, the seed."""

    session: int = 1
    gender: str = "F"
    dialogs: int = PAPER_DIALOGS
    seed: int = DEFAULT_SEED

    @property
    def name(self) -> str:
        """The cache folder's name (format, code and model fingerprints, actor, dialogs, seed)."""
        return f"{name_prefix()}Ses{self.session:02d}{self.gender}-{self.dialogs}d-seed{self.seed}"


def name_prefix() -> str:
    """The start of the names of the scanned sessions this code writes (format, code, model)."""
    from .. import cache

    code = cache.derived_fingerprint(__name__.split(".", 1)[1])[:10]
    model = cache.digest(facekit.ASSET.read_bytes())[:8]
    return f"scan-v{SCANNED_FORMAT_VERSION}-{code}-{model}-"


def generate(root: str | Path, which: ScannedSession = ScannedSession()) -> Path:
    """Write a scanned actor's session under ``root`` in IEMOCAP's layout, and return ``root``.

    The layout is that of :func:`retarget_lib.synth.generate_session`, with
    the actor's session folder (``Session<k>``) and dialog names.
    """
    root = Path(root)
    s, g = which.session, which.gender
    dialog_dir = root / f"Session{s}" / "dialog"
    who = actor(s, g)
    for k, plan in enumerate(session_plans(s, g, which.dialogs, which.seed)):
        mocap, truth, turns = simulate_dialog(plan, s, g, which.seed, k)
        write_mocap(dialog_dir / "MOCAP_rotated" / f"{plan.name}.txt", mocap, decimals=4)
        write_emo_evaluation(dialog_dir / "EmoEvaluation" / f"{plan.name}.txt", turns)
        write_ground_truth(root / "ground_truth" / f"{plan.name}.npz", truth, who.neutral())
    (root / "actor.json").write_text(
        json.dumps({"actor": "scan", "session": s, "gender": g, "dialogs": which.dialogs,
                    "seed": which.seed}, indent=1) + "\n"
    )  # fmt: skip
    weights, poses = calibration_weights()
    controls = np.clip(weights @ facekit.thesis_mix_matrix(), 0.0, 1.0)
    rng = _rng(which.seed, s, g, PAPER_DIALOGS, 2)
    mocap, truth = _record(who, controls, NOISE_ONLY, rng, [])
    write_calibration(root, mocap, truth, poses, who.neutral())
    return root


def scanned_session(which: ScannedSession = ScannedSession()) -> Path:
    """The root of a scanned session, generated into the local cache on first use."""
    return cached_session(which.name, lambda tmp: generate(tmp, which))
