"""Many small LSTM classifiers trained as one: stacked weights, batched matrix products.

The thesis trains every blendshape's models one after another (14 blendshapes x
2 directions x 1 + up to 11 stages). They share no weights, so they can be
stacked along a leading *model axis* ``M``: every weight matrix becomes a
``(M, rows, cols)`` tensor, every product a :func:`torch.bmm`, and one Adam
step on the sum of the models' losses advances each model exactly as it would
alone (Adam is elementwise, and the gradient of a sum of independent losses
is each model's own gradient).

Each model is the thesis's classifier, after TensorFlow's ``BasicLSTMCell``:
gates ``i, j, f, o`` from ``[x, h] @ kernel + bias``, a forget-gate bias of 1
added at run time, ``c = c * sigmoid(f + 1) + sigmoid(i) * tanh(j)``,
``h = tanh(c) * sigmoid(o)``; layers stacked; the last time step's ``h``
through a linear layer to class scores; softmax cross-entropy.

Each layer runs through :func:`lstm_layer`, whose backward pass through time
is written out by hand (checked against autograd and finite differences in
the tests), and prediction works out the gates in place: on this book's
2-core CPU that trains 1.2 to 1.7 times as fast as letting autograd record
every operation, and predicts up to twice as fast
(``benchmarks/bench_rnn_versions.py``). For float32 on the CPU, each step's
gate arithmetic runs as one compiled pass (:mod:`retarget_lib.rnn.kernel`);
the matrix products stay in torch.

Models of different sizes share one stack by padding: a model with fewer
input features reads zero columns (their weights get zero gradients and stay
unused), and a model with fewer classes has its extra scores masked to
``-inf``. Initialisation is per model, from the model's own seed, so a model
gets the same starting weights whatever stack it is trained in.
"""

from __future__ import annotations

import ctypes
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from . import kernel

FORGET_BIAS = 1.0
"""Added to the forget gate's pre-activation, as TensorFlow's ``BasicLSTMCell`` does."""

CHUNK_FLOATS = 2**20
"""Gate values per time step that prediction works on at once (4 MB in float32):
small enough to stay in a CPU core's cache. For the best setup that predicts
about 1.3 times as fast here as chunks of 2048 frames
(``benchmarks/bench_rnn_versions.py``)."""


ENV_MALLOC = "RETARGET_MALLOC"
_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4  # glibc's mallopt parameters (malloc.h)


@cache
def keep_freed_memory() -> bool:
    """Have glibc's malloc keep freed memory for reuse; whether it did (once per process).

    Every training iteration allocates and frees tensors of many megabytes.
    By default glibc gives blocks over its mmap threshold (at most 32 MB)
    fresh pages from the system and returns freed memory above its trim
    threshold, so the next iteration faults its pages in again, one by one,
    which can take a fifth of the training time
    (``benchmarks/bench_allocator.py`` measures it against glibc's defaults,
    in separate processes). With mmap off and trimming only
    above 2 GB, freed blocks are reused; the price is that the process stays
    at its peak memory. That is a change to the whole process, so it is
    opt-in: :func:`train` and :func:`probabilities` never call this; the
    book's runner (:mod:`retarget_lib.experiments`, before it trains) and
    the benchmarks do. ``RETARGET_MALLOC=system`` (or a C library without
    ``mallopt``) leaves the allocator as it is even then.
    """
    if os.environ.get(ENV_MALLOC, "keep") == "system":
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_MAX, 0) and mallopt(_M_TRIM_THRESHOLD, 2**31 - 1))


def lstm_layer(pre: torch.Tensor, w_h: torch.Tensor, *, scratch: bool = False) -> torch.Tensor:
    """One LSTM layer of every model over all its time steps: hidden states ``(M, S, B, H)``.

    ``pre`` ``(M, S, B, 4H)`` holds each step's input product, bias and
    forget bias (:meth:`StackedLSTM.project`), gates in TensorFlow's order
    ``i, j, f, o``; ``w_h`` ``(M, H, 4H)`` is the hidden kernel. When a
    gradient is wanted, the backward pass is written out by hand
    (:class:`_LSTMLayer`) rather than recorded operation by operation:
    autograd's version spends most of a CPU's time zero-filling the gradient
    of every time step's slice and joining the four gates' gradients.
    Without a gradient, ``scratch=True`` lets the gates be worked out in
    ``pre`` itself, which is then overwritten.
    """
    if torch.is_grad_enabled() and (pre.requires_grad or w_h.requires_grad):
        return _LSTMLayer.apply(pre, w_h)
    forward = _kernel_forward if kernel.active(pre) else _layer_forward
    return forward(pre, w_h, None, scratch=scratch)[0]


