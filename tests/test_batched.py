"""The stacked LSTM's parts one by one: arguments, initial weights, dropout, batches, Adam,
subsets, export and the training loop's bookkeeping (the stack against torch's LSTM is in
test_rnn.py, the compiled steps in test_kernel.py)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import torch
from test_rnn import _autograd_layer, _exported_probabilities, _toy

from retarget_lib.rnn.batched import (
    ModelSpec,
    StackedLSTM,
    _adam,
    _batches,
    _quiet,
    lstm_layer,
    probabilities,
    reads_everything,
    stack_inputs,
    step_flops,
    train,
    train_one_by_one,
)


def _stack(specs, **kwargs) -> StackedLSTM:
    kwargs = {"hidden": 6, "seeds": [s.seed for s in specs], "dtype": torch.float64, **kwargs}
    return StackedLSTM([len(s.columns) for s in specs], [s.n_classes for s in specs], **kwargs)


def _message(func, *args, **kwargs) -> str:
    with pytest.raises(ValueError) as err:
        func(*args, **kwargs)
    return str(err.value)


# ---------------------------------------------------------------- arguments


def test_bad_stack_arguments_are_named_exactly():
    need = "StackedLSTM needs one input size and one class count per model"
    assert _message(StackedLSTM, [3, 4], [2], 5) == need
    assert _message(StackedLSTM, [], [], 5) == need
    for hidden, layers, dropout in [(0, 1, 0.0), (5, 0, 0.0), (5, 1, 1.0), (5, 1, -0.1)]:
        assert _message(StackedLSTM, [3], [2], hidden, layers, dropout) == (
            "StackedLSTM: need hidden >= 1, layers >= 1, 0 <= dropout < 1; "
            f"got {hidden}, {layers}, {dropout}"
        )
    StackedLSTM([3], [2], 1, 1, 0.99)  # the largest ones allowed


@pytest.mark.slow
def test_bad_inputs_of_a_stack_are_named_exactly():
    feats, specs = _toy()
    both = _stack(specs, bidirectional=True)
    x = torch.zeros(3, 4, 2, 12, dtype=torch.float64)
    assert _message(both, x) == "a bidirectional stack needs inputs of an odd number of frames"
    assert _message(both, None, first_inputs=x) == (
        "a bidirectional stack projects its own inputs: no first_inputs"
    )
    ragged = [specs[0], ModelSpec(specs[1].middles, specs[1].labels, 3, np.array([0]),
                                  specs[1].columns, 1)]  # fmt: skip
    assert _message(stack_inputs, ragged, 12) == (
        "models of one stack must read the same number of time steps, got {1, 3}"
    )
    stack = _stack(specs)
    assert _message(train, stack, specs[:2], feats, iterations=1, batch=2) == (
        "train: 2 specs for 3 models"
    )
    empty = [*specs[:2], ModelSpec(np.zeros(0, int), np.zeros(0, int), 11, np.array([-2, -1, 0]),
                                   specs[2].columns, 12)]  # fmt: skip
    assert _message(train, stack, empty, feats, iterations=1, batch=2) == (
        "train: every model needs at least one training example"
    )
    with pytest.raises(ValueError, match="zip"):  # one model per spec, none left over
        train_one_by_one([stack.export(0)], specs[:2], feats, iterations=1, batch=2)


# ---------------------------------------------------------------- weights


def test_initial_weights_are_glorot_uniform_drawn_in_float64_from_each_models_seed():
    """Per layer and direction one draw for the whole ``[x, h]`` kernel, then the output layer."""
    in_dims, n_classes, h = [7, 3], [4, 2], 5
    for bidirectional in (False, True):
        stack = StackedLSTM(in_dims, n_classes, h, layers=2, seeds=[21, 22],
                            bidirectional=bidirectional)  # fmt: skip
        d = 2 if bidirectional else 1
        for i, seed in enumerate([21, 22]):
            g = torch.Generator().manual_seed(seed)
            for k in range(2):
                n_in = in_dims[i] if k == 0 else d * h
                limit = math.sqrt(6.0 / (n_in + h + 4 * h))
                for row in (i, i + 2)[:d]:
                    block = torch.rand(n_in + h, 4 * h, generator=g, dtype=torch.float64) * 2 - 1
                    block *= limit
                    w_x = stack.input_kernels[k][row]
                    torch.testing.assert_close(w_x[:n_in], block[:n_in].float())
                    assert not w_x[n_in:].any()  # padded input rows stay zero
                    torch.testing.assert_close(stack.hidden_kernels[k][row], block[n_in:].float())
                    assert not stack.biases[k][row].any()
            limit = math.sqrt(6.0 / (d * h + n_classes[i]))
            out = torch.rand(d * h, n_classes[i], generator=g, dtype=torch.float64) * 2 - 1
            torch.testing.assert_close(
                stack.out_weight[i, :, : n_classes[i]], (out * limit).float()
            )
            assert not stack.out_weight[i, :, n_classes[i] :].any() and not stack.out_bias.any()
    assert not any(p.any() for p in StackedLSTM([3], [2], 4, initialise=False).parameters())
    assert all(p.any() for p in StackedLSTM([3], [2], 4).hidden_kernels)  # on by default


def test_every_tensor_of_a_stack_has_its_dtype_and_the_forget_bias_is_not_saved():
    stack = StackedLSTM([3, 5], [2, 4], 4, layers=2, dtype=torch.float64)
    assert all(p.dtype == torch.float64 for p in stack.parameters())
    assert stack.class_mask.dtype == stack.forget_bias.dtype == torch.float64
    assert "forget_bias" not in stack.state_dict()  # a constant, not a weight to store
    assert "class_mask" in stack.state_dict()


def test_a_subset_of_narrower_models_keeps_their_outputs_and_settings():
    """The chosen models read fewer inputs and have fewer classes than the stack's widest."""
    feats, specs = _toy()
    # model 1 reads 7 inputs: fewer than the widest model's 12 and than the 8 states of layer 2
    stack = _stack(specs, layers=2, hidden=8, dropout=0.25)
    q = [np.arange(5, 30)] * 3
    full = probabilities(stack, specs, feats, q)
    sub = stack.subset([1])
    assert (sub.in_dims, sub.n_classes, sub.hidden, sub.layers) == ([7], [3], 8, 2)
    assert sub.dropout == 0.25 and not sub.training
    assert sub.input_kernels[0].shape == (1, 7, 32) and sub.input_kernels[1].shape == (1, 8, 32)
    assert sub.out_weight.shape == (1, 8, 3)
    np.testing.assert_allclose(probabilities(sub, [specs[1]], feats, q[:1])[0], full[1])


