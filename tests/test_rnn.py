"""The RNN retargeter: stacked training, prediction, storage, post-processing (its weight
classes are tested in test_quantise.py)."""

from __future__ import annotations

import json
import os
from dataclasses import replace

import numpy as np
import pytest
import torch

from retarget_lib.markers import BLENDSHAPES
from retarget_lib.rnn import RNNConfig, RNNRetargeter, fit_many, fit_shared, postprocess
from retarget_lib.rnn.batched import (
    ENV_MALLOC,
    ModelSpec,
    StackedLSTM,
    gather_inputs,
    keep_freed_memory,
    lstm_layer,
    parameter_count,
    probabilities,
    stack_inputs,
    step_flops,
    train,
    train_one_by_one,
    window_flops,
)

# ------------------------------------------------------------ stacked models


def _toy(n_frames=400, n_features=12, seed=0):
    rng = np.random.default_rng(seed)
    feats = np.hstack([rng.normal(size=(n_frames, n_features)), np.zeros((n_frames, 1))])
    specs = []
    for i, (d, c) in enumerate([(12, 5), (7, 3), (9, 11)]):
        mid = rng.choice(np.arange(5, n_frames - 5), 60, replace=False)
        cols = rng.choice(n_features, d, replace=False)
        specs.append(ModelSpec(mid, rng.integers(0, c, 60), c, np.array([-2, -1, 0]), cols, 10 + i))
    return torch.from_numpy(feats), specs


def _exported_probabilities(model, spec, feats, query):
    offsets, cols = stack_inputs([spec], feats.shape[1] - 1)
    x = gather_inputs(feats, torch.from_numpy(query)[None], offsets, cols)[0].transpose(0, 1)
    with torch.no_grad():
        return torch.softmax(model(x), -1).numpy()


def test_stacked_training_equals_training_each_nn_lstm_alone():
    feats, specs = _toy()
    stack = StackedLSTM(
        [len(s.columns) for s in specs], [s.n_classes for s in specs], hidden=8, layers=2,
        seeds=[s.seed for s in specs], dtype=torch.float64,
    )  # fmt: skip
    alone = [stack.export(i) for i in range(len(specs))]
    assert all(isinstance(m.lstm, torch.nn.LSTM) for m in alone)
    query = np.arange(5, 60)
    before = probabilities(stack, specs, feats, [query] * 3)
    train(stack, specs, feats, iterations=40, batch=16)
    train_one_by_one(alone, specs, feats, iterations=40, batch=16)
    after = probabilities(stack, specs, feats, [query] * 3)
    for i, spec in enumerate(specs):
        assert np.abs(after[i] - before[i]).max() > 1e-3  # it did learn something
        np.testing.assert_allclose(
            _exported_probabilities(alone[i], spec, feats, query), after[i], atol=1e-10
        )


def _autograd_layer(pre, w_h):
    """The same LSTM layer written with plain operations, for autograd to differentiate."""
    hid = w_h.shape[1]
    h = c = None
    out = []
    for t in range(pre.shape[1]):
        g = pre[:, t] if h is None else pre[:, t] + torch.bmm(h, w_h)
        i, j, f, o = g.split(hid, dim=2)
        c = torch.sigmoid(i) * torch.tanh(j) + (0 if c is None else c * torch.sigmoid(f))
        h = torch.tanh(c) * torch.sigmoid(o)
        out.append(h)
    return torch.stack(out, dim=1)


@pytest.mark.parametrize("steps", [1, 2, 5])
def test_hand_written_lstm_backward_matches_autograd_and_finite_differences(steps):
    gen = torch.Generator().manual_seed(steps)
    pre = torch.randn(3, steps, 4, 4 * 5, generator=gen, dtype=torch.float64, requires_grad=True)
    w_h = torch.randn(3, 5, 4 * 5, generator=gen, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lstm_layer, (pre, w_h))
    upstream = torch.randn(3, steps, 4, 5, generator=gen, dtype=torch.float64)
    ours = torch.autograd.grad(lstm_layer(pre, w_h), (pre, w_h), upstream)
    theirs = torch.autograd.grad(
        _autograd_layer(pre, w_h), (pre, w_h), upstream, materialize_grads=True
    )  # one step: w_h unused, its gradient zero
    for a, b in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12)
    with torch.no_grad():
        torch.testing.assert_close(lstm_layer(pre, w_h), _autograd_layer(pre, w_h))
        scratch = pre.detach().clone()
        torch.testing.assert_close(lstm_layer(scratch, w_h, scratch=True), lstm_layer(pre, w_h))


