"""The conda environment, the pip set-up and the book configuration agree."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent


def _normalise(requirement: str) -> tuple[str, str]:
    """(canonical project name, specifier with blanks removed) of a requirement string."""
    m = re.match(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(.*)$", requirement)
    assert m, f"unparseable requirement {requirement!r}"
    return re.sub(r"[-_.]+", "-", m[1]).lower(), m[2].replace(" ", "")


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _pip_section(env: dict) -> list[str]:
    sections = [d["pip"] for d in env["dependencies"] if isinstance(d, dict) and "pip" in d]
    assert len(sections) == 1, "environment.yml must have exactly one pip section"
    return sections[0]


def test_environment_names_the_same_packages_as_pyproject():
    project = _pyproject()["project"]
    wanted = [*project["dependencies"]]
    for extra in ("book", "test"):
        wanted += project["optional-dependencies"][extra]
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    assert sorted(map(_normalise, _pip_section(env))) == sorted(map(_normalise, wanted))


def test_environment_has_python_311_and_osmesa_from_conda_forge():
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    assert "conda-forge" in env["channels"]
    plain = [d for d in env["dependencies"] if isinstance(d, str)]
    assert "python=3.11" in plain
    # the conda twins of the Debian packages scripts/setup.sh installs
    assert {"mesalib", "libgl", "libglu"} <= set(plain)


def test_packages_installed_without_dependencies_are_explained_in_environment():
    nodeps = _pyproject()["tool"]["retarget_lib"]["install-without-deps"]
    text = (ROOT / "environment.yml").read_text()
    for req in nodeps:
        assert f"pip install --no-deps {req}" in text
        name = _normalise(req)[0]
        listed = {_normalise(r)[0] for r in _pip_section(yaml.safe_load(text))}
        assert name not in listed, f"{req} must not be in the pip section (its pin breaks OSMesa)"


def test_pyrender_is_not_a_regular_dependency_and_its_real_needs_are():
    project = _pyproject()["project"]
    names = {_normalise(r)[0] for r in project["dependencies"]}
    assert "pyrender" not in names
    assert {
        "pyopengl",
        "trimesh",
        "freetype-py",
        "imageio",
        "networkx",
        "pillow",
        "pyglet",
    } <= names
    pins = dict(map(_normalise, project["dependencies"]))
    assert pins["pyopengl"] == "==3.1.10"
    assert pins["torch"] == "==2.13.0"


def test_jupyter_book_is_version_1_and_config_files_exist():
    pins = dict(map(_normalise, _pyproject()["project"]["optional-dependencies"]["book"]))
    assert pins["jupyter-book"] == ">=1.0.4,<2"
    config = yaml.safe_load((ROOT / "_config.yml").read_text())
    assert config["execute"]["execute_notebooks"] == "off"
    assert config["only_build_toc_files"] is True
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    assert toc["format"] == "jb-book"


def test_every_toc_chapter_exists_and_chapters_are_notebooks():
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [(toc["root"], "")] + [
        (c["file"], p["caption"]) for p in toc["parts"] for c in p["chapters"]
    ]
    assert any(part == "Back matter" for _, part in files)
    for f, part in files:
        found = [ext for ext in (".ipynb", ".md") if (ROOT / f"{f}{ext}").is_file()]
        assert found, f"{f} listed in _toc.yml is missing"
        # Only back matter (teachers' page, bibliography) may be plain Markdown; chapters execute.
        assert found == [".ipynb"] or part == "Back matter", f"{f} must be a notebook"


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    assert "bash scripts/test.sh" in readme and "bash scripts/book.sh" in readme
    assert "scripts/test.sh" in (ROOT / ".ci" / "run").read_text()


def _chapters_script():
    """``scripts/chapters.py`` as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("chapters", ROOT / "scripts" / "chapters.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_chapters_stored_from_another_machine_are_named(tmp_path, capsys):
    import nbformat

    chapters = _chapters_script()
    here, there = tmp_path / "here.ipynb", tmp_path / "there.ipynb"
    for path, machine in ((here, chapters.machine()), (there, "some other CPU, AVX512, 8 threads")):
        nb = nbformat.v4.new_notebook()
        nb.metadata[chapters.META] = {"executed_on": machine}
        nbformat.write(nb, path)
    bare = tmp_path / "bare.ipynb"
    nbformat.write(nbformat.v4.new_notebook(), bare)
    chapters.ROOT = tmp_path  # names are printed relative to the root
    assert chapters.main(["--elsewhere", str(here)]) == 0
    assert capsys.readouterr().out == ""
    assert chapters.main(["--elsewhere", str(here), str(there), str(bare)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        f"this machine: {chapters.machine()}",
        "there.ipynb: stored from some other CPU, AVX512, 8 threads",
        "bare.ipynb: stored from an unnamed machine",
    ]
