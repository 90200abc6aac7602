"""The synthetic actor: layout, nonlinear face, performance statistics, faults and files."""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from retarget_lib import markers, synth
from retarget_lib.iemocap import open_session, read_emo_evaluation, read_mocap
from retarget_lib.markers import BLENDSHAPES, EYELID_RULE, MARKERS, REGIONS, marker_index

TINY = synth.SessionConfig(
    dialogs=(
        synth.DialogSpec("Ses01F_impro01", "hap"),
        synth.DialogSpec("Ses01F_script01_1", "sad"),
    ),
    quota_s=5.0,
    min_dialog_s=12.0,
    max_dialog_s=20.0,
    long_turns=False,
)
B = {name: i for i, name in enumerate(BLENDSHAPES)}
MOUTH = marker_index(list(REGIONS["mouth"]))
IMPOSSIBLE_STEP_MM = 0.5  # the thesis's per-frame rule (section 4.1)


@pytest.fixture(scope="module")
def two_minutes():
    """A 120 s dialog with all labels, default faults."""
    return synth.simulate(120.0, seed=11)


@pytest.fixture(scope="module")
def faulty():
    """A 120 s dialog with fault rates raised so every kind surely occurs."""
    faults = synth.SensorFaults(spikes_per_min=20, swaps_per_min=10, eyelid_below_per_min=6)
    return synth.simulate(120.0, seed=4, faults=faults)


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> Path:
    return synth.generate_session(tmp_path_factory.mktemp("a"), seed=1, config=TINY)


def _frames_of(turns, time: np.ndarray, speaker: str) -> np.ndarray:
    sel = np.zeros(len(time), dtype=bool)
    for t in turns:
        if t.speaker == speaker:
            sel |= (time >= t.start) & (time <= t.end)
    return sel


# --- layout -----------------------------------------------------------------


def test_layout_is_symmetric_with_the_nose_tip_at_the_origin():
    xyz = markers.neutral_layout()
    assert xyz.shape == (55, 3)
    np.testing.assert_array_equal(xyz[MARKERS.index("TNOSE")], 0.0)
    np.testing.assert_array_equal(xyz[markers.mirror_index()], xyz * [-1.0, 1.0, 1.0])
    mirror = markers.mirror_index()
    assert MARKERS[mirror[MARKERS.index("LC8")]] == "RC8"
    assert MARKERS[mirror[MARKERS.index("Mou1")]] == "Mou5"
    # +X is the subject's left, +Z up, +Y backwards; chin to forehead about 165 mm.
    assert xyz[MARKERS.index("LLID"), 0] > 0 > xyz[MARKERS.index("RLID"), 0]
    assert xyz[MARKERS.index("FH1"), 2] - xyz[MARKERS.index("CH2"), 2] == pytest.approx(162, abs=10)
    assert (xyz[:, 1] >= 0).all() and xyz[MARKERS.index("LHD"), 1] > 40
    for lid, cheek in EYELID_RULE:
        assert xyz[MARKERS.index(lid), 2] > xyz[MARKERS.index(cheek), 2]


# --- expression model ---------------------------------------------------------


def test_model_rests_at_neutral_and_head_markers_never_move():
    model = synth.ExpressionModel()
    np.testing.assert_array_equal(model.positions(np.zeros((1, 14)))[0], model.neutral)
    w = np.random.default_rng(0).random((500, 14))
    p = model.positions(w)
    still = marker_index(["LHD", "RHD", "TNOSE"])
    np.testing.assert_array_equal(p[:, still], np.broadcast_to(model.neutral[still], (500, 3, 3)))
    assert np.abs(p - model.neutral).max() < 45.0  # plausible millimetres
    for lid, cheek in EYELID_RULE:  # the real face never breaks the eyelid rule
        assert (p[:, MARKERS.index(lid), 2] > p[:, MARKERS.index(cheek), 2] + 2.0).all()