def test_gathered_inputs_are_each_models_frames_and_columns_in_time_order():
    feats, specs = _toy()
    offsets, columns = stack_inputs(specs, feats.shape[1] - 1)
    middles = torch.tensor([[7, 9], [20, 5], [30, 11]])
    x = gather_inputs(feats, middles, offsets, columns)
    for m, spec in enumerate(specs):
        for s, offset in enumerate(spec.offsets):
            for b in range(2):
                row = feats[int(middles[m, b]) + int(offset)]
                expected = torch.zeros(x.shape[-1], dtype=feats.dtype)
                expected[: len(spec.columns)] = row[torch.as_tensor(spec.columns)]
                torch.testing.assert_close(x[m, s, b], expected, rtol=0, atol=0)


def test_models_that_read_every_column_get_whole_rows_without_the_zero_column():
    feats, _ = _toy()
    n = feats.shape[1] - 1
    columns = torch.arange(n).expand(2, n)
    offsets = torch.tensor([[-1, 0], [-2, 0]])
    middles = torch.tensor([[7, 9, 30], [20, 5, 11]])
    x = gather_inputs(feats, middles, offsets, columns)
    assert x.shape == (2, 2, 3, n)
    frames = middles[:, None, :] + offsets[:, :, None]
    torch.testing.assert_close(x, feats[frames, :n], rtol=0, atol=0)
    flat = x.reshape(2, -1, n)  # what StackedLSTM.project multiplies
    torch.testing.assert_close(flat, feats[frames.reshape(2, -1), :n], rtol=0, atol=0)


def test_keeping_freed_memory_is_asked_of_glibc_once_unless_switched_off(monkeypatch):
    keep_freed_memory.cache_clear()
    try:
        monkeypatch.setenv(ENV_MALLOC, "system")
        assert keep_freed_memory() is False
        keep_freed_memory.cache_clear()
        monkeypatch.delenv(ENV_MALLOC)
        glibc = os.confstr("CS_GNU_LIBC_VERSION") if hasattr(os, "confstr") else None
        assert keep_freed_memory() is bool(glibc)
        big = torch.ones(2**23)  # 32 MB, over glibc's default mmap threshold: still works
        assert float(big.sum()) == 2**23
    finally:
        keep_freed_memory.cache_clear()


def test_bidirectional_stack_trains_like_torchs_bidirectional_lstm():
    feats, specs = _toy()
    centred = [replace(s, offsets=np.arange(-2, 3)) for s in specs]  # t-2 .. t+2
    stack = StackedLSTM(
        [len(s.columns) for s in specs], [s.n_classes for s in specs], hidden=6, layers=2,
        seeds=[s.seed for s in specs], dtype=torch.float64, bidirectional=True,
    )  # fmt: skip
    alone = [stack.export(i) for i in range(len(specs))]
    assert all(m.lstm.bidirectional for m in alone)
    query = np.arange(5, 60)
    before = probabilities(stack, centred, feats, [query] * 3)
    for i, spec in enumerate(centred):  # the same network before training...
        np.testing.assert_allclose(
            _exported_probabilities(alone[i], spec, feats, query), before[i], atol=1e-12
        )
    train(stack, centred, feats, iterations=30, batch=16)
    train_one_by_one(alone, centred, feats, iterations=30, batch=16)
    after = probabilities(stack, centred, feats, [query] * 3)
    part = probabilities(stack.subset([2, 0]), [centred[2], centred[0]], feats, [query] * 2)
    for i, spec in enumerate(centred):  # ... and after, trained alone by torch
        assert np.abs(after[i] - before[i]).max() > 1e-3
        np.testing.assert_allclose(
            _exported_probabilities(alone[i], spec, feats, query), after[i], atol=1e-10
        )
    np.testing.assert_allclose(part[0], after[2])
    np.testing.assert_allclose(part[1], after[0])
    with pytest.raises(ValueError, match="odd number of frames"):
        even = [replace(s, offsets=np.arange(-1, 1)) for s in specs]
        probabilities(stack, even, feats, [query] * 3)


def test_bidirectional_arithmetic_counts_both_directions():
    one_layer = window_flops(20, 8, 1, 3, bidirectional=True)
    assert one_layer == 2 * 3 * step_flops(20, 8)  # two directions, each up to the centre
    # the first layer runs over all 5 frames; the second reads 2 x 8 outputs, up to the centre
    deeper = window_flops(20, 8, 2, 3, bidirectional=True)
    assert deeper == 2 * 5 * 2 * 32 * (20 + 8) + 2 * 3 * 2 * 32 * (16 + 8)
    assert window_flops(20, 8, 2, 3) == 3 * step_flops(20, 8, 2)


