"""What the browser tests share: Debian's Chromium through Playwright, and where screenshots go."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest


def _chromium() -> str:
    path = os.environ.get("RETARGET_CHROMIUM") or shutil.which("chromium")
    if not path:
        pytest.fail(
            "Debian's Chromium is needed for the browser test (apt-get install chromium); "
            "scripts/setup.sh installs it, or set RETARGET_CHROMIUM to a Chromium binary"
        )
    return path


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=_chromium(), args=["--no-sandbox"])
        yield chromium
        chromium.close()


@pytest.fixture(scope="session")
def shots() -> Path:
    """The folder the browser tests write their screenshots to: ``_build/screenshots``."""
    folder = Path(__file__).resolve().parents[2] / "_build" / "screenshots"
    folder.mkdir(parents=True, exist_ok=True)
    return folder
