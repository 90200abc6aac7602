"""List the book's notebook chapters, or re-execute them in place.

    python scripts/chapters.py                      # print the chapters of _toc.yml
    python scripts/chapters.py --execute            # execute them all, storing outputs
    python scripts/chapters.py --execute book/x.ipynb ...   # only these
    python scripts/chapters.py --execute --record   # ... and write what they train into results/
    python scripts/chapters.py --elsewhere          # chapters stored from another kind of CPU
    python scripts/chapters.py --lane 1             # the chapters of each nbval lane of test.sh
    python scripts/chapters.py --one-thread         # the environment words of ONE_THREAD
    python scripts/chapters.py --changed            # chapters changed since main (test.sh --quick)

Execution runs each notebook top to bottom in a fresh kernel with the working
folder set to the notebook's own, keeps the outputs, drops per-cell timing
metadata (so diffs show only real changes), and fails on any error output.
It notes in the notebook's metadata the machine it ran on
(:func:`retarget_lib.provenance.machine_line`). The RNN results a chapter shows
come from the results store (``results/``), so they are the same on every
machine; what a chapter computes itself in float32 can still differ in the
last digits on another kind of CPU, and ``--elsewhere`` names the chapters
stored from another machine (the test command prints it before nbval).

With ``--record``, a result that is not in the store is trained and written
into it (``RETARGET_RECORD=1``), with the chapter's name in its provenance;
a chapter that trained anything is then executed once more, so that its
stored outputs are those every later run (which reads the store) gives.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import yaml
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
META = "retarget_lib"


MISS = "not in the results store"
"""What :func:`retarget_lib.store.missed` writes into a chapter's output when it trains."""


RNN_CALLS = ("experiments.cross_validate", "experiments.final_retargeter", "thesis_retargeters")
"""The calls through which a chapter shows RNN results (read from the store, trained on a miss)."""


SECOND_LANE = ("retarget",)
"""Chapters without RNN results that the test command's second nbval lane runs, with those
that have them and as another machine would, so that its two lanes take about as long
(``python scripts/chapter_times.py`` after a run shows each chapter's seconds)."""


def lane(path: Path) -> int:
    """The nbval lane of scripts/test.sh that runs a chapter: 2 for RNN results and SECOND_LANE."""
    return 2 if path.stem in SECOND_LANE or shows_rnn_results(path) else 1


def shows_rnn_results(path: Path) -> bool:
    """Whether a code cell of the notebook at ``path`` makes one of :data:`RNN_CALLS`."""
    nb = nbformat.read(path, as_version=4)
    return any(c.cell_type == "code" and any(k in c.source for k in RNN_CALLS) for c in nb.cells)


def machine() -> str:
    """This machine in one line (:func:`retarget_lib.provenance.machine_line`)."""
    from retarget_lib import provenance

    return provenance.machine_line()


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


def changed_since(base: str = "main") -> set[Path]:
    """Files that differ from the merge base of ``base`` and HEAD: committed, staged, in the tree or new.

    Where ``base`` is unknown (a clone without that branch), the changes against HEAD.
    """

    def git(*words: str) -> list[str]:
        run = subprocess.run(["git", "-C", str(ROOT), *words], capture_output=True, text=True)
        return run.stdout.splitlines() if run.returncode == 0 else []

    fork = (git("merge-base", base, "HEAD") or git("rev-parse", "HEAD"))[:1]
    names = git("diff", "--name-only", *fork) + git("ls-files", "--others", "--exclude-standard")
    return {(ROOT / n).resolve() for n in names}


WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


def without_widgets(nb: nbformat.NotebookNode) -> None:
    """Keep only the text line of each live widget's stored output, and no widget state.

    Before its kernel runs, JupyterLab draws a stored widget view from the stored
    state as a frozen player that looks live and does nothing, or without the
    state as "Error displaying widget: model not found". With the view left
    out, it shows the widget's one line of text instead, which says what the
    player needs (``retarget_lib.widgets``); so does the built page. nbval
    leaves widget views out of its comparison, so the running chapter's view
    is not missed.
    """
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            output.get("data", {}).pop(WIDGET_VIEW, None)


ONE_THREAD = {v: "1" for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                "LP_NUM_THREADS")}  # fmt: skip
"""torch, numpy's BLAS and OSMesa's rasteriser (llvmpipe) on one thread: how the tests run two
chapters side by side (the nbval groups of scripts/test.sh, the kernels of tests/browser/test_lab.py),
so that on two cores they share the machine instead of fighting over it."""


def execute(path: Path, timeout: int = 1800) -> tuple[float, bool]:
    """Execute one notebook in place; the seconds it took and whether it trained anything."""
    nb = nbformat.read(path, as_version=4)
    t0 = time.perf_counter()
    os.environ["RETARGET_CHAPTER"] = path.stem  # the kernel inherits it: noted in new records
    client = NotebookClient(
        nb,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
        record_timing=False,
        store_widget_state=False,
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
    trained = any(MISS in o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
    nb.metadata.setdefault(META, {})["executed_on"] = machine()
    without_widgets(nb)
    nbformat.write(nb, path)
    return time.perf_counter() - t0, trained


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--execute", action="store_true", help="execute the chapters in place")
    parser.add_argument(
        "--elsewhere", action="store_true", help="name the chapters stored from another machine"
    )
    parser.add_argument("--lane", type=int, choices=(1, 2), help="only one nbval lane's chapters")
    parser.add_argument(
        "--record", action="store_true", help="write what the chapters train into results/"
    )
    parser.add_argument(
        "--one-thread", action="store_true", help="print the environment words of ONE_THREAD"
    )
    parser.add_argument(
        "--changed", action="store_true", help="only the chapters changed since main"
    )
    parser.add_argument(
        "chapters", nargs="*", type=Path, help="notebooks (default: all of _toc.yml)"
    )
    args = parser.parse_args(argv)
    if args.one_thread:
        print(" ".join(f"{k}={v}" for k, v in ONE_THREAD.items()))
        return 0
    chapters = [p.resolve() for p in args.chapters] or toc_chapters()
    if args.lane:
        chapters = [p for p in chapters if lane(p) == args.lane]
    if args.changed:
        changed = changed_since()
        chapters = [p for p in chapters if p in changed]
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
    if args.record:
        os.environ["RETARGET_RECORD"] = "1"
    for path in chapters:
        print(f"executing {path.relative_to(ROOT)} ...", flush=True)
        seconds, trained = execute(path)
        print(f"  done in {seconds:.1f} s", flush=True)
        if trained and args.record:
            print("  it trained results now in the store: executing it again", flush=True)
            seconds, trained = execute(path)
            print(f"  done in {seconds:.1f} s", flush=True)
        if trained:
            print(f"  note: {path.name} trained results that are {MISS}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
