"""Mutation testing of the library's core modules, with mutmut (issue 23).

    bash scripts/mutation.sh [MODULE ...] [--jobs N] [--report-only]

For each core module (default: all of :data:`TESTS`), mutmut makes small
deliberate bugs in it, one at a time, and runs that module's own unit tests
against each; a bug some test notices is *killed*, one no test notices
*survived*. Each module runs in its own folder, ``_build/mutation/<module>``,
a copy of ``src/`` and ``tests/`` whose ``pyproject.toml`` tells mutmut what to
mutate and which tests to run; mutmut keeps its results there, so a second run
only retests the functions that changed.

Survivors that are equivalent to the original code (no input could tell them
apart) or harmless are listed, each with the reason, in
``tests/mutation/survivors.toml``; they are matched by module, function and the
changed text, not by mutmut's numbering, which shifts when a function changes.
A reason that starts with "Equivalent" takes the mutant out of the score, the
usual definition: killed / (mutants - equivalent); a timeout counts as killed
(the test run noticed). The report, ``tests/mutation/report.md``, gives each
module's counts and score and every survivor with its reason or with "no
reason given". The command exits 1 when a module it ran scores under
:data:`FLOOR`, has a survivor without a reason or did not finish.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "_build" / "mutation"
SURVIVORS = ROOT / "tests" / "mutation" / "survivors.toml"
REPORT = ROOT / "tests" / "mutation" / "report.md"

TESTS: dict[str, tuple[str, ...]] = {
    "solve": ("test_rig_solve.py",),
    "rig": ("test_rig.py", "test_rig_solve.py"),
    "align": ("test_align.py", "test_rig.py"),
    "rbf": ("test_rbf.py",),
    "cost": ("test_cost.py",),
    "clean": ("test_clean.py",),
    "iemocap": ("test_iemocap.py",),
    "rnn/quantise": ("test_quantise.py",),
    "rnn/batched": ("test_rnn.py", "test_kernel.py", "test_batched.py"),
    "study": ("test_study.py",),
    "evaluate": ("test_evaluate.py", "test_cost.py", "test_survey.py", "test_rig_solve.py"),
}
"""Each core module and the unit-test files that test it (the core is scripts/core_coverage.CORE)."""

_EXPERIMENTS = (
    "configurations_cross_validated_together", "cross_validation_runner", "shared_fits",
    "final_retargeter", "bad_record", "prune_cache", "paper_profile_draws",
)  # fmt: skip
LEFT_OUT: dict[str, tuple[str, ...]] = {"rnn/batched": _EXPERIMENTS}
"""Tests left out of a module's run (pytest ``-k`` words): test_rnn's tests of the experiment
runner, 1 to 10 s each, which call every function of the stack; run against each of its
mutants they would take hours, and the stack's own tests cover what they do."""

FLOOR = 90.0
"""The least killed share, in percent, of each core module's mutants (issue 23's target)."""

KILLED = {"killed", "timeout", "segfault"}
"""The outcomes in which the test run noticed the mutant (mutmut's words)."""


@dataclass(frozen=True)
class Mutant:
    """One of mutmut's mutants, its outcome and what it changed."""

    name: str
    status: str
    function: str
    was: str
    now: str


def _project() -> dict:
    """The project's ``pyproject.toml``."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        return tomllib.load(f)


def _mutmut_version() -> str:
    """The mutmut the project pins (its ``mutation`` extra)."""
    extra = _project()["project"]["optional-dependencies"]["mutation"]
    (pin,) = (p for p in extra if p.startswith("mutmut=="))
    return pin.split("==", 1)[1]


def _ensure_mutmut() -> None:
    """Install the pinned mutmut into this interpreter's environment when it is missing."""
    wanted = _mutmut_version()
    try:
        if importlib.metadata.version("mutmut") == wanted:
            return
    except importlib.metadata.PackageNotFoundError:
        pass
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", f"mutmut=={wanted}"], check=True)


def _slug(module: str) -> str:
    return module.replace("/", ".")