def test_model_is_not_additive():
    model = synth.ExpressionModel()

    def delta(**weights: float) -> np.ndarray:
        w = np.zeros((1, 14))
        for name, value in weights.items():
            w[0, B[name]] = value
        return model.positions(w)[0] - model.neutral

    # Stacked shapes saturate; an open jaw carries the smiling corners on its rotation.
    for a, b in (("smile", "left_eye_squint"), ("smile", "mouth_open"), ("angry", "frown")):
        both = delta(**{a: 0.6, b: 0.4})
        assert np.abs(both - delta(**{a: 0.6}) - delta(**{b: 0.4})).max() > 0.5, (a, b)
    # One shape alone is not linear in its weight either (saturation, rotation).
    for name in ("mouth_open", "left_eye_closed", "right_brow_up"):
        assert np.abs(delta(**{name: 0.5}) - 0.5 * delta(**{name: 1.0})).max() > 0.5, name


def test_best_linear_fit_leaves_a_residual_well_above_the_noise():
    model = synth.ExpressionModel()
    rng = np.random.default_rng(2)
    w = np.where(rng.random((4000, 14)) < 0.3, rng.random((4000, 14)), 0.0)
    x = model.positions(w).reshape(len(w), -1)
    a = np.column_stack([np.ones(len(w)), w])
    coef, *_ = np.linalg.lstsq(a, x, rcond=None)
    res = x - a @ coef
    moving = x.std(axis=0) > 0.05
    rms = np.sqrt((res[:, moving] ** 2).mean())
    assert rms > 3 * 0.15, rms  # the noise is 0.1-0.15 mm
    assert np.abs(res).max() > 5.0
    # The thesis's rig (calibration deltas at weight 1) misses a real performance too.
    _, truth, _ = synth.simulate(60.0, seed=3)
    deltas = model.positions(np.eye(14)) - model.neutral
    rig = model.neutral + np.einsum("tk,kmc->tmc", truth.weights, deltas)
    assert np.abs(truth.xyz - rig)[:, MOUTH].max() > 3.0


# --- performance ----------------------------------------------------------------


def test_weights_are_in_range_and_often_exactly_zero(two_minutes):
    _, truth, _ = two_minutes
    w = truth.weights
    assert w.shape == (14400, 14) and w.min() >= 0.0 and w.max() <= 1.0
    zero = (w == 0.0).mean()
    assert 0.4 < zero < 0.9, zero
    assert ((w > 0.5).mean(axis=0) > 0).sum() >= 8  # most shapes reach strong values
    # Smooth onsets: apart from blinks, syllables and brow flashes, weights change little per frame.
    slow = [
        i
        for n, i in B.items()
        if n not in ("mouth_open", "mouth_narrow") and "closed" not in n and "brow" not in n
    ]
    assert np.abs(np.diff(w[:, slow], axis=0)).max() < 0.06


@pytest.mark.parametrize(
    ("code", "typical", "atypical"),
    [
        ("hap", ("smile", "mouth_smile"), ("angry", "mouth_frown")),
        ("ang", ("angry", "frown"), ("smile", "mouth_smile")),
        ("sad", ("mouth_frown", "frown"), ("smile", "angry")),
        ("fru", ("frown", "mouth_narrow"), ("smile", "surprised")),
        ("neu", (), ("angry", "frown", "smile", "mouth_frown")),
    ],
)
def test_expressions_use_their_typical_shapes(code, typical, atypical):
    mocap, truth, turns = synth.simulate(90.0, seed=6, theme=code)
    own = [t for t in turns if t.speaker == "F" and t.label == code]
    sel = _frames_of(own, mocap.time, "F")
    assert sel.sum() > 1000
    mean = truth.weights[sel].mean(axis=0)
    for name in typical:
        assert mean[B[name]] > 0.15, (name, mean[B[name]])
    for name in atypical:
        assert mean[B[name]] < 0.08, (name, mean[B[name]])


