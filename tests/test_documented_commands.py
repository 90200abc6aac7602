"""Every shell command of the README, CONTRIBUTING.md and the teachers' page, run as written there.

The commands are read from the pages' ``bash`` blocks, so a command renamed,
removed or misspelled in any of them fails here. They run in the pages' order, as a
reader runs them (``retarget render`` reads the ``take.csv`` that ``retarget
solve`` wrote). Those that take under a minute run as written; the
``retarget`` ones run in a folder holding the files they name
(a short synthetic ``take.c3d``, ``take.trc`` in centimetres under other
marker names, and the ``names.toml`` that maps them). The long ones (:data:`SLOW`)
run with ``--help`` instead, which shows that the script is there and reads its
arguments.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from test_capture_cli import _trc  # the TRC writer of the capture tests

from retarget_lib import synth
from retarget_lib.export import write_c3d
from retarget_lib.markers import MARKERS

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("README.md", "CONTRIBUTING.md", "book/teachers.md")
VENV = Path(sys.prefix)

SLOW = {
    "bash scripts/book.sh": "builds the whole book",
    "bash scripts/test.sh": "is the test command itself",
    "bash scripts/fresh_check.sh": "runs the whole test command in a fresh clone",
    ".venv/bin/python scripts/lock.py": "resolves the packages afresh and rewrites the lock",
    "bash scripts/execute.sh": "re-executes chapters in place, minutes each",
    "bash scripts/retrain.sh": "retrains records of the results store, a minute or more",
    "bash scripts/mutation.sh": "takes hours",
    "bash scripts/lab.sh": "runs a server until it is stopped (tests/browser/test_lab.py runs it)",
    ".venv/bin/python benchmarks/": "each benchmark takes one to several minutes",
}
"""Documented commands that get ``--help`` instead of a run, and why."""

_BLOCK = re.compile(r"^```(?:bash|sh|shell)\n(.*?)^```", re.M | re.S)


def documented_commands() -> list[tuple[str, str]]:
    """``(page, command)`` for every line of the pages' shell blocks, without its comment."""
    found = []
    for page in PAGES:
        for block in _BLOCK.findall((ROOT / page).read_text(encoding="utf-8")):
            for line in block.splitlines():
                command = re.sub(r"\s+#.*$", "", line).strip()
                if command and not command.startswith("#"):
                    found.append((page, command))
    return found


COMMANDS = documented_commands()
ENVIRONMENT = dict(os.environ)
"""The environment as the test run started, before the unit tests' fixtures point the results
store at an empty folder: the commands run as a reader runs them."""


def _slow(command: str) -> str | None:
    return next((prefix for prefix in SLOW if command.startswith(prefix)), None)


def _help(command: str) -> list[str]:
    """The documented command's program with ``--help``: ``bash scripts/x.sh --help``."""
    words = shlex.split(command)
    return [*words[:2], "--help"]


def test_the_pages_document_commands_and_every_slow_one_is_still_there():
    assert len(COMMANDS) >= 30, COMMANDS
    for prefix in SLOW:
        assert any(c.startswith(prefix) for _, c in COMMANDS), f"{prefix!r} is no longer documented"


@pytest.fixture(scope="module")
def takes(tmp_path_factory) -> Path:
    """A folder with the files the README's ``retarget`` commands name, and ``.venv`` in it."""
    folder = tmp_path_factory.mktemp("takes")
    (folder / ".venv").symlink_to(VENV)
    mocap, _, _ = synth.simulate(3.0, seed=5)
    write_c3d(folder / "take.c3d", mocap)
    theirs = [f"sub_{name.lower()}" for name in MARKERS]
    _trc(folder / "take.trc", mocap, names=theirs, units="cm")
    mapping = "\n".join(f'{t} = "{n}"' for t, n in zip(theirs, MARKERS, strict=True))
    (folder / "names.toml").write_text("[markers]\n" + mapping + "\n")
    return folder


def _runs() -> dict[str, tuple[str, list[str]]]:
    """What to run for each documented command (once per distinct run), and the page it is on."""
    runs: dict[str, tuple[str, list[str]]] = {}
    for page, command in COMMANDS:
        args = _help(command) if _slow(command) else shlex.split(command)
        runs.setdefault(shlex.join(args), (page, args))
    return runs


RUNS = _runs()


def _on_takes(run: str) -> bool:
    """Whether ``run`` reads or writes the takes' folder (those run in the pages' order, together)."""
    return "take." in run


@pytest.mark.slow
@pytest.mark.parametrize(
    "run", [r if _on_takes(r) else pytest.param(r, marks=pytest.mark.alone) for r in RUNS]
)
def test_a_documented_command_runs(run, request):
    page, args = RUNS[run]
    slow = _slow(run)
    if any(a.startswith("[") for a in args):
        pytest.fail(f"{page}: {run!r} has a placeholder but is not among the slow commands")
    here = request.getfixturevalue("takes") if _on_takes(run) else ROOT
    env = {**ENVIRONMENT, "PYTHONWARNINGS": "ignore"}
    done = subprocess.run(
        args, cwd=here, env=env, capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, (
        f"{page}: {run} exited {done.returncode}:\n{done.stdout[-1500:]}\n{done.stderr[-3000:]}"
    )
    if slow:
        assert re.search(r"usage|Usage|--help", done.stdout + done.stderr), done.stdout[-500:]
