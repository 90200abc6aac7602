"""``python -m retarget_lib.render --check``: render one frame offscreen and report."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from .gl import RenderUnavailableError, check

if TYPE_CHECKING:
    pass


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Offscreen rendering check.")
    parser.add_argument("--check", action="store_true", help="render one frame and report")
    args = parser.parse_args(argv)
    if not args.check:
        parser.print_help()
        return 2
    try:
        platform, image = check()
    except RenderUnavailableError as exc:
        print(f"renderer: NOT working: {exc}", file=sys.stderr)
        return 1
    print(
        f"renderer: pyrender offscreen works through {platform} ({image.shape[1]}x{image.shape[0]})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
