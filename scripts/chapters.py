"""List the book's notebook chapters, or re-execute them in place.

    python scripts/chapters.py                      # print the chapters of _toc.yml
    python scripts/chapters.py --execute            # execute them all, storing outputs
    python scripts/chapters.py --execute book/x.ipynb ...   # only these
    python scripts/chapters.py --elsewhere          # chapters stored from another kind of CPU

Execution runs each notebook top to bottom in a fresh kernel with the working
folder set to the notebook's own, keeps the outputs, drops per-cell timing
metadata (so diffs show only real changes), and fails on any error output.
It notes in the notebook's metadata the machine it ran on (:func:`machine`):
torch's matrix products sum in an order that depends on the CPU's vector
instructions, and long float32 trainings carry those last-bit differences
into the last digits of a table, so nbval on another kind of CPU can report
them. ``--elsewhere`` names the chapters stored from another machine (the
test command prints it before nbval).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import nbformat
import yaml
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
META = "retarget_lib"


def machine() -> str:
    """What decides the rounding of a chapter's float32 training: CPU model, torch's SIMD level, threads."""
    import torch

    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        model = next(ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or platform.machine()
    capability = torch.backends.cpu.get_cpu_capability()
    return f"{model}, {capability}, {torch.get_num_threads()} threads"


def toc_chapters() -> list[Path]:
    """The notebooks listed in _toc.yml, in reading order."""
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [toc["root"]]

    def walk(entries: list[dict]) -> None:
        for entry in entries:
            if "file" in entry:
                files.append(entry["file"])
            for key in ("chapters", "sections"):
                walk(entry.get(key, []))

    walk(toc.get("parts", []))
    walk(toc.get("chapters", []))
    return [ROOT / f"{f}.ipynb" for f in files if (ROOT / f"{f}.ipynb").exists()]


def execute(path: Path, timeout: int = 1800) -> float:
    """Execute one notebook in place; return the seconds it took."""
    nb = nbformat.read(path, as_version=4)
    t0 = time.perf_counter()
    client = NotebookClient(
        nb,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
        record_timing=False,
    )
    client.execute()
    errors = [
        (i, o.get("ename"))
        for i, c in enumerate(nb.cells)
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    if errors:
        raise RuntimeError(f"{path}: error outputs in cells {errors}")
    nb.metadata.setdefault(META, {})["executed_on"] = machine()
    nbformat.write(nb, path)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--execute", action="store_true", help="execute the chapters in place")
    parser.add_argument(
        "--elsewhere", action="store_true", help="name the chapters stored from another machine"
    )
    parser.add_argument(
        "chapters", nargs="*", type=Path, help="notebooks (default: all of _toc.yml)"
    )
    args = parser.parse_args(argv)
    chapters = [p.resolve() for p in args.chapters] or toc_chapters()
    missing = [p for p in chapters if not p.is_file()]
    if missing:
        parser.error(f"no such notebook: {', '.join(map(str, missing))}")
    if args.elsewhere:
        here = machine()
        stored = (
            (p, nbformat.read(p, as_version=4).metadata.get(META, {}).get("executed_on"))
            for p in chapters
        )
        others = {p: there for p, there in stored if there != here}
        if others:
            print(f"this machine: {here}")
        for path, there in others.items():
            print(f"{path.relative_to(ROOT)}: stored from {there or 'an unnamed machine'}")
        return 0
    if not args.execute:
        print("\n".join(str(p.relative_to(ROOT)) for p in chapters))
        return 0
    for path in chapters:
        print(f"executing {path.relative_to(ROOT)} ...", flush=True)
        print(f"  done in {execute(path):.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