def test_mouth_moves_more_during_own_turns(two_minutes):
    mocap, truth, turns = two_minutes
    speed = np.linalg.norm(np.diff(truth.xyz[:, MOUTH], axis=0), axis=-1).mean(axis=1)
    own = _frames_of(turns, mocap.time, "F")[1:]
    partner = _frames_of(turns, mocap.time, "M")[1:]
    assert own.sum() > 1000 and partner.sum() > 1000
    assert speed[own].mean() > 3 * speed[partner].mean()
    # Fast speech legitimately beats the 0.5 mm-per-frame rule.
    assert (speed[own] > IMPOSSIBLE_STEP_MM).any()


def test_blinks_in_both_eyes_the_second_lagging(two_minutes):
    _, truth, _ = two_minutes
    left, right = truth.weights[:, B["left_eye_closed"]], truth.weights[:, B["right_eye_closed"]]
    on_l = np.flatnonzero((left[1:] >= 0.45) & (left[:-1] < 0.45))
    on_r = np.flatnonzero((right[1:] >= 0.45) & (right[:-1] < 0.45))
    assert 15 <= len(on_l) <= 60 and abs(len(on_l) - len(on_r)) <= 3  # every few seconds
    lags = [on_r[np.argmin(np.abs(on_r - i))] - i for i in on_l]
    assert max(abs(g) for g in lags) <= 3
    assert sum(g != 0 for g in lags) > 0.6 * len(lags)
    assert {np.sign(g) for g in lags} >= {-1, 1}  # either eye may lead
    peaks = [left[i : i + 30].max() for i in on_l]
    assert min(peaks) < 0.95 and max(peaks) == 1.0  # some blinks are incomplete
    lid = MARKERS.index("LLID")
    assert np.linalg.norm(np.diff(truth.xyz[:, lid], axis=0), axis=-1).max() > 1.0


def test_an_episode_rises_holds_and_falls_within_its_turn():
    from retarget_lib.synth.episodes import FPS, EpisodeTiming, episode, ramp_envelope, stamp_max

    env = ramp_envelope(12, 30, 24)
    assert env[0] == env[-1] == 0.0 and len(env) == 12 + 30 + 24 + 2
    assert np.all(np.diff(env[:13]) > 0) and np.all(env[12:44] == 1.0)  # up, hold, down
    assert np.all(np.diff(env[43:]) < 0)
    timing = EpisodeTiming(length_s=(2.0, 2.0), latest_s=1.0, overrun_s=0.0)
    i0, i1 = 1200, 1200 + int(8 * FPS)  # an 8-second turn
    rng = np.random.default_rng(4)
    for _ in range(50):
        start, env = episode(rng, i0, i1, timing)
        assert i0 - 0.3 * FPS <= start <= i1 - 1.0 * FPS
        rise = int(np.argmax(env == 1.0))  # frames of the ramp up
        held = int(np.sum(env == 1.0)) - 2  # frames held, between the ramps' last and first
        assert int(0.15 * FPS) <= rise <= int(0.5 * FPS)
        assert rise + held <= max(2.0 * FPS, rise + 1)  # the hold ends by its length
    short = episode(np.random.default_rng(5), i0, i0 + 60, timing)[1]  # half a second
    assert np.sum(short == 1.0) >= 1  # a turn shorter than its ramps still holds a frame
    layer = np.zeros((10, 2))
    stamp_max(layer, 1, -2, np.arange(5.0))  # clipped at the start, maximum over what is there
    stamp_max(layer, 1, 8, np.full(5, 0.5))  # and at the end
    np.testing.assert_array_equal(layer[:, 1], [2, 3, 4, 0, 0, 0, 0, 0, 0.5, 0.5])
    assert not layer[:, 0].any()


def test_dialogs_alternate_speakers_with_gaps_and_labels_run():
    plan = synth.plan_dialog("Ses01F_impro01", "fru", np.random.default_rng(5), 300.0)
    turns = plan.turns
    speakers = [t.speaker for t in turns]
    assert sum(a != b for a, b in pairwise(speakers)) > 0.75 * len(turns)
    gaps = np.array([b.start - a.end for a, b in pairwise(turns)])
    assert (gaps > 0).all() and gaps.max() > 1.0
    labels = [t.label for t in turns]
    assert sum(a == b for a, b in pairwise(labels)) > 0.5 * len(turns)
    assert labels.count("fru") > 0.5 * len(turns)
    assert len({t.name for t in turns}) == len(turns)
    assert turns[0].name.startswith("Ses01F_impro01_")


