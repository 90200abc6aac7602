"""Seconds each chapter took under nbval, from the JUnit report scripts/test.sh writes.

    python scripts/chapter_times.py [REPORT[+REPORT] ...]

Prints a Markdown table, one row per chapter and one column per argument
(the teachers' page quotes it). ``a.xml+b.xml`` joins two reports into one
column: the test command writes one for the chapters that show RNN results
(``_build/nbval-rnn-junit.xml``) and one for the others
(``_build/nbval-junit.xml``), and the default is those two joined.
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


def column(argument: str) -> dict[str, float]:
    """The seconds per notebook of one argument: a report, or reports joined with ``+``."""
    joined: dict[str, float] = {}
    for part in argument.split("+"):
        times = chapter_seconds(Path(part))
        if not times:
            raise SystemExit(f"{part}: no notebook cells in the report")
        joined.update(times)
    return joined


def toc_order() -> list[str]:
    """The chapters of _toc.yml in reading order (``book/x.ipynb``), from scripts/chapters.py."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("chapters", ROOT / "scripts" / "chapters.py")
    assert spec is not None and spec.loader is not None
    chapters = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(chapters)
    return [p.relative_to(ROOT).as_posix() for p in chapters.toc_chapters()]


def main(argv: list[str]) -> int:
    build = ROOT / "_build"
    found = [p for p in (build / "nbval-junit.xml", build / "nbval-rnn-junit.xml") if p.is_file()]
    arguments = argv or ["+".join(map(str, found)) or str(build / "nbval-junit.xml")]
    columns = [column(a) for a in arguments]
    heads = [f"seconds ({'+'.join(Path(p).name for p in a.split('+'))})" for a in arguments]
    print("| chapter | " + " | ".join(heads) + " |")
    print("|:--|" + "--:|" * len(arguments))
    toc = toc_order()
    rank = {name: i for i, name in enumerate(toc)}
    for name in sorted({n for c in columns for n in c}, key=lambda n: (rank.get(n, len(toc)), n)):
        cells = " | ".join(f"{c[name]:.0f}" if name in c else "–" for c in columns)
        print(f"| {Path(name).stem} | {cells} |")
    totals = " | ".join(f"{sum(c.values()):.0f}" for c in columns)
    print(f"| all chapters | {totals} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
