"""The library's own exception for malformed input files, and a reader of ``.npz`` files that names them."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np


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


def read_npz(path: Path, error: type[ValueError], what: str) -> dict[str, np.ndarray]:
    """All arrays of the ``.npz`` at ``path``; ``error`` names the file when it is missing or not
    an ``.npz`` (``what`` says what it should have been)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise error(f"{path}: not {what} ({e})") from None