def test_default_plan_has_long_turns_and_enough_minutes_per_expression():
    plans = synth.session_plan(synth.DEFAULT_SEED, synth.DEFAULT_CONFIG)
    seconds: dict[str, float] = {}
    for plan in plans:
        for t in plan.turns:
            seconds[t.label] = seconds.get(t.label, 0.0) + t.end - t.start
    for code in synth.EXPRESSION_CODES:
        assert seconds.get(code, 0.0) >= 180.0, (code, seconds)
        long = [
            t for p in plans for t in p.turns
            if t.label == code and t.speaker == "F" and 24.0 <= t.end - t.start <= 30.0
        ]  # fmt: skip
        assert long, code
    frames = sum(round(p.duration * synth.FPS) for p in plans)
    assert 120_000 < frames < 170_000
    other = {t.label for p in plans for t in p.turns} - set(synth.EXPRESSION_CODES)
    assert other and other <= {"exc", "sur", "oth", "xxx", "fea", "dis"}


def test_simulation_is_deterministic_in_memory():
    a, ta, turns_a = synth.simulate(30.0, seed=8)
    b, tb, turns_b = synth.simulate(30.0, seed=8)
    c, _, _ = synth.simulate(30.0, seed=9)
    np.testing.assert_array_equal(a.xyz, b.xyz)
    np.testing.assert_array_equal(ta.weights, tb.weights)
    assert turns_a == turns_b
    assert not np.array_equal(a.xyz, c.xyz, equal_nan=True)


# --- sensor faults ----------------------------------------------------------------


def test_fault_masks_match_the_data(faulty):
    mocap, truth, _ = faulty
    nan = np.isnan(mocap.xyz)
    assert (nan.any(axis=-1) == nan.all(axis=-1)).all()  # whole triples go missing
    np.testing.assert_array_equal(nan.any(axis=-1), truth.masks["gap"])
    for kind in synth.FAULT_KINDS:
        assert truth.masks[kind].shape == (len(mocap), 55) and truth.masks[kind].any(), kind
    bad = np.zeros((len(mocap), 55), dtype=bool)
    for m in truth.masks.values():
        bad |= m
    err = np.abs(mocap.xyz - truth.xyz)[~bad]
    assert err.max() < 7 * 0.15  # elsewhere only noise
    assert 0.09 < np.sqrt((err**2).mean()) < 0.16

    for lid, cheek in EYELID_RULE:
        li, ci = MARKERS.index(lid), MARKERS.index(cheek)
        rows = truth.masks["eyelid_below"][:, li] & ~truth.masks["gap"][:, ci]
        assert (mocap.xyz[rows, li, 2] < mocap.xyz[rows, ci, 2]).all()
        clean_rows = ~bad[:, li] & ~bad[:, ci]
        assert (mocap.xyz[clean_rows, li, 2] > mocap.xyz[clean_rows, ci, 2]).all()

    spike = truth.masks["spike"]
    onset = spike[1:] & ~spike[:-1] & ~bad[:-1] & ~truth.masks["swap"][1:]
    t, m = np.nonzero(onset)
    step = np.linalg.norm(mocap.xyz[t + 1, m] - mocap.xyz[t, m], axis=-1)
    assert len(step) > 5 and (step > IMPOSSIBLE_STEP_MM).all()

    swap = truth.masks["swap"] & ~spike & ~truth.masks["eyelid_below"]
    assert (np.linalg.norm(mocap.xyz - truth.xyz, axis=-1)[swap] > 2.0).mean() > 0.9


