"""Print the environment that makes this machine compute like another kind of CPU would.

    env $(python scripts/other_machine.py) pytest --nbval book/rnn_steps.ipynb

The test command runs the chapters that show RNN results under it, to show
that their stored outputs do not hang on the machine that recorded them:

* torch's kernels at another vector width (``ATEN_CPU_CAPABILITY``: AVX2 on an
  AVX-512 machine, the plain build on an AVX2 one), and MKL's too;
* numpy's dispatched loops without the machine's widest level
  (``NPY_DISABLE_CPU_FEATURES``);
* another thread count (1 where there are more, else 2);
* the LSTM steps as torch operations instead of the compiled kernel
  (``RETARGET_KERNEL=torch``), as on a machine without a C compiler.
"""

from __future__ import annotations

import sys


def other_machine() -> dict[str, str]:
    """Environment variables that change every machine-dependent choice named above."""
    import torch
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    capability = torch.backends.cpu.get_cpu_capability()
    threads = "1" if torch.get_num_threads() > 1 else "2"
    env = {
        "ATEN_CPU_CAPABILITY": {"AVX512": "avx2"}.get(capability, "default"),
        "RETARGET_KERNEL": "torch",
        "OMP_NUM_THREADS": threads,
        "MKL_NUM_THREADS": threads,
    }
    if capability == "AVX512":
        env["MKL_ENABLE_INSTRUCTIONS"] = "AVX2"
    active = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    widest = [f for f in active if f.startswith(("X86_V4", "AVX512"))] or active[-1:]
    if widest:
        env["NPY_DISABLE_CPU_FEATURES"] = ",".join(widest)
    return env


if __name__ == "__main__":
    print(" ".join(f"{k}={v}" for k, v in other_machine().items()))
    sys.exit(0)
