"""Write requirements.lock: the exact version of every package the set-up installs.

    python3 scripts/lock.py            # resolve pyproject.toml's ranges afresh, write the lock
    python3 scripts/lock.py --check    # say whether the lock still satisfies pyproject.toml
    python scripts/lock.py --installed  # say whether this interpreter has exactly the locked versions

The set-up (scripts/setup.sh) installs requirements.lock, not pyproject.toml's
ranges, so a new release of numpy or scipy changes nothing until somebody
refreshes the lock on purpose. Refreshing resolves the library with its
``book`` and ``test`` extras in a new, empty virtual environment with pip's
own resolver (``pip install --dry-run --report``: nothing is installed), the
resolver that would otherwise run at every set-up, and writes one ``name==version``
line for each package it would install, pip included. After a refresh, run the
test command: its retrain check names the records whose numbers moved and the
package versions they were recorded with.

torch's CPU build carries a local version label (``2.13.0+cpu``); the lock
names the public version (``torch==2.13.0``), which both the CPU build and
PyPI's build satisfy. The lock has no hashes: the CPU build and PyPI's are
different files, and pip's hash mode would refuse whichever one a machine
has not got. pyrender is not in the lock; the set-up installs it without its
dependencies (pyproject.toml's ``[tool.retarget_lib]`` says why and which
version).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LOCK = ROOT / "requirements.lock"
EXTRAS = ("book", "test")
HEADER = """\
# The exact versions scripts/setup.sh installs (Python 3.11, Linux x86-64).
# Made by `python3 scripts/lock.py` from pyproject.toml's ranges and extras {extras};
# do not edit by hand: change pyproject.toml and run it again.
"""


def canonical(name: str) -> str:
    """A distribution name as pip compares them (PEP 503): lower case, runs of -_. as one -."""
    return re.sub(r"[-_.]+", "-", name).lower()


def read_lock(path: Path = LOCK) -> dict[str, str]:
    """The lock's pins, ``{canonical name: version}``; ValueError names a line that is not a pin."""
    pins: dict[str, str] = {}
    for number, line in enumerate(path.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        match = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;]+)", line)
        if match is None:
            raise ValueError(f"{path}, line {number}: expected name==version, got {line!r}")
        name = canonical(match[1])
        if name in pins:
            raise ValueError(f"{path}, line {number}: {match[1]} is pinned twice")
        pins[name] = match[2]
    return pins


def resolve(python: str) -> dict[str, str]:
    """What pip would install for the library and its extras into a new environment."""
    with tempfile.TemporaryDirectory() as tmp:
        venv = Path(tmp) / "venv"
        subprocess.run([python, "-m", "venv", str(venv)], check=True)
        pip = [str(venv / "bin" / "python"), "-m", "pip"]
        subprocess.run([*pip, "install", "-q", "--upgrade", "pip"], check=True)
        report = Path(tmp) / "report.json"
        subprocess.run(
            [*pip, "install", "-q", "--dry-run", "--ignore-installed", "--report", str(report),
             f"{ROOT}[{','.join(EXTRAS)}]"],
            check=True,
        )  # fmt: skip
        version = subprocess.run([*pip, "--version"], capture_output=True, text=True, check=True)
        pins = {"pip": version.stdout.split()[1]}
        for item in json.loads(report.read_text())["install"]:
            meta = item["metadata"]
            if canonical(meta["name"]) != "retarget-lib":
                pins[canonical(meta["name"])] = meta["version"].split("+", 1)[0]
    return pins


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--check", action="store_true", help="check the lock against pyproject")
    what.add_argument("--installed", action="store_true", help="check what is installed here")
    parser.add_argument("--python", default="python3.11", help="the interpreter to resolve for")
    args = parser.parse_args(argv)
    if args.check or args.installed:
        problems = disagreements() if args.check else not_installed()
        for line in problems:
            print(f"{LOCK.name}: {line}", file=sys.stderr)
        return 1 if problems else 0
    pins = resolve(args.python)
    body = "".join(f"{name}=={pins[name]}\n" for name in sorted(pins))
    LOCK.write_text(HEADER.format(extras=", ".join(EXTRAS)) + body)
    print(f"wrote {LOCK.relative_to(ROOT)}: {len(pins)} packages")
    return 0


def not_installed() -> list[str]:
    """Each pin of the lock that this interpreter's environment lacks or has at another version."""
    from importlib.metadata import PackageNotFoundError, version

    problems = []
    for name, pinned in read_lock().items():
        try:
            here = version(name).split("+", 1)[0]
        except PackageNotFoundError:
            problems.append(f"{name}=={pinned} is not installed")
            continue
        if here != pinned:
            problems.append(f"{name}=={pinned} is locked, {here} is installed")
    return problems


def requirements(pyproject: Path = ROOT / "pyproject.toml") -> list[str]:
    """pyproject.toml's requirements: the dependencies and the extras the set-up installs."""
    project = tomllib.loads(pyproject.read_text())["project"]
    extras = project["optional-dependencies"]
    return [*project["dependencies"], *(r for e in EXTRAS for r in extras[e])]


def disagreements(lock: Path = LOCK, pyproject: Path = ROOT / "pyproject.toml") -> list[str]:
    """Each requirement of ``pyproject`` that ``lock`` leaves out or pins outside its range."""
    from packaging.requirements import Requirement

    pins = read_lock(lock)
    problems = []
    for text in requirements(pyproject):
        req = Requirement(text)
        pinned = pins.get(canonical(req.name))
        if pinned is None:
            problems.append(f"{req.name}: required by pyproject.toml ({text}), not in the lock")
        elif not req.specifier.contains(pinned, prereleases=True):
            problems.append(f"{req.name}: the lock pins {pinned}, pyproject.toml asks {text}")
    return problems


if __name__ == "__main__":
    sys.exit(main())