def test_eyelids_drop_out_most(two_minutes):
    mocap, _, _ = two_minutes
    missing = np.isnan(mocap.xyz[..., 0]).mean(axis=0)
    lids = missing[marker_index(["LLID", "RLID"])]
    others = np.delete(missing, marker_index(["LLID", "RLID"]))
    assert lids.mean() > 5 * others.mean() and missing[MARKERS.index("TNOSE")] == 0.0


# --- files ----------------------------------------------------------------------


def test_session_has_the_iemocap_layout_and_reads_back(session):
    names = [d.name for d in TINY.dialogs]
    dialogs = open_session(session)
    assert sorted(d.name for d in dialogs) == sorted(names)
    for name in names:
        mocap = read_mocap(session / "Session1" / "dialog" / "MOCAP_rotated" / f"{name}.txt")
        turns = read_emo_evaluation(
            session / "Session1" / "dialog" / "EmoEvaluation" / f"{name}.txt"
        )
        truth = synth.load_ground_truth(session, name)
        assert mocap.names == MARKERS
        # Times carry 4 decimals, so steps read 0.0083 or 0.0084 s: fps is 120 only roughly.
        assert mocap.fps == pytest.approx(120.0, abs=0.01)
        assert mocap.frame[0] == 1 and mocap.time[0] < 0.01
        np.testing.assert_allclose(np.diff(mocap.time), 1 / 120, atol=1e-4)
        assert truth.weights.shape == (len(mocap), 14) and truth.xyz.shape == (len(mocap), 55, 3)
        np.testing.assert_array_equal(np.isnan(mocap.xyz[..., 0]), truth.masks["gap"])
        ok = ~truth.masks["gap"]
        assert np.abs(mocap.xyz - truth.xyz)[ok].max() < 15.0
        assert turns and {t.speaker for t in turns} == {"F", "M"}
        assert all(t.name.startswith(name + "_") and t.end <= mocap.time[-1] for t in turns)
        for t in turns:
            assert len(t.votes) >= 4
            assert t.votes[0].startswith("C-E") and t.votes[-1].startswith("A-E")
            assert 1.0 <= t.valence <= 5.0


def test_calibration_holds_each_pose(session):
    poses = json.loads((session / "calibration" / "poses.json").read_text())
    assert list(poses) == ["neutral", *BLENDSHAPES]
    mocap = read_mocap(session / "calibration" / "calibration.txt")
    truth = synth.load_ground_truth(session, "calibration")
    assert not np.isnan(mocap.xyz).any()
    for k, name in enumerate(["neutral", *BLENDSHAPES]):
        first, last = poses[name]
        assert last - first + 1 >= 100  # about a second at 120 fps
        rows = slice(first - 1, last)
        expected = np.zeros(14) if name == "neutral" else np.eye(14)[k - 1]
        np.testing.assert_array_equal(
            truth.weights[rows], np.broadcast_to(expected, (last - first + 1, 14))
        )
        assert np.abs(mocap.xyz[rows] - truth.xyz[rows]).max() < 1.5


def test_same_seed_same_bytes_other_seed_other_bytes(session, tmp_path):
    again = synth.generate_session(tmp_path / "b", seed=1, config=TINY)
    other = synth.generate_session(tmp_path / "c", seed=2, config=TINY)
    files = sorted(p.relative_to(session) for p in session.rglob("*") if p.is_file())
    assert len(files) == 2 * 3 + 3  # mocap, labels, truth per dialog; calibration x2 + truth
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    for f in files:
        assert (session / f).read_bytes() == (again / f).read_bytes(), f
    mocap = Path("Session1/dialog/MOCAP_rotated/Ses01F_impro01.txt")
    assert (session / mocap).read_bytes() != (other / mocap).read_bytes()