def _workdir(module: str) -> Path:
    """Fill ``_build/mutation/<module>`` with today's ``src/``, ``tests/`` and mutmut's settings."""
    work = WORK / _slug(module)
    work.mkdir(parents=True, exist_ok=True)
    for part in ("src", "tests"):
        shutil.rmtree(work / part, ignore_errors=True)
    shutil.copytree(
        ROOT / "src", work / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
    )
    shutil.copytree(
        ROOT / "tests",
        work / "tests",
        ignore=shutil.ignore_patterns("__pycache__", "browser", "mutation"),
    )
    args = [f"tests/{t}" for t in TESTS[module]]
    if module in LEFT_OUT:
        args += ["-k", " and ".join(f"not {word}" for word in LEFT_OUT[module])]
    tests = ", ".join(f'"{a}"' for a in args)
    (work / "pyproject.toml").write_text(
        "# written by scripts/mutation.py: what mutmut mutates here and which tests it runs\n"
        "[tool.mutmut]\n"
        'source_paths = ["src/retarget_lib"]\n'
        f'only_mutate = ["src/retarget_lib/{module}.py"]\n'
        f"pytest_add_cli_args_test_selection = [{tests}]\n"
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q", "-x"]\n'
        # torch's thread pool does not survive a fork; a fork server keeps pytest out of mutmut
        'process_isolation = "forkserver"\n'
        # a mutant that makes its tests 5 times slower (a loop that no longer ends) is noticed
        "timeout_multiplier = 5.0\n"
        "timeout_constant = 2.0\n"
        "[tool.pytest.ini_options]\n"
        f"filterwarnings = {json.dumps(_project()['tool']['pytest']['ini_options']['filterwarnings'])}\n"
    )
    return work


MEMORY = 8 << 30
"""Bytes of address space each mutmut process may take: a mutant that allocates without end
(a chunk size turned into the whole array, say) fails with a MemoryError instead of taking
the machine's memory."""


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def _mutmut(work: Path, *args: str) -> str:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "mutmut", *args],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        preexec_fn=_limit_memory,
        check=False,
    )
    if done.returncode != 0:
        sys.stderr.write(done.stdout[-4000:] + done.stderr[-4000:])
        raise SystemExit(f"mutmut {' '.join(args)} failed in {work} (exit {done.returncode})")
    return done.stdout


def _function(name: str, module: str) -> str:
    """``retarget_lib.rnn.batched.xǁStackǁfit__mutmut_3`` → ``Stack.fit``."""
    tail = name.removeprefix(f"retarget_lib.{_slug(module)}.")
    tail = re.sub(r"__mutmut_\d+$", "", tail)
    return tail.removeprefix("x_").removeprefix("xǁ").replace("ǁ", ".")


def _squeeze(text: str) -> str:
    return " ".join(text.split())


def _changed(diff: str) -> tuple[str, str]:
    """The removed and the added text of a unified diff, each with its whitespace squeezed."""
    lines = diff.splitlines()
    was = " ".join(
        line[1:].strip() for line in lines if line.startswith("-") and not line.startswith("---")
    )
    now = " ".join(
        line[1:].strip() for line in lines if line.startswith("+") and not line.startswith("+++")
    )
    return _squeeze(was), _squeeze(now)


_RESULTS = """
import json, sys
from mutmut.mutation.data import SourceFileMutationData
from mutmut.mutation.diff_apply import get_diff_for_mutant
from mutmut.stats import status_by_exit_code
from mutmut.utils.file_utils import walk_mutatable_files
out = []
for path in walk_mutatable_files():
    data = SourceFileMutationData(path=path)
    data.load()
    for name, code in data.exit_code_by_key.items():
        status = status_by_exit_code[code]
        keep = status not in KILLED and status != "not checked"
        out.append((name, status, get_diff_for_mutant(name, path=data.path) if keep else ""))
json.dump(out, sys.stdout)
"""
"""Every mutant's name, outcome and (for a survivor) diff, read with mutmut's own classes in one
process (``mutmut show`` would start one per survivor)."""


def _results(module: str, work: Path) -> list[Mutant]:
    """Every mutant of the module with its outcome; a survivor also with what it changed."""
    done = subprocess.run(
        [sys.executable, "-c", f"KILLED = {sorted(KILLED)!r}\n{_RESULTS}"],
        cwd=work,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"reading mutmut's results in {work} failed:\n{done.stderr[-4000:]}")
    prefix = f"retarget_lib.{_slug(module)}."
    return [
        Mutant(name, status, _function(name, module), *_changed(diff))
        for name, status, diff in json.loads(done.stdout)
        if name.startswith(prefix)
    ]


def _reasons() -> list[dict]:
    """The explained survivors of ``tests/mutation/survivors.toml``."""
    if not SURVIVORS.is_file():
        return []
    with open(SURVIVORS, "rb") as f:
        entries = tomllib.load(f).get("survivor", [])
    for i, entry in enumerate(entries):
        missing = {"module", "function", "was", "now", "why"} - set(entry)
        if missing:
            raise SystemExit(f"{SURVIVORS}: survivor {i + 1} lacks {sorted(missing)}")
    return entries


def _nows(entry: dict) -> list[str]:
    """An entry's ``now``: one changed text, or a list of them that share a reason."""
    now = entry["now"]
    return [_squeeze(n) for n in (now if isinstance(now, list) else [now])]


def _matches(entry: dict, mutant: Mutant, module: str) -> bool:
    """Whether a reason of survivors.toml is about this mutant of ``module``."""
    return (
        entry["module"] == module
        and entry["function"] == mutant.function
        and _squeeze(entry["was"]) == mutant.was
        and mutant.now in _nows(entry)
    )


