"""The compiled LSTM step (rnn/lstm_cell.c through rnn/kernel.py) against torch's arithmetic."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_rnn import _autograd_layer  # the layer in plain operations, for autograd

from retarget_lib.rnn import kernel
from retarget_lib.rnn.batched import ModelSpec, StackedLSTM, lstm_layer, train

needs_kernel = pytest.mark.skipif(
    kernel._compiler() is None, reason="no C compiler: the LSTM steps run as torch operations"
)


@needs_kernel
def test_the_kernel_is_built_and_runs_where_there_is_a_compiler(tmp_path):
    assert kernel.name() == "c"
    assert kernel.active(torch.zeros(1)) and not kernel.active(torch.zeros(1, dtype=torch.float64))
    first = kernel.build(kernel._compiler(), tmp_path)
    again = kernel.build(kernel._compiler(), tmp_path)
    assert first == again and first.parent == tmp_path  # built once, then found


@needs_kernel
def test_pruning_deletes_only_old_builds_this_source_and_cpu_never_load(tmp_path, monkeypatch):
    import os
    import time

    from retarget_lib import experiments

    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    monkeypatch.delenv(kernel.ENV_DIR, raising=False)
    current = kernel.build(kernel._compiler(), kernel.kernel_dir())
    assert current.parent == tmp_path / "kernels" and kernel.current(current)
    stale = current.parent / "lstm_cell-0123456789abcdef.so"  # an older source's, or another CPU's
    stale.write_bytes(b"old build")
    recent = current.parent / "lstm_cell-fedcba9876543210.so"  # another checkout's, in use
    recent.write_bytes(b"in use")
    assert not kernel.current(stale) and not kernel.current(recent)
    month_ago = time.time() - 30 * 86400
    for path in (stale, current):
        os.utime(path, (month_ago, month_ago))
    assert experiments.prune_cache(dry_run=True) == {stale: 9}
    assert stale.exists()
    assert experiments.prune_cache() == {stale: 9}
    assert not stale.exists() and current.exists() and recent.exists()
    assert experiments.prune_cache() == {}


def test_a_compiler_that_fails_is_named_with_its_message(tmp_path):
    with pytest.raises(RuntimeError, match=r"lstm_cell\.c"):
        kernel.build("false", tmp_path)
    assert not list(tmp_path.glob("*.so"))  # nothing half-built is left to load


@needs_kernel
@pytest.mark.parametrize(
    ("steps", "models", "batch", "hidden"), [(1, 3, 7, 5), (2, 4, 33, 32), (6, 2, 100, 17)]
)
def test_kernel_steps_match_float64_arithmetic_forwards_and_backwards(steps, models, batch, hidden):
    gen = torch.Generator().manual_seed(steps)
    pre = 3 * torch.randn(models, steps, batch, 4 * hidden, generator=gen)  # gates up to saturation
    w_h = 0.5 * torch.randn(models, hidden, 4 * hidden, generator=gen)
    upstream = torch.randn(models, steps, batch, hidden, generator=gen)
    exact = [t.double().requires_grad_() for t in (pre, w_h)]
    expected = _autograd_layer(*exact)
    grads = torch.autograd.grad(expected, exact, upstream.double(), materialize_grads=True)
    ours = [t.clone().requires_grad_() for t in (pre, w_h)]
    out = lstm_layer(*ours)
    got = torch.autograd.grad(out, ours, upstream)
    torch.testing.assert_close(out.double(), expected, rtol=0, atol=1e-6)
    for g, e in zip(got, grads, strict=True):
        torch.testing.assert_close(g.double(), e, rtol=1e-5, atol=1e-5 * float(e.abs().max()))
    with torch.no_grad():  # prediction, in place and not
        torch.testing.assert_close(lstm_layer(pre.clone(), w_h, scratch=True), out.detach())
        torch.testing.assert_close(lstm_layer(pre, w_h), out.detach())


@needs_kernel
def test_the_vectorised_build_gives_the_same_bits_as_plain_scalar_code(tmp_path, monkeypatch):
    """The compiler fuses no multiply-add of its own, so SIMD width and flags change no result."""
    best = kernel._library()
    monkeypatch.setattr(kernel, "_ATTEMPTS", kernel._ATTEMPTS[-1:])  # -O2, no -march
    plain = kernel.load(kernel.build(kernel._compiler(), tmp_path))
    gen = torch.Generator().manual_seed(5)
    pre = 3 * torch.randn(3, 4, 37, 4 * 32, generator=gen)
    w_h = 0.5 * torch.randn(3, 32, 4 * 32, generator=gen)
    upstream = torch.randn(3, 4, 37, 32, generator=gen)
    results = []
    for lib in (best, plain):
        monkeypatch.setattr(kernel, "_library", lambda lib=lib: lib)
        ours = [t.clone().requires_grad_() for t in (pre, w_h)]
        out = lstm_layer(*ours)
        results.append([out, *torch.autograd.grad(out, ours, upstream)])
    for a, b in zip(*results, strict=True):
        assert torch.equal(a, b)


@needs_kernel
def test_extreme_gate_values_saturate_instead_of_overflowing():
    pre = torch.tensor([-1e4, -100.0, -88.0, 0.0, 88.0, 100.0, 1e4, 1e-30]).repeat_interleave(4)
    pre = pre.reshape(1, 1, 8, 4)  # hidden 1: each row is one value in all four gates
    h = lstm_layer(pre, torch.zeros(1, 1, 4))
    exact = _autograd_layer(pre.double(), torch.zeros(1, 1, 4, dtype=torch.float64))
    assert torch.isfinite(h).all()
    torch.testing.assert_close(h.double(), exact, rtol=0, atol=1e-7)


@needs_kernel
def test_loading_the_kernel_keeps_subnormal_numbers():
    kernel.name()  # loaded
    tiny = np.float32(1e-45)
    assert tiny * np.float32(1.0) > 0 and torch.tensor(1e-40) * 1 > 0  # no flush-to-zero


@pytest.mark.slow
@needs_kernel
def test_a_stack_trains_the_same_with_the_kernel_or_torch_steps():
    gen = np.random.default_rng(0)
    feats = torch.cat([torch.randn(200, 6), torch.zeros(200, 1)], dim=1)
    specs = [
        ModelSpec(
            np.arange(10, 190), gen.integers(0, 3, 180), 3, np.arange(-3, 1), np.arange(c), seed
        )
        for c, seed in ((6, 1), (4, 2))
    ]

    def trained(bidirectional: bool) -> list[torch.Tensor]:
        offsets = np.arange(-2, 3) if bidirectional else None
        run = [
            ModelSpec(
                s.middles, s.labels, 3, offsets if bidirectional else s.offsets, s.columns, s.seed
            )
            for s in specs
        ]
        stack = StackedLSTM(
            [6, 4], [3, 3], hidden=8, layers=2, seeds=[1, 2], bidirectional=bidirectional
        )
        losses = train(stack, run, feats, iterations=30, batch=16)
        return [torch.tensor(losses), *(p.detach() for p in stack.parameters())]

    for bidirectional in (False, True):
        ours = trained(bidirectional)
        with kernel.torch_steps():
            theirs = trained(bidirectional)
        for a, b in zip(ours, theirs, strict=True):
            torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


@needs_kernel
def test_a_tensor_of_the_wrong_layout_is_refused_by_name():
    gates, states = torch.zeros(2, 3, 8), torch.zeros(2, 3, 2)
    with pytest.raises(ValueError, match="c_prev"):
        kernel.forward_step(gates, None, gates, states.double(), states, None, states)
    with pytest.raises(ValueError, match="grad_h"):
        kernel.backward_step(
            gates, None, states, torch.zeros(2, 3, 4)[..., ::2], None, states, False, gates
        )