def test_default_session_is_cached_atomically(tmp_path, monkeypatch):
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    real = synth.generate_session
    calls = []

    def tiny(root, seed):
        calls.append(seed)
        return real(root, seed, TINY)

    def broken(root, seed):
        real(root, seed, TINY)
        raise KeyboardInterrupt  # interrupted after writing everything but the rename

    monkeypatch.setattr(synth.session, "generate_session", broken)
    with pytest.raises(KeyboardInterrupt):
        synth.default_session()
    folder = tmp_path / "synth"
    assert list(folder.iterdir()) == []  # no half session left behind
    monkeypatch.setattr(synth.session, "generate_session", tiny)
    (folder / f"synth-v0-0123456789-seed{synth.DEFAULT_SEED}").mkdir()  # another checkout's
    root = synth.default_session()
    assert root.parent == folder and root.name == synth.session_name()
    assert f"v{synth.SYNTH_FORMAT_VERSION}" in root.name
    assert synth.generator_fingerprint() in root.name
    assert root.name.endswith(f"seed{synth.DEFAULT_SEED}")
    assert synth.default_session() == root and calls == [synth.DEFAULT_SEED]
    # another generator's session is left for the checkout that uses it (pruned when unused)
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [root.name, f"synth-v0-0123456789-seed{synth.DEFAULT_SEED}"]
    )
    assert (root / "Session1" / "dialog" / "MOCAP_rotated" / "Ses01F_impro01.txt").is_file()


def test_linear_residual_is_zero_for_a_linear_model_and_large_for_the_actor():
    rng = np.random.default_rng(3)
    w = rng.random((400, 14)) * (rng.random((400, 14)) < 0.4)
    deltas = rng.normal(size=(14, 55, 3))
    linear = 1.0 + np.einsum("nk,kmc->nmc", w, deltas)
    assert synth.linear_residual(w, linear).max() < 1e-9
    actor = synth.ExpressionModel().positions(w)
    resid = synth.linear_residual(w, actor)
    assert resid.max() > 2.0  # mm: well above the sensor noise of 0.1-0.15 mm
    with pytest.raises(ValueError, match="same N"):
        synth.linear_residual(w[:10], actor)


def test_load_calibration_returns_each_pose(tmp_path):
    config = synth.SessionConfig(
        dialogs=(synth.DialogSpec("Ses01F_impro01", "hap"),),
        quota_s=5,
        min_dialog_s=15,
        max_dialog_s=20,
        long_turns=False,
    )
    root = synth.generate_session(tmp_path / "s", seed=1, config=config)
    mocap, rows = synth.load_calibration(root)
    assert set(rows) == {"neutral", *BLENDSHAPES}
    truth = synth.load_ground_truth(root, "calibration")
    for name in BLENDSHAPES:
        held = truth.weights[rows[name]]
        assert np.all(held[:, BLENDSHAPES.index(name)] == 1.0)
        assert np.all(np.delete(held, BLENDSHAPES.index(name), axis=1) == 0.0)
    assert np.all(truth.weights[rows["neutral"]] == 0.0)
    # the neutral pose sits at the neutral layout, up to sensor noise
    err = np.abs(mocap.xyz[rows["neutral"]].mean(axis=0) - markers.neutral_layout())
    assert err.max() < 0.1


def test_generator_fingerprint_covers_the_generator_and_all_it_imports():
    from retarget_lib import cache

    before = synth.generator_fingerprint()
    assert before == synth.generator_fingerprint() and len(before) == 10
    assert before == cache.derived_fingerprint("synth")[:10]
    covered = cache.module_closure("synth")
    assert {"synth", "iemocap", "markers"} <= set(covered)  # the file writer and the layout


def test_true_weights_line_up_with_the_sessions_frames(session, tmp_path):
    from retarget_lib import data
    from retarget_lib.iemocap import open_session

    dialogs = open_session(session)
    names = [d.name for d in dialogs]
    truth = data.true_weights(names, session)
    assert truth.shape == (sum(len(d.mocap.time) for d in dialogs), len(BLENDSHAPES))
    first = synth.load_ground_truth(session, names[0]).weights
    assert np.array_equal(truth[: len(first)], first)
    with pytest.raises(ValueError, match="not a synthetic session"):
        data.true_weights(names, tmp_path)
