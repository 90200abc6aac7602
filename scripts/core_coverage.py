"""The branch coverage of the library's core modules, against a floor (a stage of the test command).

    python -m coverage run --branch --source=src/retarget_lib -m pytest tests
    python scripts/core_coverage.py [--data .coverage] [--floor 90]

Reads the coverage data of a unit-test run and prints, per core module, the
share of its statements and branches the tests reach (coverage.py's
"percent covered", branches counted). Exits 1 when a module falls below
``--floor`` (:data:`FLOOR`), naming it and its missed lines.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CORE = ("solve", "rig", "align", "rbf", "cost", "clean", "iemocap", "rnn/quantise", "rnn/batched",
        "study", "evaluate")  # fmt: skip
"""The core modules (issue 23): the computations the book's verdicts rest on."""

FLOOR = 90.0
"""Per core module, the least percent of statements and branches reached."""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=ROOT / ".coverage")
    parser.add_argument("--floor", type=float, default=FLOOR)
    args = parser.parse_args()
    if not args.data.is_file():
        print(
            f"{args.data}: no coverage data; run the unit tests under coverage first",
            file=sys.stderr,
        )
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "coverage.json"
        subprocess.run([sys.executable, "-m", "coverage", "json", "-q", f"--data-file={args.data}",
                        "-o", str(out)], check=True, cwd=ROOT)  # fmt: skip
        files = json.loads(out.read_text())["files"]
    low = []
    print(f"{'core module':<22}{'covered':>9}  (statements and branches; floor {args.floor:g} %)")
    for name in CORE:
        path = f"src/retarget_lib/{name}.py"
        if path not in files:
            print(f"{path}: not measured (was it imported by the tests?)", file=sys.stderr)
            return 1
        summary = files[path]["summary"]
        percent = summary["percent_covered"]
        print(f"{name:<22}{percent:8.1f} %")
        if percent < args.floor:
            low.append(f"{path}: {percent:.1f} %, missed lines {files[path]['missing_lines']}")
    for line in low:
        print(f"below the floor: {line}", file=sys.stderr)
    return 1 if low else 0


if __name__ == "__main__":
    raise SystemExit(main())
