"""Shared test set-up: no test reads or writes the repository's results store.

Unit tests run on the procedural actor (``RETARGET_ACTOR=procedural``), whose
session is quicker to build; a test that needs the scanned one says so.
"""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _no_results_store(tmp_path_factory, monkeypatch):
    """Point the results store at an empty folder and switch recording off for every test."""
    monkeypatch.setenv("RETARGET_RESULTS", str(tmp_path_factory.mktemp("store")))
    monkeypatch.delenv("RETARGET_RECORD", raising=False)
    monkeypatch.setenv("RETARGET_ACTOR", "procedural")