@pytest.mark.slow
def test_an_exported_trained_model_keeps_its_trained_forget_gate_bias():
    feats, specs = _toy()
    stack = _stack(specs)
    train(stack, specs, feats, iterations=30, batch=16, learning_rate=0.01)
    assert stack.biases[0][:, 0, 12:18].abs().min() > 0  # the forget gates' biases have moved
    q = np.arange(5, 60)
    after = probabilities(stack, specs, feats, [q] * 3)
    for i, spec in enumerate(specs):
        exported = _exported_probabilities(stack.export(i), spec, feats, q)
        np.testing.assert_allclose(exported, after[i], atol=1e-12)


# ---------------------------------------------------------------- dropout


def test_dropout_scales_what_it_keeps_only_while_training_with_masks_from_the_generator():
    for dtype in (torch.float32, torch.float64):
        stack = StackedLSTM([4], [2], 3, dropout=0.4, dtype=dtype)
        seq = torch.rand(1, 5, 6, 4, dtype=dtype) + 1.0
        stack.eval()
        assert stack._dropped(seq, None) is seq
        stack.train()
        got = stack._dropped(seq, torch.Generator().manual_seed(9))
        keep = torch.rand((1, 6, 5, 4), generator=torch.Generator().manual_seed(9), dtype=dtype)
        torch.testing.assert_close(got, seq * (keep.transpose(1, 2) >= 0.4) / 0.6)
        assert 0.2 < float((got == 0).double().mean()) < 0.6  # about 40 % dropped
        assert StackedLSTM([4], [2], 3).train()._dropped(seq, None) is seq  # no dropout: as is


def test_bidirectional_dropout_training_repeats_exactly_for_a_seed():
    feats, specs = _toy()
    centred = [ModelSpec(s.middles, s.labels, s.n_classes, np.arange(-2, 3), s.columns, s.seed)
               for s in specs]  # fmt: skip

    def run():
        st = _stack(centred, dropout=0.3, bidirectional=True)
        return train(st, centred, feats, iterations=10, batch=8)

    torch.manual_seed(1)
    a = run()
    torch.manual_seed(2)  # the global generator must not matter
    np.testing.assert_array_equal(a, run())


# ---------------------------------------------------------------- one layer


def test_a_layer_passes_the_gradient_to_whichever_input_needs_it():
    torch.manual_seed(0)
    pre = torch.randn(2, 4, 3, 20, dtype=torch.float64)
    w_h = torch.randn(2, 5, 20, dtype=torch.float64) * 0.3
    for pre_grad, w_grad in [(True, False), (False, True)]:
        p, w = pre.clone().requires_grad_(pre_grad), w_h.clone().requires_grad_(w_grad)
        lstm_layer(p, w).square().sum().backward()
        p2, w2 = pre.clone().requires_grad_(pre_grad), w_h.clone().requires_grad_(w_grad)
        _autograd_layer(p2, w2).square().sum().backward()
        got, want = (p.grad, p2.grad) if pre_grad else (w.grad, w2.grad)
        torch.testing.assert_close(got, want)


