"""Ground truth, in-memory simulation and sessions written in IEMOCAP's layout."""

from __future__ import annotations

import io
import json
import os
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..iemocap import Mocap, Turn, write_emo_evaluation, write_mocap
from ..markers import BLENDSHAPES, MARKERS, neutral_layout
from .episodes import FPS, ramp_envelope
from .expression import ExpressionModel
from .faults import DEFAULT_FAULTS, FAULT_KINDS, NOISE_ONLY, SensorFaults, apply_faults
from .performance import (
    DEFAULT_CONFIG,
    DEFAULT_SEED,
    DialogPlan,
    SessionConfig,
    dialog_rng,
    performance_weights,
    plan_dialog,
    plan_turns,
    session_plan,
)

SYNTH_FORMAT_VERSION = 2
"""Bumped whenever the generator's output changes, so caches of older output are not reused."""


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """What a real recording lacks: true weights ``(T, 14)``, fault-free positions
    ``(T, 55, 3)`` mm, a ``(T, 55)`` mask per fault kind and the per-marker noise sigma (mm).

    For the scanned actor also the 53 control curves ``(T, 53)`` that moved
    the face; its ``weights`` are then the 14 thesis weights that explain the
    fault-free markers best (see :mod:`retarget_lib.synth.scanned`).
    """

    weights: np.ndarray
    xyz: np.ndarray
    masks: dict[str, np.ndarray]
    noise_sigma: np.ndarray
    controls: np.ndarray | None = None


def _record(
    weights: np.ndarray,
    model: ExpressionModel,
    faults: SensorFaults,
    rng: np.random.Generator,
    own_turns: Sequence[tuple[int, int]] = (),
) -> tuple[Mocap, GroundTruth]:
    clean = model.positions(weights)
    xyz, masks, sigma = apply_faults(clean, faults, rng, own_turns)
    n = len(weights)
    frame = np.arange(1, n + 1, dtype=np.int64)
    mocap = Mocap(frame=frame, time=(frame - 1) / FPS, xyz=xyz, names=MARKERS, fps=FPS)
    return mocap, GroundTruth(weights, clean, masks, sigma)


def simulate_dialog(
    plan: DialogPlan,
    seed: int,
    dialog: int = 0,
    *,
    model: ExpressionModel | None = None,
    faults: SensorFaults = DEFAULT_FAULTS,
) -> tuple[Mocap, GroundTruth, list[Turn]]:
    """Simulate a planned dialog in memory: measured motion, ground truth and labelled turns."""
    model = model or ExpressionModel()
    perf = dialog_rng(seed, dialog, 1)
    weights = performance_weights(plan, perf)
    own = [(int(t.start * FPS), int(t.end * FPS)) for t in plan.turns if t.speaker == "F"]
    mocap, truth = _record(weights, model, faults, dialog_rng(seed, dialog, 2), own)
    return mocap, truth, plan_turns(plan, perf)


def simulate(
    duration_s: float,
    seed: int = DEFAULT_SEED,
    *,
    theme: str = "mixed",
    name: str = "Ses01F_impro01",
    long_label: str | None = None,
    model: ExpressionModel | None = None,
    faults: SensorFaults = DEFAULT_FAULTS,
) -> tuple[Mocap, GroundTruth, list[Turn]]:
    """Simulate one dialog of ``duration_s`` seconds in memory, without writing anything.

    ``theme`` is one of the five codes or ``"mixed"`` (all labels);
    ``long_label`` asks for one 25-30 s turn of F with that label.
    """
    plan = plan_dialog(name, theme, dialog_rng(seed, 0, 0), float(duration_s), long_label)
    plan = DialogPlan(plan.name, plan.theme, float(duration_s), plan.turns)
    return simulate_dialog(plan, seed, 0, model=model, faults=faults)


