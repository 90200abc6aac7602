"""The Colab route of the teachers' page, as far as it can be tried on this machine.

Colab opens one chapter alone, with its own Python, torch and Jupyter, and the
teachers' page gives two lines to run first. Colab itself cannot be reached
from here, so the test builds its nearest stand-in: a fresh virtual
environment without the project's set-up, holding only what Colab ships that
the book needs (torch at the project's version, Jupyter's kernel and
executor). In it the page's ``pip`` line runs as written, with the
repository's address replaced by this checkout's (``git+file://``, so pip
clones and builds it as it would the class's repository). The ``apt-get`` line
is not run (it needs root and the network); the Debian packages it names must
be installed, as the set-up installs them. Then the characters chapter, which
renders the characters with pyrender through OSMesa, is copied alone into an
empty folder and executed there by that environment, and must run without an
error and show its rendered figures.

The chapter shares the test run's cache (``RETARGET_CACHE``), so the synthetic
session is not built again; a Colab user's first chapter builds it, about 30 s.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "book" / "teachers.md"
CHAPTER = ROOT / "book" / "characters.ipynb"
COLAB_HAS = ("torch==2.13.0", "ipykernel", "nbclient", "nbformat")
"""What Colab ships that the chapter needs; torch pinned to the project's own version."""


def colab_lines() -> list[str]:
    """The shell lines (``!...``) of the page's Colab block, without the ``!``."""
    text = PAGE.read_text(encoding="utf-8")
    section = text[text.index("* **Colab**") :]
    block = re.search(r"```\n(.*?)```", section, re.S)
    assert block, f"{PAGE.name}: no code block under the Colab item"
    return [line.strip()[1:] for line in block.group(1).splitlines() if line.strip()]


def _run(args: list[str] | str, **kwargs) -> subprocess.CompletedProcess:
    done = subprocess.run(args, capture_output=True, text=True, check=False, **kwargs)
    assert done.returncode == 0, f"{args} failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done


@pytest.mark.slow
def test_the_colab_lines_install_the_library_and_a_chapter_renders_characters(tmp_path):
    apt, pip = colab_lines()
    packages = apt.split("install", 1)[1].split()
    packages = [p for p in packages if not p.startswith("-")]
    if shutil.which("dpkg-query") is None:
        pytest.fail("dpkg-query not found: the Colab route is tried on Debian only")
    missing = [
        p
        for p in packages
        if subprocess.run(["dpkg-query", "-W", p], capture_output=True, check=False).returncode
    ]
    assert not missing, f"the page's apt-get line names packages not installed here: {missing}"

    venv = tmp_path / "colab"
    _run([sys.executable, "-m", "venv", str(venv)])
    python = str(venv / "bin" / "python")
    _run([python, "-m", "pip", "install", "-q", "--upgrade", "pip"])  # Colab's pip is recent
    # Colab ships these ready; byte-compiling them here would only cost time
    _run([python, "-m", "pip", "install", "-q", "--no-compile", *COLAB_HAS])
    assert "<you>/<repo>" in pip, pip
    line = re.sub(r"git\+https://github\.com/<you>/<repo>", f"git+file://{ROOT}", pip)
    env = {
        **{k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHON"))},
        "PATH": f"{venv / 'bin'}{os.pathsep}{os.environ['PATH']}",
    }
    _run(["bash", "-c", line], env=env, cwd=tmp_path)

    alone = tmp_path / "notebook"
    alone.mkdir()
    shutil.copy(CHAPTER, alone / CHAPTER.name)
    _run(
        [str(venv / "bin" / "jupyter-execute"), "--output", "ran", CHAPTER.name],
        env={k: v for k, v in env.items() if k not in ("RETARGET_RESULTS", "RETARGET_ACTOR")},
        cwd=alone,
        timeout=900,
    )
    ran = json.loads((alone / "ran.ipynb").read_text(encoding="utf-8"))
    outputs = [o for c in ran["cells"] for o in c.get("outputs", [])]
    errors = [o for o in outputs if o.get("output_type") == "error"]
    assert not errors, [f"{o['ename']}: {o['evalue']}" for o in errors]
    pictures = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(pictures) >= 3, f"the chapter showed {len(pictures)} pictures"