def test_a_float32_layer_runs_forwards_and_backwards_without_warnings():
    """Several models and steps: every buffer the steps write into has its right shape."""
    torch.manual_seed(0)
    pre = torch.randn(3, 4, 2, 16)
    w_h = (torch.randn(3, 4, 16) * 0.3).requires_grad_()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for scratch in (False, True):
            with torch.no_grad():
                lstm_layer(pre.clone(), w_h, scratch=scratch)
        p = pre.clone().requires_grad_()
        lstm_layer(p, w_h).sum().backward()
    assert p.grad is not None and w_h.grad is not None


# ---------------------------------------------------------------- training loop


def test_batches_are_drawn_from_each_models_seed_plus_one_fifty_iterations_at_a_time():
    picks = list(_batches([10, 7], [3, 8], 120, 4, torch.device("cpu")))
    assert len(picks) == 120 and all(p.shape == (2, 4) for p in picks)
    for m, (n, seed) in enumerate([(10, 3), (7, 8)]):
        g = torch.Generator().manual_seed(seed + 1)
        want = torch.cat([torch.randint(n, (k, 4), generator=g) for k in (50, 50, 20)])
        torch.testing.assert_close(torch.stack([p[m] for p in picks]), want)
    assert list(_batches([10], [3], 0, 4, torch.device("cpu"))) == []


def test_training_returns_each_models_loss_per_iteration_and_shows_progress(capsys):
    feats, specs = _toy()
    one = [  # a single example each is enough
        ModelSpec(s.middles[:1], s.labels[:1], s.n_classes, s.offsets, s.columns, s.seed)
        for s in specs
    ]
    losses = train(_stack(one), one, feats, iterations=3, batch=2)
    assert losses.shape == (3, 3) and losses.dtype == np.float64 and (losses > 0).all()
    assert capsys.readouterr().err == ""  # quiet for short runs by default
    train(_stack(one), one, feats, iterations=2, batch=2, progress=True)
    err = capsys.readouterr().err
    assert "training: 100%" in err and "2/2" in err
    train(_stack(one), one, feats, iterations=1, batch=2, progress=True, description="smile")
    assert "smile: 100%" in capsys.readouterr().err
    nothing = train(_stack(one), one, feats, iterations=0, batch=2)
    assert nothing.shape == (0, 3) and nothing.dtype == np.float64


def test_progress_shows_by_default_from_200_iterations():
    assert _quiet(None, 199) and not _quiet(None, 200)
    assert not _quiet(True, 10) and _quiet(False, 500)


def test_adam_is_torchs_fused_step_at_the_given_rate():
    p = torch.nn.Parameter(torch.zeros(3))
    opt = _adam(iter([p]), 0.02)
    assert opt.defaults["fused"] is True and opt.defaults["lr"] == 0.02


def test_specs_with_int32_indices_train_alike_in_a_stack_and_one_by_one():
    feats, specs = _toy()
    narrow = [ModelSpec(s.middles.astype(np.int32), s.labels.astype(np.int32), s.n_classes,
                        s.offsets, s.columns, s.seed) for s in specs]  # fmt: skip
    stack = _stack(narrow)
    alone = [stack.export(i) for i in range(3)]
    train(stack, narrow, feats, iterations=5, batch=4)
    train_one_by_one(alone, narrow, feats, iterations=5, batch=4)
    q = np.arange(5, 30)
    after = probabilities(stack, narrow, feats, [q] * 3)
    for i, spec in enumerate(narrow):
        np.testing.assert_allclose(_exported_probabilities(alone[i], spec, feats, q), after[i],
                                   atol=1e-10)  # fmt: skip


# ---------------------------------------------------------------- helpers


def test_reads_everything_only_for_all_real_columns_in_order():
    feats = torch.zeros(10, 6)  # 5 real columns and the zero column
    every = torch.arange(5).expand(3, 5)
    assert reads_everything(feats, every)
    assert not reads_everything(feats, every.flip(1))
    assert not reads_everything(feats, every[:, :4])
    assert not reads_everything(feats, torch.arange(6).expand(3, 6))  # the zero column too


def test_step_arithmetic_counts_every_layer():
    # layer 1: 4 gates x 4 units over 10 inputs + 4 states; layers 2, 3: over 4 + 4
    assert step_flops(10, 4, 3) == 2 * (4 * 4 * (10 + 4) + 2 * 4 * 4 * 8)
    assert step_flops(10, 4) == 2 * 4 * 4 * 14
