"""The forge's workflows: one runs the README's test command, one publishes the book.

Both run on a fresh Debian 12 container, the machine the project is built for,
and do nothing the README does not: the test workflow runs ``bash
scripts/test.sh``, the book workflow ``bash scripts/book.sh`` and deploys
``_build/html`` to GitHub Pages. actionlint (its WebAssembly build, which
``scripts/setup.sh --browser`` installs into ``.venv/node``) checks them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
WORKFLOWS = ROOT / ".github" / "workflows"
LINTER = Path(sys.prefix) / "node" / "node_modules" / "actionlint"


def _workflow(name: str) -> dict:
    return yaml.safe_load((WORKFLOWS / name).read_text())


def _runs(job: dict) -> list[str]:
    return [step["run"] for step in job["steps"] if "run" in step]


def _uses(job: dict) -> list[str]:
    return [step["uses"].split("@")[0] for step in job["steps"] if "uses" in step]


def test_the_test_workflow_runs_the_readme_test_command_on_debian_12():
    flow = _workflow("test.yml")
    assert set(flow[True]) >= {"push", "pull_request"}  # YAML reads the key `on` as True
    (job,) = flow["jobs"].values()
    assert job["container"] == "debian:12"
    assert "bash scripts/test.sh" in _runs(job)
    assert _uses(job)[0] == "actions/checkout"
    assert "bash scripts/test.sh" in (ROOT / "README.md").read_text()


def test_the_book_workflow_builds_the_book_and_deploys_it_to_pages():
    flow = _workflow("book.yml")
    assert flow[True]["push"]["branches"] == ["main"]
    assert {"pages": "write", "id-token": "write"}.items() <= flow["permissions"].items()
    build, deploy = flow["jobs"]["build"], flow["jobs"]["deploy"]
    assert build["container"] == "debian:12" and "bash scripts/book.sh" in _runs(build)
    upload = next(s for s in build["steps"] if s.get("uses", "").startswith("actions/upload-pages"))
    assert upload["with"]["path"] == "_build/html"
    assert deploy["needs"] == "build" and _uses(deploy) == ["actions/deploy-pages"]


@pytest.mark.skipif(
    shutil.which("node") is None or not LINTER.is_dir(),
    reason="actionlint (node and .venv/node, from scripts/setup.sh --browser) is not installed",
)
def test_actionlint_finds_nothing_in_the_workflows_and_something_in_a_broken_one(tmp_path):
    env = {**os.environ, "NODE_PATH": str(LINTER.parent)}
    script = str(ROOT / "tests" / "actionlint.cjs")
    flows = sorted(str(p) for p in WORKFLOWS.glob("*.yml"))
    assert len(flows) == 2
    done = subprocess.run(["node", script, *flows], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    broken = tmp_path / "broken.yml"
    broken.write_text(
        "name: x\non: push\njobs:\n  a:\n    runs-on: ubuntu-latest\n"
        "    steps:\n      - run: echo ${{ github.evnt }}\n"
    )
    done = subprocess.run(["node", script, str(broken)], capture_output=True, text=True, env=env)
    assert done.returncode == 1 and 'property "evnt" is not defined' in done.stdout
