"""Seconds each chapter took under nbval, from the JUnit report scripts/test.sh writes.

    python scripts/chapter_times.py [_build/nbval-junit.xml]

Prints a Markdown table, one row per chapter (the teachers' page quotes it).
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def chapter_seconds(report: Path) -> dict[str, float]:
    """Total nbval time per notebook (``book/x.ipynb``) in a JUnit XML report."""
    try:
        tree = ET.parse(report)
    except (OSError, ET.ParseError) as err:
        raise SystemExit(f"{report}: not a readable JUnit report ({err})") from err
    seconds: dict[str, float] = defaultdict(float)
    for case in tree.iter("testcase"):
        name = case.get("classname", "")
        if ".ipynb" in name or name.startswith("book"):
            seconds[name.replace(".", "/").replace("/ipynb", ".ipynb")] += float(
                case.get("time", 0)
            )
    return dict(seconds)


def main(argv: list[str]) -> int:
    report = Path(argv[0]) if argv else ROOT / "_build" / "nbval-junit.xml"
    times = chapter_seconds(report)
    if not times:
        raise SystemExit(f"{report}: no notebook cells in the report")
    print("| chapter | seconds |")
    print("|:--|--:|")
    for name, s in times.items():
        print(f"| {Path(name).stem} | {s:.0f} |")
    print(f"| all {len(times)} chapters | {sum(times.values()):.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
