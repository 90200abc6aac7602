"""The conda environment, the pip set-up and the book configuration agree."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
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


def test_environment_installs_the_lock():
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    assert _pip_section(env) == ["-r requirements.lock"]


def test_the_lock_pins_every_requirement_of_pyproject_within_its_range(tmp_path):
    lock = _script("lock")
    assert lock.disagreements() == []
    pins = lock.read_lock()
    assert {"numpy", "scipy", "torch", "trimesh", "pip"} <= set(pins)
    assert all(re.fullmatch(r"[0-9][0-9a-z.]*", v) for v in pins.values())  # no +cpu label
    pyproject = tmp_path / "pyproject.toml"
    pyproject.write_text(
        '[project]\ndependencies = ["numpy>=2.0,<3", "Scipy_Extra>=1"]\n'
        '[project.optional-dependencies]\nbook = ["nbval>=0.11"]\ntest = []\n'
    )
    bad = tmp_path / "requirements.lock"
    bad.write_text("# a comment\nnumpy==3.0.1\nnbval==0.11.0  # ok\n")
    assert lock.disagreements(bad, pyproject) == [
        "numpy: the lock pins 3.0.1, pyproject.toml asks numpy>=2.0,<3",
        "Scipy_Extra: required by pyproject.toml (Scipy_Extra>=1), not in the lock",
    ]


def test_a_lock_line_that_is_not_a_pin_is_named(tmp_path):
    lock = _script("lock")
    bad = tmp_path / "requirements.lock"
    bad.write_text("numpy==2.4.6\nscipy>=1.11\n")
    with pytest.raises(ValueError, match=r"requirements.lock, line 2: expected name==version"):
        lock.read_lock(bad)
    bad.write_text("numpy==2.4.6\nNumPy==2.4.5\n")
    with pytest.raises(ValueError, match=r"line 2: NumPy is pinned twice"):
        lock.read_lock(bad)


def test_the_set_up_installs_exactly_the_lock():
    setup = (ROOT / "scripts" / "setup.sh").read_text()
    assert 'pip install -q -r "$LOCK"' in setup and 'lock.py" --installed' in setup
    assert "$LOCK" in setup.split("want=", 1)[1].splitlines()[0]  # a new lock reinstalls
    assert _script("lock").not_installed() == []  # this environment is the locked one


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
        assert name not in _script("lock").read_lock(), (
            f"{req} must not be locked (its pin breaks OSMesa)"
        )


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


def test_chapters_stored_from_another_machine_are_named(tmp_path, capsys):
    import nbformat

    chapters = _script("chapters")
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


def test_the_one_thread_words_are_what_test_sh_reads(capsys):
    chapters = _script("chapters")
    assert chapters.main(["--one-thread"]) == 0
    words = capsys.readouterr().out.split()
    assert dict(w.split("=") for w in words) == chapters.ONE_THREAD
    assert set(chapters.ONE_THREAD) >= {"OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "LP_NUM_THREADS"}


def _script(name: str):
    """``scripts/<name>.py`` as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_chapters_showing_rnn_results_are_found_by_their_calls(tmp_path):
    import nbformat

    chapters = _script("chapters")
    shows, plain = tmp_path / "shows.ipynb", tmp_path / "plain.ipynb"
    for path, code in ((shows, "r = experiments.cross_validate(c)"), (plain, "x = 1")):
        nb = nbformat.v4.new_notebook()
        nb.cells = [nbformat.v4.new_markdown_cell("experiments.final_retargeter"), nbformat.v4.new_code_cell(code)]  # fmt: skip
        nbformat.write(nb, path)
    assert chapters.shows_rnn_results(shows) and not chapters.shows_rnn_results(plain)
    rnn = {p.name for p in chapters.toc_chapters() if chapters.shows_rnn_results(p)}
    assert {"rnn_steps.ipynb", "rnn_best.ipynb", "results_cost.ipynb"} <= rnn
    assert "data.ipynb" not in rnn


def test_another_machine_changes_every_choice_that_rounds_differently():
    import torch

    env = _script("other_machine").other_machine()
    assert env["RETARGET_KERNEL"] == "torch"
    assert env["ATEN_CPU_CAPABILITY"].upper() != torch.backends.cpu.get_cpu_capability()
    assert int(env["OMP_NUM_THREADS"]) != torch.get_num_threads()


def _record(tmp_path, monkeypatch, chapter: str, wall_s: float, total: float) -> Path:
    from retarget_lib import experiments, provenance, store

    monkeypatch.setenv("RETARGET_CHAPTER", chapter)
    cfg = experiments.profile("book").scale(
        experiments.thesis_config(hidden=100 + 50 * int(wall_s))
    )
    key = experiments.result_key("cross-validation", cfg, experiments.profile("book"), 0, False, 11, "d")  # fmt: skip
    fold = dict.fromkeys(("eyes", "brows", "mouth", "total"), total / 5)
    path = store.put("cross-validation", key, {"folds": [fold] * 5}, wall_s=wall_s)
    provenance.machine.cache_clear()
    return path