def _layer_forward(
    pre: torch.Tensor, w_h: torch.Tensor, acts: torch.Tensor | None, *, scratch: bool = False
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Hidden states ``(M, S, B, H)`` of one layer, and its cell states ``(S, M, B, H)`` if kept.

    With ``acts`` ``(S, M, B, 4H)`` given, each step's activated gates
    (``sigmoid(i), tanh(j), sigmoid(f), sigmoid(o)``) and cell state are
    kept for the backward pass; without, they are dropped after use (and
    with ``scratch``, computed in ``pre``).
    """
    m, steps, b, four = pre.shape
    hid = four // 4
    hs = pre.new_empty(m, steps, b, hid)
    cells = pre.new_empty(steps, m, b, hid) if acts is not None else None
    c = None
    for t in range(steps):
        if scratch and acts is None:
            g = pre[:, t]
            if t:
                g.baddbmm_(hs[:, t - 1], w_h)
        else:
            g = pre.new_empty(m, b, four) if acts is None else acts[t]
            if t:
                torch.baddbmm(pre[:, t], hs[:, t - 1], w_h, out=g)
            else:
                g.copy_(pre[:, 0])
        j = torch.tanh(g[..., hid : 2 * hid])
        g.sigmoid_()  # all four at once is faster than three slices; j's entry is put back below
        if acts is not None:
            g[..., hid : 2 * hid] = j
        i, _, f, o = g.split(hid, dim=2)
        c_new = i * j if cells is None else torch.mul(i, j, out=cells[t])
        if c is not None:
            c_new.addcmul_(f, c)
        c = c_new
        torch.mul(torch.tanh(c), o, out=hs[:, t])
    return hs, cells


def _kernel_forward(
    pre: torch.Tensor,
    w_h: torch.Tensor,
    acts: torch.Tensor | None,
    *,
    scratch: bool = False,
    tanh_cells: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """:func:`_layer_forward` with each step's gate arithmetic in one compiled pass.

    ``tanh_cells`` ``(S, M, B, H)``, when given, keeps each step's ``tanh(c)``
    for :func:`_kernel_backward`.
    """
    pre = pre.contiguous()  # the kernel reads rows of 4H contiguous gates
    m, steps, b, four = pre.shape
    hid = four // 4
    hs = pre.new_empty(m, steps, b, hid)
    cells = pre.new_empty(steps if acts is not None else 1, m, b, hid)
    rec = pre.new_empty(m, b, four) if steps > 1 else None
    gates = None if acts is not None or scratch else pre.new_empty(m, b, four)
    for t in range(steps):
        if t:
            torch.bmm(hs[:, t - 1], w_h, out=rec)
        if acts is not None:
            out, c_prev, c = acts[t], (cells[t - 1] if t else None), cells[t]
        else:  # one cell state, updated in place
            out = pre[:, t] if gates is None else gates
            c_prev, c = (cells[0] if t else None), cells[0]
        kernel.forward_step(
            pre[:, t], rec if t else None, out, c_prev, c,
            None if tanh_cells is None else tanh_cells[t], hs[:, t],
        )  # fmt: skip
    return hs, (cells if acts is not None else None)


class _LSTMLayer(torch.autograd.Function):
    """:func:`lstm_layer` with its backward pass through time written out."""

    @staticmethod
    def forward(ctx, pre: torch.Tensor, w_h: torch.Tensor) -> torch.Tensor:
        """Hidden states ``(M, S, B, H)``, keeping what the backward pass needs."""
        m, steps, b, four = pre.shape
        acts = pre.new_empty(steps, m, b, four)
        if kernel.active(pre):
            tanh_cells = pre.new_empty(steps, m, b, four // 4)
            hs, cells = _kernel_forward(pre, w_h, acts, tanh_cells=tanh_cells)
        else:
            tanh_cells = None
            hs, cells = _layer_forward(pre, w_h, acts)
        ctx.save_for_backward(w_h, acts, cells, hs, tanh_cells)
        return hs

    @staticmethod
    def backward(ctx, grad_hs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Gradients of ``pre`` and ``w_h`` from that of the hidden states, step by step backwards."""
        w_h, acts, cells, hs, tanh_cells = ctx.saved_tensors
        if tanh_cells is not None:
            return _kernel_backward(grad_hs, w_h, acts, cells, hs, tanh_cells)
        steps, m, b, four = acts.shape
        hid = four // 4
        d_pre = acts.new_empty(m, steps, b, four)  # filled step by step
        d_wh = torch.zeros_like(w_h)
        w_t = w_h.transpose(1, 2)
        dh = dc = None
        # Step by step, on (M, B, H) slices that stay in cache. A sigmoid gate
        # a = sigmoid(p) has slope a (1 - a), so its gradient is x - x a with
        # x = (gradient reaching a) * a; tanh(j) has slope 1 - j^2.
        for t in reversed(range(steps)):
            i, j, f, o = acts[t].split(hid, dim=2)
            dg = d_pre[:, t]
            gi, gj, gf, go = dg.split(hid, dim=2)
            tanh_c = torch.tanh(cells[t])
            gh = grad_hs[:, t] if dh is None else grad_hs[:, t] + dh
            u = gh * o
            v = u * tanh_c
            torch.addcmul(v, v, o, value=-1, out=go)  # through h = o tanh(c), o's slope
            # through tanh(c): dc += u (1 - tanh(c)^2), added to what reached c from step t + 1
            if dc is None:
                dc = torch.addcmul(u, v, tanh_c, value=-1)
            else:
                dc.add_(u).addcmul_(v, tanh_c, value=-1)
            x = dc * j * i
            torch.addcmul(x, x, i, value=-1, out=gi)
            x = dc * i
            torch.addcmul(x, x * j, j, value=-1, out=gj)
            if t:
                x = dc * cells[t - 1] * f
                torch.addcmul(x, x, f, value=-1, out=gf)
                dc = dc * f
                dh = torch.bmm(dg, w_t)
                d_wh.baddbmm_(hs[:, t - 1].transpose(1, 2), dg)
            else:
                gf.zero_()  # no previous cell state, so f has no effect
        return d_pre, d_wh


def _kernel_backward(
    grad_hs: torch.Tensor,
    w_h: torch.Tensor,
    acts: torch.Tensor,
    cells: torch.Tensor,
    hs: torch.Tensor,
    tanh_cells: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """:meth:`_LSTMLayer.backward` with each step's gate arithmetic in one compiled pass.

    The hidden kernel's gradient is one product over all steps at the end.
    """
    steps, m, b, four = acts.shape
    hid = four // 4
    grad_hs = grad_hs.contiguous()
    d_pre = acts.new_empty(m, steps, b, four)
    dc = acts.new_empty(m, b, hid)
    dh = acts.new_empty(m, b, hid) if steps > 1 else None
    w_t = w_h.transpose(1, 2)
    for t in reversed(range(steps)):
        later = t + 1 < steps
        kernel.backward_step(
            acts[t], cells[t - 1] if t else None, tanh_cells[t], grad_hs[:, t],
            dh if later else None, dc, later, d_pre[:, t],
        )  # fmt: skip
        if t:
            torch.bmm(d_pre[:, t], w_t, out=dh)
    if steps == 1:
        return d_pre, torch.zeros_like(w_h)
    before = hs[:, :-1].reshape(m, -1, hid).transpose(1, 2)  # h_0 .. h_{S-2}, model by model
    return d_pre, torch.bmm(before, d_pre[:, 1:].reshape(m, -1, four))


@dataclass(frozen=True, eq=False)
class ModelSpec:
    """What one classifier of a stack reads and learns.

    Attributes:
        middles: ``(n,)`` frame indices of its training examples (the frame predicted).
        labels: ``(n,)`` int class of each example.
        n_classes: number of classes.
        offsets: ``(S,)`` frame offsets from the predicted frame, in the order
            fed to the LSTM (the last one is normally 0, the predicted frame).
        columns: feature columns it reads.
        seed: seeds its initial weights and its mini-batches.
    """

    middles: np.ndarray
    labels: np.ndarray
    n_classes: int
    offsets: np.ndarray
    columns: np.ndarray
    seed: int


class StackedLSTM(nn.Module):
    """``M`` independent LSTM classifiers with stacked weights.

    With ``bidirectional``, each classifier is instead a bidirectional LSTM
    as ``torch.nn.LSTM(bidirectional=True)`` builds it (not the thesis's
    BLSTM, which multiplies the probabilities of two separate models): it
    reads a window of ``2k + 1`` frames centred on the predicted one, every
    layer runs once forwards and once backwards over the window, the next
    layer reads both directions' outputs side by side, and the class layer
    reads the two directions' states at the centre frame. The two directions
    of model ``i`` are rows ``i`` and ``M + i`` of each layer's kernels.

    Args:
        in_dims: input features of each model (padded to the largest).
        n_classes: classes of each model (padded to the largest, masked).
        hidden: hidden units of every layer (the thesis's "hidden layers").
        layers: stacked cells.
        dropout: probability of dropping each input value of every cell while training.
        seeds: one per model, for its initial weights.
        initialise: draw the initial weights (off: all zero, to be loaded).
        dtype: ``torch.float32`` normally; ``torch.float64`` for exact comparisons.
        bidirectional: torch-style bidirectional classifiers (see above).
    """

    class_mask: torch.Tensor  # a buffer: 0 for a model's classes, -inf for the padding

    def __init__(
        self,
        in_dims: list[int],
        n_classes: list[int],
        hidden: int,
        layers: int = 1,
        dropout: float = 0.0,
        seeds: list[int] | None = None,
        dtype: torch.dtype = torch.float32,
        *,
        initialise: bool = True,
        bidirectional: bool = False,
    ) -> None:
        super().__init__()
        m = len(in_dims)
        if m == 0 or len(n_classes) != m:
            raise ValueError("StackedLSTM needs one input size and one class count per model")
        if hidden < 1 or layers < 1 or not 0 <= dropout < 1:
            raise ValueError(
                f"StackedLSTM: need hidden >= 1, layers >= 1, 0 <= dropout < 1; "
                f"got {hidden}, {layers}, {dropout}"
            )
        self.in_dims, self.n_classes = list(in_dims), list(n_classes)
        self.hidden, self.layers, self.dropout = hidden, layers, dropout
        self.bidirectional = bidirectional
        d, c, h = max(in_dims), max(n_classes), hidden
        r = self.directions * m  # rows of each layer's weights: one per model and direction
        # the kernel of each layer in two parts, input rows and hidden rows
        self.input_kernels = nn.ParameterList(
            nn.Parameter(torch.zeros(r, d if k == 0 else self.directions * h, 4 * h, dtype=dtype))
            for k in range(layers)
        )
        self.hidden_kernels = nn.ParameterList(
            nn.Parameter(torch.zeros(r, h, 4 * h, dtype=dtype)) for _ in range(layers)
        )
        self.biases = nn.ParameterList(
            nn.Parameter(torch.zeros(r, 1, 4 * h, dtype=dtype)) for _ in range(layers)
        )
        self.out_weight = nn.Parameter(torch.zeros(m, self.directions * h, c, dtype=dtype))
        self.out_bias = nn.Parameter(torch.zeros(m, 1, c, dtype=dtype))
        mask = torch.zeros(m, 1, c, dtype=dtype)
        for i, k in enumerate(n_classes):
            mask[i, 0, k:] = -math.inf
        self.register_buffer("class_mask", mask)
        forget = torch.zeros(1, 1, 4 * h, dtype=dtype)
        forget[..., 2 * h : 3 * h] = FORGET_BIAS  # gates in TensorFlow's order i, j, f, o
        self.register_buffer("forget_bias", forget, persistent=False)
        seeds = list(range(m)) if seeds is None else list(seeds)
        if initialise:  # off when the weights are about to be overwritten
            with torch.no_grad():
                for i in range(m):
                    self._init_model(i, seeds[i])

    @property
    def n_models(self) -> int:
        """How many classifiers the stack holds."""
        return len(self.in_dims)

    @property
    def directions(self) -> int:
        """Directions each layer runs in: 2 when bidirectional, else 1."""
        return 2 if self.bidirectional else 1

    def _rows(self, indices: list[int]) -> list[int]:
        """The layer-weight rows of models ``indices``: each direction's, forwards first."""
        return [i + k * self.n_models for k in range(self.directions) for i in indices]

    def _init_model(self, i: int, seed: int) -> None:
        """Glorot-uniform kernels over the model's real rows and columns, zero biases."""
        g = torch.Generator().manual_seed(int(seed))
        h = self.hidden
        for k in range(self.layers):
            n_in = self.in_dims[i] if k == 0 else self.directions * h
            limit = math.sqrt(6.0 / (n_in + h + 4 * h))  # Glorot over the whole [x, h] kernel
            for row in self._rows([i]):
                block = (torch.rand(n_in + h, 4 * h, generator=g, dtype=torch.float64) * 2 - 1) * limit  # fmt: skip
                w_x, w_h = self.input_kernels[k], self.hidden_kernels[k]
                w_x[row] = 0  # rows of padded inputs stay zero
                w_x[row, :n_in] = block[:n_in].to(w_x.dtype)
                w_h[row] = block[n_in:].to(w_h.dtype)
        c, width = self.n_classes[i], self.directions * h
        limit = math.sqrt(6.0 / (width + c))
        out = (torch.rand(width, c, generator=g, dtype=torch.float64) * 2 - 1) * limit
        self.out_weight[i] = 0
        self.out_weight[i, :, :c] = out.to(self.out_weight.dtype)

    def forward(
        self,
        x: torch.Tensor | None,
        first_inputs: torch.Tensor | None = None,
        generator: torch.Generator | None = None,
    ) -> torch.Tensor:
        """Class scores ``(M, B, C)`` for inputs ``(M, S, B, D)`` (padded classes at ``-inf``).

        Inputs are time-major within each model (see :func:`gather_inputs`).
        ``first_inputs`` ``(M, S, B, 4H)``, when given, replaces the first
        layer's input product (see :meth:`project`); ``x`` is then not used,
        and outside autograd ``first_inputs`` is overwritten. ``generator``
        draws the dropout masks while training (so that a seeded run repeats
        exactly).
        """
        if self.bidirectional:
            if first_inputs is not None:
                raise ValueError("a bidirectional stack projects its own inputs: no first_inputs")
            return self._both_ways(x, generator)
        seq = x
        for k, w_h in enumerate(self.hidden_kernels):
            if k == 0 and first_inputs is not None:
                pre = first_inputs
            else:
                assert seq is not None
                pre = self.project(self._dropped(seq, generator), k)
            seq = lstm_layer(pre, w_h, scratch=True)
        assert seq is not None
        return self._scores(seq[:, -1])

    def _both_ways(self, x: torch.Tensor | None, generator: torch.Generator | None) -> torch.Tensor:
        """Class scores of bidirectional classifiers for windows ``(M, S, B, D)`` centred on the frame."""
        if x is None or x.shape[1] % 2 == 0:
            raise ValueError("a bidirectional stack needs inputs of an odd number of frames")
        m, centre, seq = self.n_models, x.shape[1] // 2, x
        for k, w_h in enumerate(self.hidden_kernels):
            both = torch.cat([seq, seq.flip(1)])  # forwards, then the same window backwards
            if k + 1 == self.layers:  # the last layer need only reach the centre frame each way
                both = both[:, : centre + 1]
            hs = lstm_layer(self.project(self._dropped(both, generator), k), w_h, scratch=True)
            if k + 1 < self.layers:  # each frame's two outputs side by side, in time order
                seq = torch.cat([hs[:m], hs[m:].flip(1)], dim=-1)
        return self._scores(torch.cat([hs[:m, -1], hs[m:, -1]], dim=-1))

    def _dropped(self, seq: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        """A cell's inputs ``(R, S, B, D)`` with dropout applied while training."""
        if not (self.training and self.dropout):
            return seq
        r, steps, b, d = seq.shape  # masks drawn example-major, as before
        keep = torch.rand((r, b, steps, d), generator=generator, device=seq.device, dtype=seq.dtype)
        return seq * (keep.transpose(1, 2) >= self.dropout) / (1.0 - self.dropout)

    def _scores(self, h: torch.Tensor) -> torch.Tensor:
        """Class scores ``(M, B, C)`` from the last states ``(M, B, H)`` (both directions' when bidirectional)."""
        return torch.baddbmm(self.out_bias + self.class_mask, h, self.out_weight)

    def project(self, x: torch.Tensor, layer: int = 0) -> torch.Tensor:
        """A layer's gate pre-activations from its inputs: ``x @ W_x + b``, forget bias included.

        ``(M, ..., 4H)`` for inputs ``(M, ..., D)``.
        """
        m, n_in = x.shape[0], x.shape[-1]
        flat = x.reshape(m, -1, n_in)
        bias = self.biases[layer] + self.forget_bias
        out = torch.baddbmm(bias, flat, self.input_kernels[layer])
        return out.reshape(*x.shape[:-1], -1)

    def subset(self, indices: list[int]) -> StackedLSTM:
        """A new stack holding copies of the models ``indices`` of this one."""
        device = self.out_weight.device
        idx = torch.as_tensor(indices, dtype=torch.long, device=device)
        rows = torch.as_tensor(self._rows(indices), dtype=torch.long, device=device)
        dtype = self.out_weight.dtype
        out = StackedLSTM(
            [self.in_dims[i] for i in indices],
            [self.n_classes[i] for i in indices],
            self.hidden,
            self.layers,
            self.dropout,
            dtype=dtype,
            initialise=False,
            bidirectional=self.bidirectional,
        ).to(device)
        width_in = max(out.in_dims)
        width_out = max(out.n_classes)
        with torch.no_grad():
            for k in range(self.layers):
                w_x = self.input_kernels[k][rows]
                out.input_kernels[k].copy_(w_x[:, :width_in] if k == 0 else w_x)
                out.hidden_kernels[k].copy_(self.hidden_kernels[k][rows])
                out.biases[k].copy_(self.biases[k][rows])
            out.out_weight.copy_(self.out_weight[idx][:, :, :width_out])
            out.out_bias.copy_(self.out_bias[idx][:, :, :width_out])
        return out.eval()

    def export(self, i: int) -> nn.Module:
        """Model ``i`` as a standard ``nn.LSTM`` + ``nn.Linear`` (same outputs, float64 or not)."""
        return _Exported(self, i)


class _Exported(nn.Module):
    """One classifier of a stack as ``torch.nn.LSTM`` and ``torch.nn.Linear`` (batch first)."""

    def __init__(self, stack: StackedLSTM, i: int) -> None:
        super().__init__()
        h, dtype = stack.hidden, stack.out_weight.dtype
        self.in_dim, self.n_classes = stack.in_dims[i], stack.n_classes[i]
        self.bidirectional = stack.bidirectional
        self.lstm = nn.LSTM(
            self.in_dim, h, num_layers=stack.layers, batch_first=True, dtype=dtype,
            bidirectional=stack.bidirectional,
        )  # fmt: skip
        self.linear = nn.Linear(stack.directions * h, self.n_classes, dtype=dtype)
        order = [0, 2, 1, 3]  # TF gates (i, j, f, o) -> torch's (i, f, g=j, o)
        with torch.no_grad():
            for k in range(stack.layers):
                n_in = self.in_dim if k == 0 else stack.directions * h
                for row, suffix in zip(stack._rows([i]), ("", "_reverse"), strict=False):
                    w_x = stack.input_kernels[k][row, :n_in].T.reshape(4, h, n_in)[order]
                    w_h = stack.hidden_kernels[k][row].T.reshape(4, h, h)[order]
                    b = stack.biases[k][row, 0].reshape(4, h).clone()
                    b[2] += FORGET_BIAS
                    name = f"l{k}{suffix}"
                    getattr(self.lstm, f"weight_ih_{name}").copy_(w_x.reshape(4 * h, n_in))
                    getattr(self.lstm, f"weight_hh_{name}").copy_(w_h.reshape(4 * h, h))
                    getattr(self.lstm, f"bias_ih_{name}").copy_(b[order].reshape(-1))
                    # one bias per gate, as in the stack: torch's second bias stays at zero
                    getattr(self.lstm, f"bias_hh_{name}").zero_().requires_grad_(False)
            self.linear.weight.copy_(stack.out_weight[i, :, : self.n_classes].T)
            self.linear.bias.copy_(stack.out_bias[i, 0, : self.n_classes])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Scores ``(B, C)`` for inputs ``(B, S, D)`` (a centred window when bidirectional)."""
        out, _ = self.lstm(x)
        return self.linear(out[:, x.shape[1] // 2] if self.bidirectional else out[:, -1])


def parameter_count(inputs: int, hidden: int, layers: int = 1, classes: int = 0) -> int:
    """Weights of one classifier: ``layers`` cells of ``hidden`` units on ``inputs``, then ``classes`` outputs.

    A cell has ``4 H (D + H + 1)`` weights (four gates, one bias each, as in
    TensorFlow's basic cell); the cells after the first read the previous
    cell's ``H`` outputs; the output layer has ``(H + 1) C``.
    """
    cells = 4 * hidden * (inputs + hidden + 1) + (layers - 1) * 4 * hidden * (2 * hidden + 1)
    return cells + (hidden + 1) * classes


def step_flops(inputs: int, hidden: int, layers: int = 1) -> int:
    """Floating-point operations of one LSTM time step for one example (the matrix products only)."""
    return 2 * (4 * hidden * (inputs + hidden) + (layers - 1) * 4 * hidden * 2 * hidden)


def window_flops(
    inputs: int, hidden: int, layers: int, steps: int, *, bidirectional: bool = False
) -> int:
    """Floating-point operations of one classifier's forward pass over one example's window.

    The matrix products only: :func:`step_flops` per time step, or for a
    bidirectional classifier two directions per layer over ``2 steps - 1``
    frames, each later layer reading both directions' outputs, and the last
    layer running only up to the centre frame.
    """
    if not bidirectional:
        return step_flops(inputs, hidden, layers) * steps
    total = 0
    for k in range(layers):
        n_in = inputs if k == 0 else 2 * hidden
        frames = steps if k + 1 == layers else 2 * steps - 1
        total += 2 * 2 * 4 * hidden * (n_in + hidden) * frames
    return total


def reads_everything(features: torch.Tensor, columns: torch.Tensor) -> bool:
    """Whether every model's ``columns`` ``(M, D)`` are all of ``features``' real columns, in order."""
    n = features.shape[1] - 1
    every = torch.arange(n, device=columns.device)
    return columns.shape[1] == n and bool((columns == every).all())


def gather_inputs(
    features: torch.Tensor,
    middles: torch.Tensor,
    offsets: torch.Tensor,
    columns: torch.Tensor,
    everything: bool | None = None,
) -> torch.Tensor:
    """Inputs ``(M, S, B, D)`` for frames ``middles`` ``(M, B)``, time steps before examples.

    ``features`` is ``(T, F + 1)`` with a last column of zeros that padded
    ``columns`` ``(M, D)`` point to; ``offsets`` is ``(M, S)``. ``everything``
    is :func:`reads_everything` of the columns, worked out here when not
    given (callers in a loop pass it, so that a GPU is not waited for).
    """
    frames = middles.unsqueeze(1) + offsets.unsqueeze(-1)  # (M, S, B)
    flat = frames.reshape(-1)
    if reads_everything(features, columns) if everything is None else everything:
        # whole rows of the contiguous features, then a view without the zero
        # column: index_select copies rows of a strided source element by
        # element, several times slower than this
        rows = features.index_select(0, flat)[:, :-1]
        return rows.view(*frames.shape, rows.shape[1])
    # rows first, then each model's columns: twice as fast as one fancy index
    m, width = columns.shape
    rows = features.index_select(0, flat).view(m, -1, features.shape[1])
    picked = torch.gather(rows, 2, columns[:, None, :].expand(m, rows.shape[1], width))
    return picked.view(*frames.shape, width)


def combined_seed(*parts: int) -> int:
    """One 32-bit seed from several integers (NumPy's ``SeedSequence``)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0])


def _padded(arrays: list[np.ndarray], fill: int | None) -> torch.Tensor:
    """Arrays as the rows of one ``int64`` tensor, short ones padded with ``fill`` (None: their last value)."""
    width = max(len(a) for a in arrays)
    out = np.full((len(arrays), width), 0 if fill is None else fill, dtype=np.int64)
    for i, a in enumerate(arrays):
        out[i, : len(a)] = a
        if fill is None and len(a):
            out[i, len(a) :] = a[-1]
    return torch.from_numpy(out)


def stack_inputs(specs: list[ModelSpec], zero_column: int) -> tuple[torch.Tensor, torch.Tensor]:
    """``(offsets (M, S), columns (M, D))`` of a list of specs, columns padded with ``zero_column``."""
    steps = {len(s.offsets) for s in specs}
    if len(steps) != 1:
        raise ValueError(
            f"models of one stack must read the same number of time steps, got {steps}"
        )
    offsets = torch.from_numpy(np.stack([np.asarray(s.offsets, dtype=np.int64) for s in specs]))
    return offsets, _padded([np.asarray(s.columns) for s in specs], zero_column)


def _batches(
    sizes: list[int], seeds: list[int], iterations: int, batch: int, device: torch.device
) -> Iterator[torch.Tensor]:
    """Each iteration's ``(M, B)`` example indices: model ``m`` draws from ``range(sizes[m])``.

    Every model has its own generator (from its seed), drawn 50 iterations at
    a time, so a model gets the same batches alone or in any stack.
    """
    gens = [torch.Generator().manual_seed(int(seed) + 1) for seed in seeds]
    for start in range(0, iterations, 50):
        todo = min(50, iterations - start)
        picks = torch.stack(
            [
                torch.randint(n, (todo, batch), generator=g)
                for n, g in zip(sizes, gens, strict=True)
            ],
            dim=1,
        ).to(device)  # (todo, M, B)
        yield from picks


def train(
    stack: StackedLSTM,
    specs: list[ModelSpec],
    features: torch.Tensor,
    *,
    iterations: int,
    batch: int,
    learning_rate: float = 0.001,
    progress: bool | None = None,
    description: str = "training",
) -> np.ndarray:
    """Train every model of ``stack`` on its spec with Adam; returns each model's loss per iteration.

    The losses are ``(iterations, M)``: column ``m`` is model ``m``'s mean
    cross-entropy over its mini-batch.

    Each model draws its own mini-batch (``batch`` examples with replacement
    from its own examples) every iteration, from a generator seeded by its
    spec's seed, so a model sees the same batches alone or in any stack.
    ``features`` ``(T, F + 1)`` lives on the device to train on; its last
    column must be zeros (see :func:`gather_inputs`).
    """
    if len(specs) != stack.n_models:
        raise ValueError(f"train: {len(specs)} specs for {stack.n_models} models")
    if any(len(s.middles) == 0 for s in specs):
        raise ValueError("train: every model needs at least one training example")
    device = features.device
    offsets, columns = (t.to(device) for t in stack_inputs(specs, features.shape[1] - 1))
    middles = _padded([np.asarray(s.middles) for s in specs], 0).to(device)
    labels = _padded([np.asarray(s.labels) for s in specs], 0).to(device)
    sizes = [len(s.middles) for s in specs]
    masks = torch.Generator(device=device).manual_seed(
        combined_seed(*(s.seed for s in specs))
    )  # dropout masks: the same for the same stack of models
    everything = reads_everything(features, columns)
    optimiser = _adam(stack.parameters(), learning_rate)
    rows = torch.arange(len(specs), device=device)[:, None]
    losses: list[torch.Tensor] = []
    stack.train()
    with tqdm(total=iterations, desc=description, disable=_quiet(progress, iterations)) as bar:
        for pick in _batches(sizes, [s.seed for s in specs], iterations, batch, device):
            x = gather_inputs(features, middles[rows, pick], offsets, columns, everything)
            scores = stack(x, generator=masks)
            y = labels[rows, pick]
            loss = nn.functional.cross_entropy(
                scores.reshape(-1, scores.shape[-1]), y.reshape(-1), reduction="none"
            )
            each = loss.reshape(len(specs), batch).mean(dim=1)
            optimiser.zero_grad(set_to_none=True)
            each.sum().backward()
            optimiser.step()
            losses.append(each.detach())  # read back once at the end, not every iteration
            bar.update()
    stack.eval()
    if not losses:
        return np.zeros((0, len(specs)))
    return torch.stack(losses).cpu().numpy().astype(np.float64)


@torch.inference_mode()
def probabilities(
    stack: StackedLSTM,
    specs: list[ModelSpec],
    features: torch.Tensor,
    queries: list[np.ndarray],
    *,
    chunk: int | None = None,
    group: int = 16,
) -> list[np.ndarray]:
    """Class probabilities of every model on its own query frames: one ``(n_i, C_i)`` array each.

    When all models read the same frames (the first stage), each frame's
    first-layer input product is computed once instead of once per window and
    time step. Models with ragged numbers of queries (the second stage) run
    in groups of similar size, so that little work goes into padding.
    Queries go through in chunks of ``chunk`` frames per model; by default
    as many as keep one step's gates near :data:`CHUNK_FLOATS` values.
    """
    device = features.device
    offsets, columns = (t.to(device) for t in stack_inputs(specs, features.shape[1] - 1))
    out = [np.zeros((len(q), c)) for q, c in zip(queries, stack.n_classes, strict=True)]
    order = sorted(range(len(queries)), key=lambda i: len(queries[i]))
    stack.eval()
    everything = reads_everything(features, columns)
    shared = not stack.bidirectional and all(np.array_equal(queries[0], q) for q in queries[1:])
    size = len(order) if shared else group
    for g in range(0, len(order), size):
        members = [i for i in order[g : g + size] if len(queries[i])]
        if not members:
            continue
        sub = stack if members == list(range(stack.n_models)) else stack.subset(members)
        idx = torch.as_tensor(members, device=device)
        padded = _padded([np.asarray(queries[i]) for i in members], None).to(device)  # real frames
        per_chunk = chunk or max(64, CHUNK_FLOATS // (len(members) * 4 * stack.hidden))
        for lo in range(0, padded.shape[1], per_chunk):
            block = padded[:, lo : lo + per_chunk]
            if shared:  # every model reads the same frames: project each frame once, not per window
                frames = block[:1, None, :] + offsets[idx][:, :, None]  # (M, S, B)
                unique, where = torch.unique(frames, return_inverse=True)
                x = features[unique][:, columns[idx]].permute(1, 0, 2)  # (M, U, D)
                projected = sub.project(x)  # (M, U, 4H)
                rows = torch.arange(len(members), device=device)[:, None, None]
                scores = sub(None, first_inputs=projected[rows, where])
            else:
                scores = sub(gather_inputs(features, block, offsets[idx], columns[idx], everything))
            p = torch.softmax(scores, dim=-1).double().cpu().numpy()
            for k, i in enumerate(members):
                n = min(len(queries[i]) - lo, block.shape[1])
                if n > 0:
                    out[i][lo : lo + n] = p[k, :n, : stack.n_classes[i]]
    return out


def _adam(parameters: Iterator[nn.Parameter], learning_rate: float) -> torch.optim.Adam:
    """Adam as the thesis uses it, in torch's fused form: one pass over each tensor per step.

    The fused step does the same arithmetic as the default one; on the stacks
    here it makes training about a third faster on a CPU.
    """
    return torch.optim.Adam(parameters, lr=learning_rate, fused=True)


def _quiet(progress: bool | None, iterations: int) -> bool:
    """tqdm's ``disable``: shown when asked, or by default for runs of 200 iterations or more."""
    return not (progress if progress is not None else iterations >= 200)


def train_one_by_one(
    models: list[nn.Module],
    specs: list[ModelSpec],
    features: torch.Tensor,
    *,
    iterations: int,
    batch: int,
    learning_rate: float = 0.001,
) -> None:
    """The thesis's way: train each exported model (:meth:`StackedLSTM.export`) alone, in turn.

    Each model draws the same mini-batches as in :func:`train`, so the two
    give the same weights up to floating-point rounding. The benchmark times
    this loop against :func:`train`.
    """
    for model, spec in zip(models, specs, strict=True):
        offsets, columns = stack_inputs([spec], features.shape[1] - 1)
        offsets, columns = offsets.to(features.device), columns.to(features.device)
        middles = torch.from_numpy(np.asarray(spec.middles, dtype=np.int64)).to(features.device)
        labels = torch.from_numpy(np.asarray(spec.labels, dtype=np.int64)).to(features.device)
        optimiser = _adam(model.parameters(), learning_rate)
        model.train()
        for pick in _batches([len(middles)], [spec.seed], iterations, batch, features.device):
            x = gather_inputs(features, middles[pick], offsets, columns)[0].transpose(0, 1)
            loss = nn.functional.cross_entropy(model(x), labels[pick[0]])
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
        model.eval()
