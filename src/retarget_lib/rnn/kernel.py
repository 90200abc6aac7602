"""The LSTM's per-element gate arithmetic as one compiled pass per time step (``lstm_cell.c``).

:mod:`retarget_lib.rnn.batched` leaves the matrix products to torch and, for
``float32`` tensors on the CPU, hands each step's gate arithmetic to the two
C functions of ``lstm_cell.c``: one pass over the gates instead of the ten
(forwards) and twenty (backwards) separate torch operations, each of which
reads and writes whole tensors (``benchmarks/bench_rnn_versions.py`` times the
two against each other and against the previous commit's code). Its exp is
its own polynomial rather than the C library's, which is no faster here and
not vectorised everywhere.

The C file is compiled at first use with the system's C compiler (``CC``,
else ``cc``), vectorised for this CPU and threaded with OpenMP where the
compiler can, into the ``kernels`` folder of the local cache
(:func:`retarget_lib.cache.cache_dir`; ``RETARGET_KERNELS`` elsewhere),
under a name that hashes the source, the flags, the compiler and the CPU, so a stale or foreign build is never loaded. ``scripts/setup.sh``
installs Debian's gcc where no compiler is found. Without one, or with
``RETARGET_KERNEL=torch``, every step runs as torch operations: the same
formulas, equal up to float32 rounding (the tests hold the two to each other
at 1e-6), so a chapter's printed digits can differ in the last places.
:func:`name` says which one runs; a record notes it in its provenance.
"""

from __future__ import annotations

import ctypes
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import torch

from ..cache import cache_dir, digest

ENV_KERNEL = "RETARGET_KERNEL"
ENV_DIR = "RETARGET_KERNELS"
SOURCE = Path(__file__).with_name("lstm_cell.c")

# Compile flags, best first: vectorised for this CPU and threaded with OpenMP
# (torch's own OpenMP runtime, already loaded, serves it), then without
# OpenMP, then plain C. -fno-trapping-math (torch is built with it too) lets
# gcc turn the clamp of exp's argument into vector min/max: without it gcc
# vectorises neither loop for AVX2, and the steps ran 3.5 times as slowly on
# an AVX2-only CPU. -ffp-contract=off keeps the compiler from fusing a * b + c
# on its own, which it does in different places in vector and scalar code:
# the only fused operations are the source's explicit fmaf, so every build
# (vectorised or not, any SIMD width) gives the same bits. No -ffast-math:
# linked in, it would flush subnormal numbers to zero in the whole process.
_ATTEMPTS: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...] = (
    (
        ("-O3", "-march=native", "-fno-trapping-math", "-ffp-contract=off", "-fopenmp"),
        ("-fopenmp", "-lm"),
    ),
    (("-O3", "-march=native", "-fno-trapping-math", "-ffp-contract=off"), ("-lm",)),
    (("-O2", "-ffp-contract=off"), ("-lm",)),
)

_P, _L = ctypes.c_void_p, ctypes.c_long
_enabled = True


@contextmanager
def torch_steps() -> Iterator[None]:
    """Within the block, every LSTM step runs as torch operations (for comparisons)."""
    global _enabled
    before, _enabled = _enabled, False
    try:
        yield
    finally:
        _enabled = before


def name() -> str:
    """``"c"`` when the compiled kernel runs the float32 CPU steps, else ``"torch"``."""
    return "c" if _enabled and _library() is not None else "torch"


def active(t: torch.Tensor) -> bool:
    """Whether the steps of a layer on ``t`` go through the compiled kernel."""
    return t.dtype == torch.float32 and t.device.type == "cpu" and name() == "c"


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def _cpu() -> str:
    """The CPU's model and feature flags, so that a build for another CPU is not loaded."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor()
    return "\n".join(sorted({ln for ln in lines if ln.startswith(("model name", "flags"))}))


def kernel_dir() -> Path:
    """Where compiled kernels are kept: ``RETARGET_KERNELS``, else the cache's ``kernels`` folder."""
    given = os.environ.get(ENV_DIR)
    return Path(given).expanduser() if given else cache_dir("kernels")


def _targets(compiler: str, folder: Path) -> list[Path]:
    """The file each set of flags of ``_ATTEMPTS`` builds: named by a hash of source, flags, compiler, CPU."""
    version = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    source = SOURCE.read_bytes()
    names = []
    for flags, link in _ATTEMPTS:
        key = digest(source, " ".join(flags + link), version, _cpu(), platform.machine())
        names.append(folder / f"lstm_cell-{key}.so")
    return names


def build(compiler: str, folder: Path) -> Path:
    """Compile ``lstm_cell.c`` into ``folder`` (or find it there); returns the shared library.

    Tries each set of flags of ``_ATTEMPTS`` in turn; raises ``RuntimeError``
    with the compiler's last message when none works.
    """
    folder.mkdir(parents=True, exist_ok=True)
    errors = []
    for (flags, link), target in zip(_ATTEMPTS, _targets(compiler, folder), strict=True):
        if target.is_file():
            return target
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            obj, lib = Path(tmp) / "cell.o", Path(tmp) / "cell.so"
            steps = [
                [compiler, *flags, "-fPIC", "-c", str(SOURCE), "-o", str(obj)],
                [compiler, "-shared", str(obj), "-o", str(lib), *link],
            ]
            for step in steps:
                run = subprocess.run(step, capture_output=True, text=True)
                if run.returncode != 0:
                    errors.append(f"{' '.join(step)}: {run.stderr.strip()[-500:]}")
                    break
            else:
                os.replace(lib, target)  # atomic: another process never loads half a file
                return target
    raise RuntimeError("could not compile " + str(SOURCE) + ":\n" + "\n".join(errors))