def _reason(mutant: Mutant, module: str, reasons: list[dict]) -> str | None:
    return next((e["why"] for e in reasons if _matches(e, mutant, module)), None)


def _section(module: str, survivors: list[tuple[Mutant, str | None]]) -> list[str]:
    lines = [f"## {module}", ""]
    if not survivors:
        return [*lines, "Every mutant killed.", ""]
    for m, why in survivors:
        lines += [
            f"- `{m.function}` ({m.status}): `{m.was}` → `{m.now or '(removed)'}`  ",
            f"  {why or '**no reason given**'}",
        ]
    return [*lines, ""]


def _committed() -> dict[str, tuple[str, list[str]]]:
    """Each module's table row and section in the report as it stands, kept for the modules
    that have no run in this checkout (a fresh clone, or ``_build`` deleted)."""
    if not REPORT.is_file():
        return {}
    text = REPORT.read_text(encoding="utf-8")
    found = {}
    for module in TESTS:
        row = re.search(rf"^\| {re.escape(module)} \|.*$", text, re.M)
        section = re.search(rf"^## {re.escape(module)}\n.*?(?=^## |\Z)", text, re.M | re.S)
        if row and "not run" not in row.group(0) and section:
            found[module] = (row.group(0), section.group(0).splitlines())
    return found


def _is_equivalent(why: str | None) -> bool:
    """A reason that shows the mutant behaves like the original (it starts so)."""
    return why is not None and why.startswith("Equivalent")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", metavar="MODULE", help=", ".join(TESTS))
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument(
        "--report-only", action="store_true", help="write the report from the last runs"
    )
    args = parser.parse_args()
    unknown = [m for m in args.modules if m not in TESTS]
    if unknown:
        parser.error(f"not a core module: {', '.join(unknown)} (expected {', '.join(TESTS)})")
    _ensure_mutmut()
    reasons = _reasons()
    for module in args.modules or TESTS:
        if not args.report_only:
            print(f"==> mutmut on {module} ({', '.join(TESTS[module])})", flush=True)
            _mutmut(_workdir(module), "run", "--max-children", str(args.jobs))
    rows, sections, failed = [], [], []
    before = _committed()
    for module in TESTS:
        work = WORK / _slug(module)
        if not (work / "mutants").is_dir():
            row, section = before.get(module, (f"| {module} | not run | | | | | | |", []))
            rows.append(row)
            sections += section
            failed += [(module, "not run")] if module in args.modules else []
            continue
        mutants = _results(module, work)
        if any(m.status == "not checked" for m in mutants):
            rows.append(f"| {module} | unfinished run | | | | | | |")
            failed.append((module, "its run did not finish"))
            continue
        survivors = [(m, _reason(m, module, reasons)) for m in mutants if m.status not in KILLED]
        unused = [
            e
            for e in reasons
            if e["module"] == module and not any(_matches(e, m, module) for m, _ in survivors)
        ]
        for entry in unused:
            print(
                f"!! {SURVIVORS.name}: no survivor of {module} is {entry['was']!r} in "
                f"{entry['function']} changed as the entry says; delete the entry"
            )
        killed = len(mutants) - len(survivors)
        equivalent = sum(_is_equivalent(why) for _, why in survivors)
        unexplained = sum(why is None for _, why in survivors)
        score = 100.0 * killed / max(len(mutants) - equivalent, 1)
        rows.append(
            f"| {module} | {len(mutants)} | {killed} | {equivalent} "
            f"| {len(survivors) - equivalent - unexplained} | {unexplained} | {score:.1f} % "
            f"| {100.0 * killed / len(mutants):.1f} % |"
        )
        sections += _section(module, survivors)
        if score < FLOOR:
            failed.append((module, f"scores {score:.1f} %, under {FLOOR:.0f} %"))
        if unexplained:
            failed.append((module, f"{unexplained} survivor(s) without a reason"))
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(
        "\n".join(
            [
                "# Mutation testing of the core modules",
                "",
                f"Written by `bash scripts/mutation.sh` (mutmut {_mutmut_version()}): each "
                "module against its own unit tests (`scripts/mutation.py`). A timeout counts "
                "as killed. The score is the killed share of the mutants that are not "
                "equivalent to the original code; the reasons for the survivors are in "
                f"`tests/mutation/survivors.toml`. The floor is {FLOOR:.0f} % per module.",
                "",
                "| module | mutants | killed | equivalent | survived, harmless "
                "| survived, no reason | score | killed of all |",
                "|---|---|---|---|---|---|---|---|",
                *rows,
                "",
                *sections,
            ]
        )
    )
    print(f"wrote {REPORT.relative_to(ROOT)}")
    for module, why in failed:
        print(f"!! {module}: {why}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