def test_a_model_trains_the_same_in_any_stack():
    feats, specs = _toy()

    def trained(indices):
        sub = [specs[i] for i in indices]
        st = StackedLSTM([len(s.columns) for s in sub], [s.n_classes for s in sub], 6,
                         seeds=[s.seed for s in sub], dtype=torch.float64)  # fmt: skip
        train(st, sub, feats, iterations=15, batch=8)
        return probabilities(st, sub, feats, [np.arange(5, 40)] * len(sub))

    np.testing.assert_allclose(trained([0, 1, 2])[1], trained([1])[0], atol=1e-12)


def test_subset_keeps_the_chosen_models():
    feats, specs = _toy()
    stack = StackedLSTM([len(s.columns) for s in specs], [s.n_classes for s in specs], 5,
                        seeds=[s.seed for s in specs], dtype=torch.float64)  # fmt: skip
    q = [np.arange(5, 30)] * 3
    full = probabilities(stack, specs, feats, q)
    part = probabilities(stack.subset([2, 0]), [specs[2], specs[0]], feats, q[:2])
    np.testing.assert_allclose(part[0], full[2])
    np.testing.assert_allclose(part[1], full[0])


# -------------------------------------------------------------- retargeter


def _sequence(n=1500, seed=0):
    """Frames whose first markers carry two slow weights, so the task is learnable."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 120
    weights = np.zeros((n, 14))
    weights[:, 2] = 0.5 + 0.5 * np.sin(2 * np.pi * 0.3 * t)
    weights[:, 4] = np.clip(np.sin(2 * np.pi * 0.7 * t), 0, 1)
    deltas = rng.normal(0, 5, size=(14, 53, 3))
    frames = rng.normal(0, 40, size=(53, 3)) + np.tensordot(weights, deltas, axes=(1, 0))
    return frames + rng.normal(0, 0.1, size=frames.shape), weights


SMALL = dict(hidden=16, first_iterations=150, first_batch=64, second_iterations=30, second_batch=32)


@pytest.mark.parametrize("direction", ["lstm", "blstm", "bidirectional"])
def test_retargeter_learns_and_leaves_unpredictable_edges_nan(direction):
    frames, weights = _sequence()
    cfg = RNNConfig(direction=direction, steps=3, blendshapes=("smile", "mouth_open"), **SMALL)
    mids = np.arange(10, 1200)
    rnn = RNNRetargeter(cfg).fit(frames, weights, mids, progress=False)
    out = rnn.predict(frames)
    before, after = cfg.margins
    assert np.isnan(out[:before]).all() and np.isnan(out[len(out) - after :]).all()
    inner = out[before : len(out) - after]
    assert not np.isnan(inner).any() and inner.min() >= 0 and inner.max() <= 1
    smile = BLENDSHAPES.index("smile")
    err = np.abs(inner[:, smile] - weights[before : len(out) - after, smile]).mean()
    assert err < 0.15  # a weight that varies from 0 to 1 is followed
    assert np.all(inner[:, BLENDSHAPES.index("angry")] == 0)  # no model: 0


def test_fit_many_equals_separate_fits_and_is_deterministic():
    frames, weights = _sequence()
    cfg = RNNConfig(scheme="round", blendshapes=("smile",), **SMALL)
    sets = [np.arange(10, 700), np.arange(700, 1400)]
    together = fit_many(cfg, frames, weights, sets, progress=False)
    alone = RNNRetargeter(cfg).fit(frames, weights, sets[1], progress=False)
    again = RNNRetargeter(cfg).fit(frames, weights, sets[1], progress=False)
    q = np.arange(20, 1450, 7)
    a, b, c = (r.predict_windows(frames, q) for r in (together[1], alone, again))
    np.testing.assert_array_equal(b, c)
    np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_shared_fits_train_a_model_two_configurations_hold_once_with_the_same_result(
    monkeypatch,
):
    from retarget_lib.rnn import batched

    frames, weights = _sequence()
    lstm = RNNConfig(blendshapes=("smile", "mouth_open"), **SMALL)
    blstm = replace(lstm, direction="blstm")
    dropped = replace(lstm, dropout=0.25)
    sets = [np.arange(10, 700), np.arange(700, 1400)]
    events = []
    real_train = batched.train

    def counted(stack, specs, *args, **kwargs):
        events.append(len(specs))
        return real_train(stack, specs, *args, **kwargs)

    monkeypatch.setattr(batched, "train", counted)
    together = {}
    for c, trained, seconds in fit_shared([lstm, blstm, dropped], frames, weights, sets):
        events.append(f"config {c}")
        together[c] = trained, seconds
    shared = sum(n for n in events if isinstance(n, int))
    # the LSTM and the BLSTM share models, so they are a group, handed over
    # before the dropout run (which shares nothing) trains
    assert [e for e in events if isinstance(e, str)] == ["config 0", "config 1", "config 2"]
    assert isinstance(events[events.index("config 1") + 1], int)
    events.clear()
    alone = [fit_many(cfg, frames, weights, sets) for cfg in (lstm, blstm, dropped)]
    n_lstm = sum(len(x) for r in alone[0] for x in r.slots)
    assert shared == sum(events) - n_lstm  # the LSTM's models are the BLSTM's backward ones
    q = np.arange(20, 1450, 7)
    for c, apart in enumerate(alone):
        trained, seconds = together[c]
        assert seconds > 0
        for r, s in zip(trained, apart, strict=True):
            np.testing.assert_array_equal(
                r.predict_windows(frames, q), s.predict_windows(frames, q)
            )
            assert r.slots == s.slots and len(r.losses) == len(s.losses)
            for x, y in zip(r.losses, s.losses, strict=True):  # a mean over a batch may
                np.testing.assert_allclose(x, y, rtol=1e-6)  # round apart in a larger stack
    assert together[1][1] >= together[0][1]  # the BLSTM's time counts the shared models too


def test_a_blendshape_trains_the_same_model_with_or_without_the_others():
    frames, weights = _sequence()
    both = RNNConfig(direction="blstm", blendshapes=("smile", "mouth_open"), **SMALL)
    alone = RNNConfig(direction="blstm", blendshapes=("smile",), **SMALL)
    train, q = np.arange(10, 1400), np.arange(20, 1450, 7)
    a = RNNRetargeter(both).fit(frames, weights, train, progress=False).predict_windows(frames, q)
    b = RNNRetargeter(alone).fit(frames, weights, train, progress=False).predict_windows(frames, q)
    smile = BLENDSHAPES.index("smile")
    np.testing.assert_array_equal(a[:, smile], b[:, smile])


@pytest.mark.parametrize("direction", ["blstm", "bidirectional"])
def test_save_and_load_round_trip_safely(tmp_path, direction):
    frames, weights = _sequence()
    cfg = RNNConfig(direction=direction, layers=2, blendshapes=("smile", "mouth_open"), **SMALL)
    rnn = RNNRetargeter(cfg).fit(frames, weights, np.arange(10, 1400), progress=False)
    path = rnn.save(tmp_path / "rnn.npz")
    with np.load(path, allow_pickle=False) as z:  # arrays and one JSON text, nothing pickled
        assert json.loads(str(z["meta"]))["config"]["direction"] == direction
        arrays = {name: z[name] for name in z.files}
    back = RNNRetargeter.load(path)
    assert back.config == cfg
    np.testing.assert_array_equal(back.predict(frames[:300]), rnn.predict(frames[:300]))
    (tmp_path / "junk.npz").write_bytes(b"not a model")
    with pytest.raises(ValueError, match=r"junk\.npz: not a saved RNN retargeter"):
        RNNRetargeter.load(tmp_path / "junk.npz")
    name = next(n for n in arrays if n.startswith("stack0."))
    np.savez(tmp_path / "short.npz", **{k: v for k, v in arrays.items() if k != name})
    with pytest.raises(ValueError, match=rf"short\.npz: array {name} is missing"):
        RNNRetargeter.load(tmp_path / "short.npz")
    np.savez(tmp_path / "wrong.npz", **{**arrays, name: arrays[name][..., :1]})
    with pytest.raises(ValueError, match=r"wrong\.npz: stack 0 does not fit its configuration"):
        RNNRetargeter.load(tmp_path / "wrong.npz")


def test_bad_configurations_and_input_are_named():
    with pytest.raises(ValueError, match="scheme must be one of"):
        RNNConfig(scheme="trunc")
    with pytest.raises(ValueError, match="direction"):
        RNNConfig(direction="both")
    with pytest.raises(ValueError, match="steps must be 1 to 11"):
        RNNConfig(steps=12)
    with pytest.raises(RuntimeError, match="call fit"):
        RNNRetargeter().predict(np.zeros((5, 53, 3)))
    frames, weights = _sequence(200)
    cfg = RNNConfig(direction="blstm", steps=4, blendshapes=("smile",), **SMALL)
    with pytest.raises(ValueError, match="middle frame 198 lacks"):
        RNNRetargeter(cfg).fit(frames, weights, np.array([50, 198]))
    with pytest.raises(ValueError, match="cuda"):
        RNNRetargeter(cfg).fit(frames, weights, np.array([50]), device="tpu")


# ------------------------------------------------------------ post-processing


def test_rate_limited_postprocessing_turns_a_jump_into_a_capped_ramp():
    w = np.zeros((60, 1))
    w[30:] = 0.8
    y = postprocess(w)
    assert np.abs(np.diff(y[:, 0])).max() <= 0.05 + 1e-12
    assert y[20, 0] > 0 and y[29, 0] < 0.8  # starts ahead of the jump
    literal = postprocess(w, "literal")
    assert np.abs(np.diff(literal[:, 0])).max() > 0.5  # keeps the jump
    np.testing.assert_allclose(literal[25, 0], min(0.8 / 11, 0.05))


def test_postprocessing_leaves_constant_and_nan_rows_alone():
    w = np.full((40, 3), 0.3)
    w[:2] = np.nan
    y = postprocess(w)
    assert np.isnan(y[:2]).all()
    np.testing.assert_allclose(y[2:], 0.3)
    with pytest.raises(ValueError, match="reading must be"):
        postprocess(w, "smooth")


# -------------------------------------------------------------- experiments


def _run_data():
    from retarget_lib import protocol
    from retarget_lib.corpus import RunData
    from retarget_lib.markers import EXPRESSIONS
    from retarget_lib.rig import Rig

    frames, weights = _sequence(5 * 4800, seed=3)  # 40 s per expression
    labels = np.repeat(np.array(EXPRESSIONS), 4800)
    corpus = protocol.Corpus(
        frames, weights, labels, np.zeros(len(labels), dtype=int), ("d",), 120.0
    )
    rng = np.random.default_rng(4)
    return RunData.of(corpus, Rig(frames[0], rng.normal(0, 5, size=(14, 53, 3))))


@pytest.mark.slow
def test_cross_validation_runner_folds_cache_and_keys(tmp_path, monkeypatch):
    from retarget_lib import experiments
    from retarget_lib.store import StoreMissWarning

    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    run = _run_data()
    cfg = experiments.thesis_config(blendshapes=("smile",), hidden=200)
    with pytest.warns(StoreMissWarning, match="not in the results store: cross-validation of"):
        first = experiments.cross_validate(cfg, run_data=run, profile_name="book")
    assert first.config.hidden == 16 and first.config.first_iterations == 300
    assert len(first.folds) == 5 and not first.cached
    assert first.total == pytest.approx(sum(f["total"] for f in first.folds))
    assert len(first.column()) == 6 and sum(first.counts) == 5 * 1000  # every window once, 1 shape
    assert len(first.first_loss) == 100 and first.loss_every == 3
    assert np.mean(first.first_loss[-10:]) < np.mean(first.first_loss[:10])  # it learned
    again = experiments.cross_validate(cfg, run_data=run, profile_name="book")
    assert again.cached and again.column() == first.column()
    assert again.first_loss == first.first_loss
    other = experiments.cross_validate(
        experiments.thesis_config(blendshapes=("smile",), hidden=200, scheme="round"),
        run_data=run, profile_name="book",
    )  # fmt: skip
    assert not other.cached
    assert len(list((tmp_path / "records").glob("*.json"))) == 2
    with pytest.raises(ValueError, match="unknown profile 'huge'"):
        experiments.profile("huge")
    with pytest.raises(ValueError, match="window=9 frames is too short for 6 time steps"):
        experiments.cross_validate(replace(cfg, steps=6), run_data=run, window=9, scale=False)
    longer = experiments.cross_validate(cfg, run_data=run, profile_name="book", window=21)
    assert not longer.cached and longer.column() != first.column()  # other windows


@pytest.mark.slow
def test_configurations_cross_validated_together_score_as_each_alone(tmp_path, monkeypatch):
    from retarget_lib import experiments

    run = _run_data()
    lstm = experiments.thesis_config(blendshapes=("smile",), hidden=200, steps=3)
    setups = {
        "lstm": lstm,
        "blstm": replace(lstm, direction="blstm"),  # holds the LSTM's models
        "long": replace(lstm, steps=7),  # 13-frame windows: trained apart
    }
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path / "together"))
    together = experiments.cross_validate_many(setups, run_data=run, profile_name="book")
    assert list(together) == list(setups) and not any(r.cached for r in together.values())
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path / "alone"))
    for name, cfg in setups.items():
        alone = experiments.cross_validate(cfg, run_data=run, profile_name="book")
        assert alone.folds == together[name].folds and alone.counts == together[name].counts
        np.testing.assert_allclose(alone.first_loss, together[name].first_loss, rtol=1e-6)
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path / "together"))
    again = experiments.cross_validate_many(setups, run_data=run, profile_name="book")
    assert all(r.cached for r in again.values())  # each cached under its own key
    assert again["blstm"].column() == together["blstm"].column()


def test_untrained_blendshapes_take_their_solved_weights_in_the_cost(monkeypatch, tmp_path):
    from retarget_lib import evaluate, experiments

    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    run = _run_data()
    seen = []

    def zeros(self, frames, middles, device=None):
        seen.append(np.asarray(middles))
        return np.zeros((len(middles), len(BLENDSHAPES)))

    monkeypatch.setattr(RNNRetargeter, "predict_windows", zeros)
    cfg = experiments.thesis_config(blendshapes=("smile",), hidden=100, first_iterations=300)
    result = experiments.cross_validate(cfg, run_data=run, profile_name="book", use_cache=False)
    smile = BLENDSHAPES.index("smile")
    for fold, mids in zip(result.folds, seen, strict=True):
        expected = run.corpus.weights[mids].copy()
        expected[:, smile] = 0.0  # only the trained blendshape's (zero) prediction counts
        cost = evaluate.cost(expected, run.corpus.frames[mids], run.rig)
        assert fold == pytest.approx(cost)


def test_a_record_key_holds_what_determines_the_result_and_no_source(tmp_path, monkeypatch):
    from retarget_lib import experiments

    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    run = _run_data()
    cfg = experiments.thesis_config(blendshapes=("smile",), hidden=100, first_iterations=300)
    experiments.cross_validate(cfg, run_data=run, profile_name="book")
    (record,) = (tmp_path / "records").glob("*.json")
    key = json.loads(record.read_text())["key"]
    assert sorted(key) == ["config", "data", "kind", "profile", "results_version", "seed", "stratified", "window"]  # fmt: skip
    assert key["data"] == run.fingerprint and key["results_version"] == experiments.RESULTS_VERSION
    assert experiments.cross_validate(cfg, run_data=run, profile_name="book").cached
    monkeypatch.setattr(experiments, "RESULTS_VERSION", experiments.RESULTS_VERSION + 1)
    assert not experiments.cross_validate(cfg, run_data=run, profile_name="book").cached
    assert experiments.profile("paper").ablation_blendshapes == BLENDSHAPES
    assert set(experiments.profile("book").ablation_blendshapes) < set(BLENDSHAPES)


@pytest.mark.slow
def test_a_bad_record_is_named_and_trained_again(tmp_path, monkeypatch):
    from retarget_lib import experiments

    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    run = _run_data()
    cfg = experiments.thesis_config(blendshapes=("smile",), hidden=100, first_iterations=300)
    first = experiments.cross_validate(cfg, run_data=run, profile_name="book")
    (path,) = (tmp_path / "records").glob("*.json")
    good = json.loads(path.read_text())
    broken = {
        "cut short": path.read_text()[:200],
        "unknown schema": json.dumps({**good, "schema": 99}),
        "a field missing": json.dumps({**good, "result": {k: v for k, v in good["result"].items() if k != "folds"}}),
        "a NaN cost": json.dumps({**good, "result": {**good["result"], "folds": [{**good["result"]["folds"][0], "total": float("nan")}] * 5}}),
    }  # fmt: skip
    named = {
        "cut short": "not JSON",
        "unknown schema": "field 'schema' is 99",
        "a field missing": "field 'result.folds' is missing",
        "a NaN cost": "field 'result.folds' entry 0 is not finite",
    }
    for what, text in broken.items():
        path.write_text(text)
        with pytest.warns(RuntimeWarning, match=named[what]) as caught:
            again = experiments.cross_validate(cfg, run_data=run, profile_name="book")
        assert str(path) in str(caught[0].message), what
        assert not again.cached and again.folds == first.folds, what  # retrained, not shown
        assert experiments.cross_validate(cfg, run_data=run, profile_name="book").cached


def test_the_paper_profile_draws_its_windows_from_the_book_session():
    from retarget_lib import experiments

    run, paper = experiments.book_data(), experiments.profile("paper")
    with pytest.warns(UserWarning, match="fewer than per_expression=20000") as caught:
        windows = experiments._training_windows(run, paper, 11, 0)
    counts = {
        str(e): int(n)
        for e, n in zip(*np.unique(windows.expression, return_counts=True), strict=True)
    }
    short = {e for e, n in counts.items() if n < 20_000}
    assert short and all(f"{e!r} has {counts[e]} distinct" in str(caught[0].message) for e in short)
    assert max(counts.values()) == 20_000


def test_training_flops_match_the_thesis_figure():
    from retarget_lib import experiments, thesis

    best = RNNConfig(**thesis.BEST_SETUP)
    assert 3e16 < experiments.training_flops(best) < 6e16  # "about 4e16"
    small = experiments.profile("book").scale(best)
    assert experiments.training_flops(small) < 1e-3 * experiments.training_flops(best)


def test_shared_queries_take_the_projection_shortcut_with_the_same_result():
    feats, specs = _toy()
    stack = StackedLSTM([len(s.columns) for s in specs], [s.n_classes for s in specs], 6,
                        layers=2, seeds=[s.seed for s in specs], dtype=torch.float64)  # fmt: skip
    q = np.arange(5, 80)
    fast = probabilities(stack, specs, feats, [q] * 3)  # shared: one projection per frame
    slow = probabilities(stack, specs, feats, [q, q.copy()[::-1][::-1], q[:-1]])  # not shared
    for a, b in zip(fast[:2], slow[:2], strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(fast[2][:-1], slow[2], atol=1e-12)


def test_dropout_training_repeats_exactly_for_a_seed():
    feats, specs = _toy()

    def run():
        st = StackedLSTM([len(s.columns) for s in specs], [s.n_classes for s in specs], 6,
                         dropout=0.3, seeds=[s.seed for s in specs])  # fmt: skip
        train(st, specs, feats.float(), iterations=20, batch=8)
        return probabilities(st, specs, feats.float(), [np.arange(5, 40)] * 3)

    torch.manual_seed(1)
    a = run()
    torch.manual_seed(2)  # the global generator must not matter
    b = run()
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_parameter_count_matches_a_stacked_model():
    for layers in (1, 3):
        stack = StackedLSTM([24], [11], 7, layers=layers, seeds=[0])
        assert sum(p.numel() for p in stack.parameters()) == parameter_count(24, 7, layers, 11)
    assert parameter_count(24, 400) == 4 * 400 * (24 + 400 + 1)  # one cell, no output layer


@pytest.mark.slow
def test_final_retargeter_trains_on_every_window_and_is_cached(tmp_path, monkeypatch):
    from retarget_lib import experiments, protocol

    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    run = _run_data()
    cfg = experiments.thesis_config(blendshapes=("smile",), hidden=100, direction="blstm")
    first = experiments.final_retargeter(cfg, run_data=run, profile_name="book")
    assert not first.cached and first.windows == 1000 and first.train_s > 0
    assert first.retargeter.config == experiments.profile("book").scale(cfg)
    again = experiments.final_retargeter(cfg, run_data=run, profile_name="book")
    assert again.cached and again.train_s == first.train_s and again.test_cost == first.test_cost
    assert first.test_cost == pytest.approx(experiments.test_cost(first.outputs, run))
    assert again.models == first.models and again.untrained == first.untrained
    frames = run.corpus.frames[:300]  # not a test sequence: the network itself, from the cache
    np.testing.assert_array_equal(
        again.retargeter.predict(frames), first.retargeter.predict(frames)
    )
    tests = protocol.split(run.corpus, seed=0).tests
    happy = run.corpus.frames[tests["happy"].index]
    np.testing.assert_array_equal(again.predict(happy), first.retargeter.predict(happy))
    np.testing.assert_array_equal(again.outputs["happy"], first.outputs["happy"])
    probs = again.first_stage_probabilities("happy", 240, "smile")
    direct = first.retargeter.first_stage_probabilities(happy, np.array([240]), "smile")
    # computed with the other probe frames in one batch: equal up to float32 rounding
    np.testing.assert_allclose(probs["backward"], direct["backward"][0], rtol=1e-5, atol=1e-7)
    with pytest.raises(ValueError, match="every 120th frame only"):
        again.first_stage_probabilities("happy", 250, "smile")
    files = sorted(
        p.relative_to(tmp_path).as_posix()
        for p in tmp_path.rglob("*")
        if p.is_file() and p.parts[-2] != "kernels"  # the compiled LSTM steps live here too
    )
    assert [f.split("/")[0] for f in files] == ["arrays", "networks", "records"]  # nothing partial
    (tmp_path / "networks" / files[1].split("/")[1]).unlink()  # the weights gone: trained again
    from retarget_lib.store import StoreMissWarning

    third = experiments.final_retargeter(cfg, run_data=run, profile_name="book")
    assert third.cached  # the record needs no weights
    with pytest.warns(StoreMissWarning, match="the weights of the network"):
        third.retargeter  # noqa: B018
    with pytest.raises(ValueError, match="final_retargeter: window=5 frames is too short"):
        experiments.final_retargeter(replace(cfg, steps=6), run_data=run, window=5, scale=False)


def test_prune_cache_deletes_what_no_code_reads_once_unused(tmp_path, monkeypatch):
    import time

    from retarget_lib import experiments, store

    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    run = _run_data()
    cfg = experiments.thesis_config(blendshapes=("smile",), hidden=100, first_iterations=300)
    experiments.cross_validate(cfg, run_data=run, profile_name="book")
    experiments.final_retargeter(cfg, run_data=run, profile_name="book")
    mine = set((tmp_path / "records").glob("*.json"))  # a result and a network of this version
    monkeypatch.setattr(experiments, "RESULTS_VERSION", experiments.RESULTS_VERSION + 1)
    experiments.cross_validate(cfg, run_data=run, profile_name="book")  # a newer checkout's
    (newer,) = set((tmp_path / "records").glob("*.json")) - mine
    monkeypatch.setattr(experiments, "RESULTS_VERSION", experiments.RESULTS_VERSION - 1)
    records, networks = tmp_path / "records", tmp_path / "networks"
    (records / "broken.json").write_text("{")
    (records / ".x.json.tmp").write_text("interrupted")
    (records / ".y.json.tmp").write_text("being written")
    (tmp_path / "corpus").mkdir()
    (tmp_path / "corpus" / "corpus-v0-olddatacode-0123.npz").write_bytes(b"other data code")
    month_ago, hour_ago = time.time() - 30 * 86400, time.time() - 2 * 3600
    every = [p for p in tmp_path.rglob("*") if p.is_file()]
    os.utime(records / ".x.json.tmp", (hour_ago, hour_ago))
    assert experiments.prune_cache() == {records / "broken.json": 1, records / ".x.json.tmp": 11}
    for path in every:  # nothing used for a month
        if path.exists():
            os.utime(path, (month_ago, month_ago))
    assert len(mine) == 2 and all(experiments._current_record(p) for p in mine)
    assert not experiments._current_record(newer)
    listed = experiments.prune_cache(dry_run=True)
    expected = {
        newer,
        records / ".y.json.tmp",
        tmp_path / "corpus" / "corpus-v0-olddatacode-0123.npz",
    }
    assert set(listed) == expected and all(p.exists() for p in expected)
    assert set(experiments.prune_cache()) == expected
    assert {p for p in records.glob("*.json")} == mine and len(list(networks.iterdir())) == 1
    assert experiments.cross_validate(cfg, run_data=run, profile_name="book").cached
    assert experiments.final_retargeter(cfg, run_data=run, profile_name="book").cached
    assert store.prune({"records": lambda p: True}, keep_days=0) == {}
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path / "none yet"))
    assert experiments.prune_cache() == {}


def test_the_book_corpus_is_stored_and_rebuilt_when_its_files_change(tmp_path, monkeypatch):
    from retarget_lib import cache, corpus

    run = _run_data()
    path = tmp_path / "corpus.npz"
    assert corpus.read(path) is None  # none yet
    corpus.write(path, run)
    back = corpus.read(path)
    assert back.fingerprint == run.fingerprint and back.corpus.names == run.corpus.names
    for name in ("frames", "weights", "labels", "dialog"):
        a, b = getattr(run.corpus, name), getattr(back.corpus, name)
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert np.array_equal(back.rig.deltas, run.rig.deltas) and back.corpus.fps == run.corpus.fps
    path.write_bytes(path.read_bytes()[:1000])  # a zip cut short
    assert corpus.read(path) is None
    path.write_bytes(b"not an npz")
    assert corpus.read(path) is None  # unreadable: built again
    session = tmp_path / "session"
    (session / "Session1").mkdir(parents=True)
    take = session / "Session1" / "take.txt"
    take.write_text("1 2 3")
    before = cache.files_key(session)
    assert cache.files_key(session) == before
    take.write_text("1 2 4")
    os.utime(take, ns=(1, 1))  # same size, other time: a new key
    assert cache.files_key(session) != before


def test_the_forget_gate_starts_with_a_bias_of_one():
    """One unit, all kernels zero, the candidate's bias b: the cell state after two steps is
    ``(sigmoid(1) + 1) * tanh(b) / 2``, as TensorFlow's BasicLSTMCell (forget bias 1) gives."""
    import torch

    stack = StackedLSTM([1], [2], 1, seeds=[0])
    b = 0.8
    with torch.no_grad():
        for p in stack.parameters():
            p.zero_()
        stack.biases[0][0, 0, 1] = b  # gates i, j, f, o: j is the candidate
        stack.out_weight[0, 0, 0] = 1.0
        scores = stack(torch.zeros(1, 2, 1, 1, dtype=stack.out_weight.dtype))
    c2 = (1 / (1 + np.exp(-1.0)) + 1) * np.tanh(b) / 2
    assert float(scores[0, 0, 0]) == pytest.approx(0.5 * np.tanh(c2), rel=1e-6)