def current(path: Path) -> bool:
    """Whether ``path`` is a build that this source, compiler and CPU load (for pruning)."""
    compiler = _compiler()
    return compiler is not None and path in _targets(compiler, path.parent)


@cache
def _library() -> ctypes.CDLL | None:
    """The compiled kernel, built at first use; None (with a warning) when it cannot be."""
    if os.environ.get(ENV_KERNEL, "auto") == "torch":
        return None
    compiler = _compiler()
    if compiler is None:
        return None  # no compiler: torch operations, as documented
    try:
        return load(build(compiler, kernel_dir()))
    except (OSError, RuntimeError) as err:
        warnings.warn(f"LSTM steps run as torch operations: {err}", RuntimeWarning, stacklevel=2)
        return None


def load(path: Path) -> ctypes.CDLL:
    """A built kernel (:func:`build`), its two functions typed for ctypes."""
    lib = ctypes.CDLL(str(path))
    lib.lstm_forward_step.argtypes = [_P, _L, _P, _P, _L, _P, _P, _P, _P, _L, _L, _L, _L]
    lib.lstm_backward_step.argtypes = [_P, _P, _P, _P, _L, _P, _P, ctypes.c_int, _P, _L, _L, _L, _L]
    lib.lstm_forward_step.restype = lib.lstm_backward_step.restype = None
    return lib


def _rows(t: torch.Tensor, shape: tuple[int, int, int], what: str, *, strided: bool = False) -> int:
    """Check that ``t`` is ``shape`` with contiguous rows (any model stride if ``strided``); its model stride."""
    m, b, k = shape
    if t.shape != shape or t.dtype != torch.float32 or t.device.type != "cpu":
        raise ValueError(
            f"kernel: {what} must be float32 {shape} on the CPU, got {t.dtype} {tuple(t.shape)}"
        )
    if (
        t.stride(2) != 1
        or (b > 1 and t.stride(1) != k)
        or (not strided and m > 1 and t.stride(0) != b * k)
    ):
        raise ValueError(
            f"kernel: {what} needs rows of {k} contiguous values, got strides {t.stride()}"
        )
    return t.stride(0)


def _ptr(t: torch.Tensor | None) -> int | None:
    return None if t is None else t.data_ptr()


def forward_step(
    pre: torch.Tensor,
    rec: torch.Tensor | None,
    acts: torch.Tensor,
    c_prev: torch.Tensor | None,
    c: torch.Tensor,
    tanh_c: torch.Tensor | None,
    h: torch.Tensor,
) -> None:
    """One step of every model, in place: gates ``acts``, cell state ``c``, ``tanh(c)`` and ``h``.

    ``pre`` ``(M, B, 4H)`` is the step's input product (bias included) and
    ``rec`` the previous ``h @ W_h`` (None at the first step, as is
    ``c_prev``). ``acts`` may be ``pre`` and ``c`` may be ``c_prev``.
    ``pre``, ``acts`` and ``h`` may be slices of a longer sequence (any
    stride between models); the others are contiguous.
    """
    m, b, four = pre.shape
    hid = four // 4
    gates, states = (m, b, four), (m, b, hid)
    pre_ms = _rows(pre, gates, "pre", strided=True)
    acts_ms = _rows(acts, gates, "acts", strided=True)
    h_ms = _rows(h, states, "h", strided=True)
    for t, what, shape in ((rec, "rec", gates), (c_prev, "c_prev", states), (c, "c", states), (tanh_c, "tanh_c", states)):  # fmt: skip
        if t is not None:
            _rows(t, shape, what)
    lib = _library()
    assert lib is not None, "kernel.forward_step needs the compiled kernel (see kernel.active)"
    lib.lstm_forward_step(
        _ptr(pre), pre_ms, _ptr(rec), _ptr(acts), acts_ms, _ptr(c_prev), _ptr(c), _ptr(tanh_c),
        _ptr(h), h_ms, m, b, hid,
    )  # fmt: skip


def backward_step(
    acts: torch.Tensor,
    c_prev: torch.Tensor | None,
    tanh_c: torch.Tensor,
    grad_h: torch.Tensor,
    dh: torch.Tensor | None,
    dc: torch.Tensor,
    dc_set: bool,
    d_gates: torch.Tensor,
) -> None:
    """The gradient of one step's gate pre-activations, written to ``d_gates`` ``(M, B, 4H)``.

    ``acts``, ``tanh_c`` and ``c_prev`` (None at the first step) are what
    :func:`forward_step` kept; the gradient reaching the step's ``h`` is
    ``grad_h`` plus ``dh`` (None: nothing from the next step). ``dc`` holds
    the gradient of the step's cell state from the next step (read only if
    ``dc_set``) and is left holding that of the previous cell state.
    ``grad_h`` and ``d_gates`` may be slices of a sequence.
    """
    m, b, four = acts.shape
    hid = four // 4
    gates, states = (m, b, four), (m, b, hid)
    _rows(acts, gates, "acts")
    for t, what in ((c_prev, "c_prev"), (tanh_c, "tanh_c"), (dh, "dh"), (dc, "dc")):
        if t is not None:
            _rows(t, states, what)
    gh_ms = _rows(grad_h, states, "grad_h", strided=True)
    dg_ms = _rows(d_gates, gates, "d_gates", strided=True)
    lib = _library()
    assert lib is not None, "kernel.backward_step needs the compiled kernel (see kernel.active)"
    lib.lstm_backward_step(
        _ptr(acts), _ptr(c_prev), _ptr(tanh_c), _ptr(grad_h), gh_ms, _ptr(dh), _ptr(dc),
        int(dc_set), _ptr(d_gates), dg_ms, m, b, hid,
    )  # fmt: skip
