"""Seconds each chapter took under nbval, from the JUnit report scripts/test.sh writes.

    python scripts/chapter_times.py [REPORT ...]     # default: _build/nbval-junit.xml

Prints a Markdown table, one row per chapter and one column per report (the
teachers' page quotes it, for a warm and an empty cache).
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
    reports = [Path(a) for a in argv] or [ROOT / "_build" / "nbval-junit.xml"]
    columns = [chapter_seconds(r) for r in reports]
    for report, times in zip(reports, columns, strict=True):
        if not times:
            raise SystemExit(f"{report}: no notebook cells in the report")
    print("| chapter | " + " | ".join(f"seconds ({r.name})" for r in reports) + " |")
    print("|:--|" + "--:|" * len(reports))
    for name in columns[0]:
        cells = " | ".join(f"{c[name]:.0f}" if name in c else "–" for c in columns)
        print(f"| {Path(name).stem} | {cells} |")
    totals = " | ".join(f"{sum(c.values()):.0f}" for c in columns)
    print(f"| all chapters | {totals} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
