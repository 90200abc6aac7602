"""The library's own exception for malformed input files."""

from __future__ import annotations

from pathlib import Path


class FormatError(ValueError):
    """A file does not have the expected format.

    The message always names the file, the 1-based line number (when one
    applies) and what was expected there; the same facts are kept as
    attributes for programs that want them.
    """

    def __init__(self, path: str | Path, line: int | None, message: str) -> None:
        self.path = Path(path)
        self.line = line
        self.reason = message
        where = f"{self.path}" if line is None else f"{self.path}, line {line}"
        super().__init__(f"{where}: {message}")