def calibration_weights(
    hold_s: float = 1.0, ramp_s: float = 0.3, rest_s: float = 0.4
) -> tuple[np.ndarray, dict[str, list[int]]]:
    """Weights of the calibration take and each pose's held frames (1-based, inclusive).

    Neutral is held first for ``hold_s + 0.5`` s; then each blendshape ramps to
    1, holds ``hold_s``, ramps back and rests ``rest_s``.
    """
    n_hold, n_ramp, n_rest = (round(s * FPS) for s in (hold_s, ramp_s, rest_s))
    first = n_hold + int(0.5 * FPS)
    per = 2 * n_ramp + n_hold + n_rest
    w = np.zeros((first + per * len(BLENDSHAPES), len(BLENDSHAPES)))
    poses = {"neutral": [1, first]}
    env = ramp_envelope(n_ramp - 1, n_hold, n_ramp - 1)
    for k, shape in enumerate(BLENDSHAPES):
        s = first + k * per
        w[s : s + len(env), k] = env
        poses[shape] = [s + n_ramp + 1, s + n_ramp + n_hold]
    return w, poses


def save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """numpy's .npz format with fixed timestamps, so equal arrays give equal bytes."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key, value in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


def write_ground_truth(
    path: str | Path, truth: GroundTruth, neutral: np.ndarray | None = None
) -> Path:
    """Write ``truth`` as an ``.npz`` that :func:`load_ground_truth` reads (same bytes for same data).

    Positions are stored as float32 offsets from ``neutral`` (default: the
    neutral layout; exact zeros at rest compress well; float32 is exact to
    about 1e-5 mm here), masks as packed bits, control curves as float32.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    neutral = neutral_layout() if neutral is None else neutral
    arrays = {
        "weights": truth.weights,
        "offset": (truth.xyz - neutral).astype(np.float32),
        "neutral": neutral,
        "noise_sigma": truth.noise_sigma,
        **{f"mask_{k}": np.packbits(v, axis=0) for k, v in truth.masks.items()},
    }
    if truth.controls is not None:
        arrays["controls"] = truth.controls.astype(np.float32)
    save_npz(path, arrays)
    return path


def load_ground_truth(root: str | Path, dialog: str) -> GroundTruth:
    """The ground truth of ``dialog`` (or ``"calibration"``) of a generated session."""
    with np.load(Path(root) / "ground_truth" / f"{dialog}.npz") as z:
        weights = z["weights"]
        xyz = z["offset"].astype(np.float64) + z["neutral"]
        n = len(weights)
        masks = {
            k: np.unpackbits(z[f"mask_{k}"], axis=0, count=n).astype(bool) for k in FAULT_KINDS
        }
        controls = z["controls"].astype(np.float64) if "controls" in z.files else None
        return GroundTruth(weights, xyz, masks, z["noise_sigma"], controls)


def generate_session(
    root: str | Path, seed: int = DEFAULT_SEED, config: SessionConfig = DEFAULT_CONFIG
) -> Path:
    """Write a synthetic session under ``root`` and return ``root``.

    Layout: ``Session1/dialog/MOCAP_rotated/<dialog>.txt`` and
    ``Session1/dialog/EmoEvaluation/<dialog>.txt`` as in IEMOCAP;
    ``ground_truth/<dialog>.npz`` (see :func:`load_ground_truth`);
    ``calibration/calibration.txt`` (each blendshape held at weight 1, noise
    only) with ``calibration/poses.json`` (held frame range per pose, 1-based
    inclusive file frame numbers) and ``ground_truth/calibration.npz``.
    Motion files carry 4 decimals.
    """
    root = Path(root)
    dialog_dir = root / "Session1" / "dialog"
    truth_dir = root / "ground_truth"
    model = ExpressionModel()
    for k, plan in enumerate(session_plan(seed, config)):
        mocap, truth, turns = simulate_dialog(plan, seed, k, model=model)
        write_mocap(dialog_dir / "MOCAP_rotated" / f"{plan.name}.txt", mocap, decimals=4)
        write_emo_evaluation(dialog_dir / "EmoEvaluation" / f"{plan.name}.txt", turns)
        write_ground_truth(truth_dir / f"{plan.name}.npz", truth)
    weights, poses = calibration_weights()
    k = len(config.dialogs)
    mocap, truth = _record(weights, model, NOISE_ONLY, dialog_rng(seed, k, 2))
    write_calibration(root, mocap, truth, poses)
    return root