def test_the_records_command_lists_each_record_and_the_stores_size(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RETARGET_RECORD", "1")
    monkeypatch.setenv("RETARGET_RESULTS", str(tmp_path))
    _record(tmp_path, monkeypatch, "rnn_steps", 3.0, 1000.0)
    records = _script("records")
    assert records.main([]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and "rnn_steps" in lines[0] and "hidden=20" in lines[0]
    assert "book" in lines[0] and lines[0].endswith("1,000") and "3 s" in lines[0]
    assert lines[1].startswith("1 files,")
    (tmp_path / "records" / "bad.json").write_text("{")
    assert records.main([]) == 1
    assert "UNREADABLE" in capsys.readouterr().out


def test_the_retrain_sample_takes_the_cheapest_record_of_each_chapter(tmp_path, monkeypatch):
    from retarget_lib import store

    monkeypatch.setenv("RETARGET_RECORD", "1")
    monkeypatch.setenv("RETARGET_RESULTS", str(tmp_path))
    for chapter, wall_s in (("rnn_steps", 9.0), ("rnn_steps", 2.0), ("rnn_batch", 5.0)):
        _record(tmp_path, monkeypatch, chapter, wall_s, 1000.0)
    for chapter, wall_s in (("rnn_best", 80.0), ("rnn", 4.0)):
        monkeypatch.setenv("RETARGET_CHAPTER", chapter)
        store.put("network", {"n": wall_s}, {"test_cost": 1.0}, wall_s=wall_s)
    retrain = _script("retrain")
    everything = [(p, r) for p, r in store.records(tmp_path)]
    sample = retrain.select(everything, sample=True, chapter=None)
    assert sorted((r["provenance"]["chapter"], r["provenance"]["wall_s"]) for _, r in sample) == [
        ("rnn", 4.0), ("rnn_batch", 5.0), ("rnn_steps", 2.0)
    ]  # fmt: skip
    assert len(retrain.select(everything, sample=False, chapter="rnn_steps")) == 2


def test_chapter_times_joins_the_two_nbval_reports_in_reading_order(tmp_path, capsys):
    times = _script("chapter_times")

    def report(path: Path, cases: dict[str, float]) -> Path:
        body = "".join(
            f'<testcase classname="book.{n}.ipynb" time="{t}"/>' for n, t in cases.items()
        )
        path.write_text(f"<testsuites><testsuite>{body}</testsuite></testsuites>")
        return path

    plain = report(tmp_path / "a.xml", {"data": 12.0})
    rnn = report(tmp_path / "b.xml", {"rnn_steps": 9.0, "rnn": 20.0})
    assert times.main([f"{plain}+{rnn}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| chapter | seconds (a.xml+b.xml) |"
    assert lines[2:] == [
        "| data | 12 |",
        "| rnn | 20 |",
        "| rnn_steps | 9 |",
        "| all chapters | 41 |",
    ]


def test_the_chapters_changed_since_main_are_found_by_git(tmp_path, monkeypatch):
    import subprocess

    chapters = _script("chapters")

    def git(*words: str) -> None:
        subprocess.run(["git", "-C", str(tmp_path), *words], check=True, capture_output=True)

    git("init", "-q", "-b", "main")
    git("config", "user.email", "t@example.org")
    git("config", "user.name", "t")
    for name in ("a", "b", "c"):
        (tmp_path / f"{name}.ipynb").write_text("{}")
    git("add", ".")
    git("commit", "-q", "-m", "chapters")
    monkeypatch.setattr(chapters, "ROOT", tmp_path)
    assert chapters.changed_since() == set()
    git("checkout", "-q", "-b", "work")
    (tmp_path / "a.ipynb").write_text('{"cells": []}')
    git("commit", "-q", "-am", "a changed")
    (tmp_path / "b.ipynb").write_text('{"cells": []}')  # changed, not committed
    (tmp_path / "new.ipynb").write_text("{}")  # not tracked yet
    found = {p.name for p in chapters.changed_since()}
    assert found == {"a.ipynb", "b.ipynb", "new.ipynb"}
    assert {p.name for p in chapters.changed_since("no-such-branch")} == {"b.ipynb", "new.ipynb"}


def test_the_two_nbval_lanes_share_out_every_chapter():
    chapters = _script("chapters")
    toc = chapters.toc_chapters()
    lanes = {p: chapters.lane(p) for p in toc}
    assert set(lanes.values()) == {1, 2}
    assert all(lanes[p] == 2 for p in toc if chapters.shows_rnn_results(p))
    stems = {p.stem: p for p in toc}
    for name in chapters.SECOND_LANE:  # a chapter of the book, moved only to balance the lanes
        assert name in stems and not chapters.shows_rnn_results(stems[name])
        assert lanes[stems[name]] == 2
