"""Benchmark: simulating one hour of a synthetic actor at 120 fps, and writing it.

Target: one hour in memory in at most 20 s, for each actor. Writing has no
target; it is timed because the default session is written once per cache.

* ``--actor procedural`` (default): ``synth.simulate`` of one dialog. It has
  no baseline: the procedural actor is this project's own model of a face
  (a few dozen smooth controls moving marker offsets), with no other
  implementation or library a user could pick to produce the same frames,
  so its time is held against the target alone.
* ``--actor scan``: Session 1's female scanned actor, her 14 dialogs (about an
  hour) simulated in memory with ``synth.scanned.simulate_dialog``. The
  marker motion is also timed against the baseline a user of the face model
  would write first: evaluate the whole mesh (every vertex of the model) in
  each frame and read the markers off it. Both sides compute the same
  positions (checked before any time is reported) on the same two minutes of
  controls, after a warm-up, best of the same number of repeats taken in turn.

Run: ``python benchmarks/bench_synth.py [--actor scan]`` (``--seconds`` to
change the procedural length).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from retarget_lib import facekit, synth
from retarget_lib.iemocap import write_mocap
from retarget_lib.markers import MARKERS
from retarget_lib.synth import controls, scan, scanned

TARGET_S = 20.0


def _full_mesh_markers(actor, controls: np.ndarray) -> np.ndarray:
    """The baseline: every vertex of the model in each frame, then the markers read off it."""
    model = facekit.load_face_model()
    head = model.head(actor.identity)
    flat = model.expression_deltas.reshape(len(facekit.ARKIT_NAMES), -1)
    p = actor.placement
    out = np.empty((len(controls), len(p.triangle), 3))
    for i in range(0, len(controls), 512):
        verts = (head.reshape(-1) + controls[i : i + 512] @ flat).reshape(-1, *head.shape)
        corners = verts[:, model.triangles[p.triangle]]  # (t, 55, 3 corners, 3)
        point = np.einsum("mk,tmkd->tmd", p.bary, corners)
        normal = np.cross(corners[:, :, 1] - corners[:, :, 0], corners[:, :, 2] - corners[:, :, 0])
        normal *= (p.offset * p.sign / np.linalg.norm(normal, axis=2))[..., None]
        out[i : i + 512] = point + normal
    return out - out[:, MARKERS.index("TNOSE")][:, None]


def _seconds(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def scan_actor() -> None:
    """Time Session 1's female scanned actor: an hour in memory, and markers against the full mesh."""
    plans = scanned.session_plans(1, "F", scanned.PAPER_DIALOGS)
    hours = sum(p.duration for p in plans) / 3600.0
    scan.actor(1, "F")  # the model and the placement are built once, not per hour
    t0 = time.perf_counter()
    frames = 0
    for k, plan in enumerate(plans):
        mocap, _, _ = scanned.simulate_dialog(plan, 1, "F", synth.DEFAULT_SEED, k)
        frames += len(mocap)
    sim = time.perf_counter() - t0
    per_hour = sim / hours
    print(
        f"scanned actor, Session 1 F: {len(plans)} dialogs, {frames} frames ({60 * hours:.1f} min)"
    )
    print(
        f"simulated in memory: {sim:.1f} s, {per_hour:.1f} s per hour "
        f"(target <= {TARGET_S:g} s, {TARGET_S / per_hour:.1f}x headroom)"
    )
    actor = scan.actor(1, "F")
    c = controls.performance_controls(plans[0], np.random.default_rng(0), scanned.style(1, "F"))
    c = c[: 120 * 120]  # two minutes
    ours, base = actor.positions(c), _full_mesh_markers(actor, c)
    diff = float(np.abs(ours - base).max())
    if diff > 1e-6:
        raise SystemExit(f"ScannedActor.positions differs from the full mesh by {diff:.3g} mm")
    repeats = 3
    t_ours = t_base = float("inf")
    for _ in range(repeats):  # in turn, after the warm-up above
        t_ours = min(t_ours, _seconds(lambda: actor.positions(c)))
        t_base = min(t_base, _seconds(lambda: _full_mesh_markers(actor, c)))
    print(f"markers of {len(c)} frames (outputs agree to {diff:.1e} mm), best of {repeats}:")
    print(f"  ScannedActor.positions: {t_ours:.3f} s")
    print(f"  baseline, the whole mesh per frame then the markers: {t_base:.3f} s")
    print(f"  ratio: {t_base / t_ours:.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=3600.0, help="simulated length")
    parser.add_argument("--actor", choices=("procedural", "scan"), default="procedural")
    args = parser.parse_args()
    if args.actor == "scan":
        scan_actor()
        return
    label = "1h" if args.seconds == 3600.0 else f"{args.seconds:g}s"
    target = TARGET_S * args.seconds / 3600.0

    t0 = time.perf_counter()
    mocap, truth, turns = synth.simulate(args.seconds, seed=0)
    sim = time.perf_counter() - t0
    print(f"frames: {len(mocap)}, turns: {len(turns)} (no baseline: see the module's docstring)")
    print(
        f"synth.simulate {label}: {sim:.1f} s (target <= {target:g} s, {target / sim:.1f}x headroom)"
    )

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = write_mocap(Path(tmp) / "Ses01F_impro01.txt", mocap, decimals=4)
        write = time.perf_counter() - t0
        size = path.stat().st_size / 1e6
        t0 = time.perf_counter()
        synth.write_ground_truth(Path(tmp) / "truth.npz", truth)
        save = time.perf_counter() - t0
        truth_mb = (Path(tmp) / "truth.npz").stat().st_size / 1e6
    print(f"write_mocap {label} (4 decimals, {size:.0f} MB): {write:.1f} s")
    print(f"ground truth {label} ({truth_mb:.0f} MB npz): {save:.1f} s")


if __name__ == "__main__":
    main()