def write_calibration(
    root: Path,
    mocap: Mocap,
    truth: GroundTruth,
    poses: dict[str, list[int]],
    neutral: np.ndarray | None = None,
) -> None:
    """Write a calibration take: ``calibration/calibration.txt``, ``poses.json`` and its ground truth."""
    write_mocap(root / "calibration" / "calibration.txt", mocap, decimals=4)
    lines = [f"  {json.dumps(name)}: {json.dumps(rows)}" for name, rows in poses.items()]
    (root / "calibration" / "poses.json").write_text("{\n" + ",\n".join(lines) + "\n}\n")
    write_ground_truth(root / "ground_truth" / "calibration.npz", truth, neutral)


def load_calibration(root: str | Path) -> tuple[Mocap, dict[str, np.ndarray]]:
    """The calibration take of a session: its motion and, per pose, the row indices it holds.

    Returns the ``Mocap`` of ``calibration/calibration.txt`` and a dict from
    ``"neutral"`` and each blendshape name to the 0-based rows of that pose
    (read from ``poses.json``, whose ranges are 1-based inclusive frame numbers).
    """
    from ..iemocap import read_mocap

    root = Path(root)
    mocap = read_mocap(root / "calibration" / "calibration.txt")
    ranges = json.loads((root / "calibration" / "poses.json").read_text())
    rows = {}
    for name, (first, last) in ranges.items():
        rows[name] = np.flatnonzero((mocap.frame >= first) & (mocap.frame <= last))
        if len(rows[name]) != last - first + 1:
            raise ValueError(
                f"{root / 'calibration' / 'poses.json'}: pose {name!r} names frames {first}-{last}, "
                f"which calibration.txt does not hold"
            )
    return mocap, rows


def generator_fingerprint() -> str:
    """A short hash of the code that produces a session (this module and all it imports).

    Part of the cache folder's name, so that any change to the generator, even
    one that forgot to bump :data:`SYNTH_FORMAT_VERSION`, builds a new session
    instead of reading a stale one.
    """
    from .. import cache

    return cache.derived_fingerprint(__name__.split(".", 1)[1])[:10]


def session_name(seed: int = DEFAULT_SEED) -> str:
    """The cache folder's name of the session of ``seed`` that this code generates."""
    return f"synth-v{SYNTH_FORMAT_VERSION}-{generator_fingerprint()}-seed{seed}"


def default_session(seed: int = DEFAULT_SEED) -> Path:
    """The root of the book's default session, generated (about 20 s) on first use.

    It lies in the ``synth`` folder of the local cache
    (:func:`retarget_lib.cache.cache_dir`), named by :func:`session_name`,
    written by :func:`cached_session`. Sessions
    of other generators are left alone (another checkout may use them);
    ``scripts/prune_cache.py`` deletes those unused for a while.
    """
    return cached_session(session_name(seed), lambda tmp: generate_session(tmp, seed))


def cached_session(name: str, generate: Callable[[Path], object]) -> Path:
    """The session folder ``name`` in the ``synth`` folder of the local cache, written once.

    ``generate(tmp)`` writes the session into a temporary sibling, which is
    then renamed into place, so an interrupted run never leaves a
    half-written session behind.
    """
    from .. import cache

    final = cache.cache_dir("synth") / name
    if final.is_dir():
        cache.touch(final)
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
    try:
        generate(tmp)
        os.rename(tmp, final)
    except OSError:
        if not final.is_dir():  # not a lost race with another process: a real failure
            raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final
