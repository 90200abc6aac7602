"""Shared test set-up: no test reads or writes the repository's results store, and no skip is silent.

Unit tests run on the procedural actor (``RETARGET_ACTOR=procedural``), whose
session is quicker to build; a test that needs the scanned one says so.

With ``RETARGET_NO_SILENT_SKIPS=1`` (the README's test command sets it), a
skipped test fails the run unless :func:`expected_skip` says why this
machine is expected to skip it; the expected ones are named in the summary.
"""

from __future__ import annotations

import os
import warnings

import pytest

STRICT_SKIPS = "RETARGET_NO_SILENT_SKIPS"

_skipped: list[pytest.TestReport] = []


@pytest.fixture(autouse=True)
def _no_results_store(tmp_path_factory, monkeypatch):
    """Point the results store at an empty folder and switch recording off for every test."""
    monkeypatch.setenv("RETARGET_RESULTS", str(tmp_path_factory.mktemp("store")))
    monkeypatch.delenv("RETARGET_RECORD", raising=False)
    monkeypatch.setenv("RETARGET_ACTOR", "procedural")


@pytest.fixture
def points_at_caller():
    """``check(warning, path)``: the warning names ``path`` (the test's file) as its place.

    Under mutation testing (scripts/mutation.sh) mutmut's trampoline adds a call
    frame between the test and the library, so there the check is left out.
    """

    def check(warning: warnings.WarningMessage, path: str) -> None:
        if "MUTANT_UNDER_TEST" not in os.environ:
            assert warning.filename == path

    return check


def expected_skip(reason: str) -> str | None:
    """Why a skip for ``reason`` is expected on this machine, or ``None`` if it must fail the run.

    * EGL missing: the set-up installs OSMesa, the platform the book renders
      with, and its tests run; EGL is only the fallback.
    * No C compiler, where there truly is none: the LSTM then runs as torch
      operations, the arithmetic every RNN test checks (the kernel's tests
      compare the kernel with it, and the test command runs the RNN chapters
      with ``RETARGET_KERNEL=torch`` on every machine).

    A renderer without OSMesa, a missing browser or glTF validator, or a
    compiler that exists but was not found is not expected: the set-up
    provides them, so their tests must run.
    """
    if "EGL" in reason or reason.startswith("egl library"):
        return "EGL is not installed; rendering runs on OSMesa, which these tests check"
    if reason.startswith("no C compiler"):
        from retarget_lib.rnn import kernel

        if kernel._compiler() is None:
            return (
                "no C compiler here; the LSTM runs as torch operations, which the RNN tests check"
            )
    return None


def _reason(report: pytest.TestReport) -> str:
    longrepr = report.longrepr
    text = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
    return text.removeprefix("Skipped: ")


ALONE = "alone"
"""The mark of a test that shares nothing with the others of its file, in state or in order."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Groups for the test command's workers (``-n 2 --dist loadgroup --no-loadscope-reorder``).

    Each file's tests run on one worker in their order (a file's tests may share
    a module fixture or read what an earlier one wrote), but for those marked
    :data:`ALONE`, which may run on any worker. Files holding a test marked
    ``slow`` are handed out first, so that the long ones do not start last
    and leave one core idle at the end; the order within a file is kept.
    """
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)  # stable: each file's order kept
    for item in items:
        group = item.nodeid if item.get_closest_marker(ALONE) else str(item.path.name)
        item.add_marker(pytest.mark.xdist_group(group))


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.skipped:
        _skipped.append(report)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    if os.environ.get(STRICT_SKIPS) == "1" and exitstatus == 0:
        if any(expected_skip(_reason(r)) is None for r in _skipped):
            session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter) -> None:
    if not _skipped:
        return
    strict = os.environ.get(STRICT_SKIPS) == "1"
    for r in _skipped:
        why = expected_skip(_reason(r))
        if why is not None:
            terminalreporter.write_line(f"skipped, as expected here: {r.nodeid} ({why})")
        elif strict:
            terminalreporter.write_line(
                f"UNEXPECTED SKIP (fails the run, {STRICT_SKIPS}=1): {r.nodeid}: {_reason(r)}",
                red=True,
            )
