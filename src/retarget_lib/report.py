"""Small helpers for showing results in chapters: tables as Markdown."""

from __future__ import annotations

from collections.abc import Sequence

from IPython.display import Markdown


def _cell(value: object, digits: int) -> str:
    if isinstance(value, bool) or value is None:
        return "" if value is None else str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return "–" if value != value else f"{value:,.{digits}f}"
    return str(value).replace("|", "\\|")


def markdown_table(
    header: Sequence[str],
    rows: Sequence[Sequence[object]],
    digits: int = 2,
    align: str | None = None,
) -> Markdown:
    """A Markdown table for a notebook cell: ints get thousands separators, floats ``digits`` decimals.

    ``align`` is one character per column (``l``, ``r`` or ``c``); by default
    the first column is left-aligned and the others right-aligned. NaN shows as a dash.
    """
    if any(len(r) != len(header) for r in rows):
        raise ValueError(f"every row needs {len(header)} cells, one per header: {list(header)}")
    align = align or "l" + "r" * (len(header) - 1)
    if len(align) != len(header) or set(align) - set("lrc"):
        raise ValueError(f"align must be {len(header)} characters of l, r, c; got {align!r}")
    rule = {"l": ":--", "r": "--:", "c": ":-:"}
    lines = [
        "| " + " | ".join(map(str, header)) + " |",
        "|" + "|".join(rule[a] for a in align) + "|",
        *("| " + " | ".join(_cell(v, digits) for v in r) + " |" for r in rows),
    ]
    return Markdown("\n".join(lines))
