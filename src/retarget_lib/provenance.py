"""Where, when and with what a result was made: the machine, the commit, the packages.

:func:`provenance` is what every record of :mod:`retarget_lib.store` notes;
:func:`machine` is also what a chapter notes of the machine that executed it.
"""

from __future__ import annotations

import os
import platform
import subprocess
import time
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

from .cache import CHECKOUT, COMPUTING_PACKAGES, package_versions


@cache
def machine() -> dict[str, Any]:
    """What decides the rounding of float32 training here: CPU, vector instructions, threads, libraries."""
    import torch

    from .rnn import kernel

    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        cpu = next(ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor() or platform.machine()
    config = torch.__config__.show()
    mkl = next(
        (ln.split("Version", 1)[1].split()[0].removesuffix("-Product")
         for ln in config.splitlines() if "Math Kernel Library" in ln and "Version" in ln),
        "none",
    )  # fmt: skip
    return {
        "cpu": cpu,
        "vector": torch.backends.cpu.get_cpu_capability(),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "mkl": mkl,
        "kernel": kernel.name(),
    }


def machine_line(m: Mapping[str, Any] | None = None) -> str:
    """``m`` (default: this machine) in one line: CPU, vector level, threads, kernel."""
    m = machine() if m is None else m
    return f"{m['cpu']}, {m['vector']}, {m['threads']} threads, kernel {m['kernel']}"


def commit() -> str:
    """The checkout's commit (with ``+changes`` when its tracked files differ), or ``unknown``."""
    try:
        head = subprocess.run(
            ["git", "-C", str(CHECKOUT), "rev-parse", "HEAD"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(CHECKOUT), "diff", "--quiet", "HEAD", "--", "src"],
            capture_output=True, timeout=10,
        ).returncode  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


def provenance(wall_s: float) -> dict[str, Any]:
    """Where and when a record was made: commit, date, wall time, machine, packages, chapter."""
    return {
        "commit": commit(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "wall_s": wall_s,
        "machine": machine(),
        "packages": package_versions(),
        "chapter": os.environ.get("RETARGET_CHAPTER", ""),
    }


def package_changes(recorded: Mapping[str, Any]) -> str:
    """How this machine's :func:`package_versions` differ from ``recorded`` (a record's provenance).

    ``""`` when they agree, ``"numpy 2.3.5 -> 2.4.6"`` and so on when not, and
    a sentence when the record names no versions (it predates that field).
    """
    then = recorded.get("packages")
    if not isinstance(then, Mapping):
        return "recorded without package versions"
    now = package_versions()
    return ", ".join(
        f"{name} {then.get(name, '?')} -> {now[name]}"
        for name in COMPUTING_PACKAGES
        if then.get(name) != now[name]
    )
