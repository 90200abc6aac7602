"""The results store and the local cache: fingerprints, records, pruning, and no side effects."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from retarget_lib import cache, provenance, store


def test_digest_follows_content_dtype_and_shape():
    a = np.arange(6, dtype=np.float64)
    assert cache.digest(a) == cache.digest(a.copy()) and len(cache.digest(a)) == 16
    assert cache.digest(a) != cache.digest(a.astype(np.float32))
    assert cache.digest(a) != cache.digest(a.reshape(2, 3))
    assert cache.digest("ab", "c") != cache.digest("a", "bc")  # parts are delimited


def test_a_fingerprint_covers_every_module_that_is_imported_even_lazily():
    closure = cache.module_closure("data")
    # data.book_rig imports characters inside a function: a real session's rig needs it
    assert {"data", "iemocap", "rig", "clean", "synth", "characters", "characters._face"} <= set(
        closure
    )
    assert "plotting" not in closure and "experiments" not in closure
    assert "rnn" in cache.module_closure("rnn.model")  # a package's __init__ with its modules
    with pytest.raises(ValueError, match=r"no module retarget_lib\.nothing"):
        cache.module_closure("nothing")


def test_a_source_fingerprint_changes_with_a_module_it_covers_only(tmp_path, monkeypatch):
    package = tmp_path / "retarget_lib"
    shutil.copytree(cache.PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "PACKAGE", package)
    for cached in (cache.module_closure, cache.source_fingerprint):
        cached.cache_clear()
    try:
        before = cache.source_fingerprint("data", "protocol")
        (package / "plotting.py").write_text("# not read by the corpus\n")
        assert cache.source_fingerprint.__wrapped__("data", "protocol") == before
        face = package / "characters" / "__init__.py"
        face.write_text(face.read_text() + "\n# a comment\n")
        assert cache.source_fingerprint.__wrapped__("data", "protocol") != before
    finally:
        for cached in (cache.module_closure, cache.source_fingerprint):
            cached.cache_clear()


def test_derived_data_are_keyed_by_packages_and_blas_kernel_too(monkeypatch):
    versions = cache.package_versions()
    assert set(versions) == {"numpy", "scipy", "torch", "trimesh"}
    assert versions["numpy"] == np.__version__
    base = cache.derived_fingerprint.__wrapped__("rig")
    assert base == cache.derived_fingerprint.__wrapped__("rig") != cache.source_fingerprint("rig")
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Prescott")
    assert cache.derived_fingerprint.__wrapped__("rig") != base
    monkeypatch.delenv("OPENBLAS_CORETYPE")
    monkeypatch.setattr(cache, "package_versions", lambda: {**versions, "scipy": "0.1"})
    assert cache.derived_fingerprint.__wrapped__("rig") != base


def test_package_changes_name_what_moved_since_a_record():
    now = cache.package_versions()
    assert provenance.package_changes({"packages": dict(now)}) == ""
    then = {**now, "numpy": "1.0", "trimesh": "2.0"}
    assert provenance.package_changes({"packages": then}) == (
        f"numpy 1.0 -> {now['numpy']}, trimesh 2.0 -> {now['trimesh']}"
    )
    assert provenance.package_changes({}) == "recorded without package versions"


def _key(n: int = 1) -> dict:
    return {"config": {"hidden": n}, "data": "abc", "results_version": 1}


def test_records_round_trip_through_the_cache_or_the_store(tmp_path, monkeypatch):
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("RETARGET_RESULTS", str(tmp_path / "store"))
    assert store.find("cross-validation", _key()) is None
    path = store.put("cross-validation", _key(), {"total": 3.0}, wall_s=2.5)
    assert path.parent == tmp_path / "cache" / "records"  # not recording: the cache
    record, found = store.find("cross-validation", _key())
    assert found == path and record["result"] == {"total": 3.0}
    made = record["provenance"]
    assert made["wall_s"] == 2.5 and made["machine"] == provenance.machine()
    assert made["packages"] == cache.package_versions()
    assert set(made["machine"]) == {"cpu", "vector", "threads", "torch", "mkl", "kernel"}
    assert store.find("cross-validation", _key(2)) is None  # another key
    assert store.find("network", _key()) is None  # another kind
    monkeypatch.setenv("RETARGET_RECORD", "1")
    stored = store.put("cross-validation", _key(), {"total": 4.0}, wall_s=1.0)
    assert stored.parent == tmp_path / "store" / "records"
    assert store.find("cross-validation", _key())[0]["result"] == {"total": 4.0}  # store first
    assert not list((tmp_path / "store").rglob("*.tmp"))


def test_a_record_counts_only_with_its_arrays(tmp_path, monkeypatch):
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    outputs = {"output happy": np.linspace(0, 1, 12).reshape(3, 4)}
    path = store.put("network", _key(), {"test_cost": 1.0}, wall_s=1.0, arrays=outputs)
    record, found = store.find("network", _key())
    assert found == path and record["arrays"] == ["output happy"]
    back = store.read_arrays(path)
    assert list(back) == ["output happy"] and np.array_equal(
        back["output happy"], outputs["output happy"]
    )
    store.arrays_path(path).write_bytes(b"cut")
    with pytest.raises(store.RecordError, match="arrays cannot be read"):
        store.read_arrays(path)
    store.arrays_path(path).unlink()
    with pytest.warns(RuntimeWarning, match="arrays .* are missing"):
        assert store.find("network", _key()) is None


@pytest.mark.parametrize(
    ("damage", "named"),
    [
        (lambda r, text: text[: len(text) // 2], "not JSON, perhaps cut short"),
        (lambda r, text: "[]", "a record is a JSON object"),
        (lambda r, text: json.dumps({**r, "schema": 2}), "field 'schema' is 2"),
        (lambda r, text: json.dumps({**r, "kind": "other"}), "field 'kind' is 'other'"),
        (lambda r, text: json.dumps({k: v for k, v in r.items() if k != "result"}), "field 'result' is missing"),
        (lambda r, text: json.dumps({**r, "provenance": {**r["provenance"], "wall_s": "2 s"}}), "field 'provenance.wall_s' should be int or float"),
        (lambda r, text: json.dumps({**r, "provenance": {**r["provenance"], "machine": {}}}), "field 'provenance.machine.cpu' is missing"),
        (lambda r, text: json.dumps({**r, "key": _key(7)}), "field 'key' does not hash to the file's name"),
    ],
)  # fmt: skip
def test_a_damaged_record_is_rejected_with_its_file_and_field(tmp_path, monkeypatch, damage, named):
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    path = store.put("cross-validation", _key(), {"total": 3.0}, wall_s=1.0)
    text = path.read_text()
    path.write_text(damage(json.loads(text), text))
    with pytest.raises(store.RecordError, match=named) as err:
        store.read_record(path)
    assert str(path) in str(err.value)
    with pytest.warns(RuntimeWarning, match="not used: trained again"):
        assert store.find("cross-validation", _key()) is None
    ((listed, problem),) = store.records(tmp_path)
    assert listed == path and isinstance(problem, store.RecordError)


def test_pruning_keeps_what_another_checkout_used_lately(tmp_path, monkeypatch):
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    folder = tmp_path / "synth"
    mine, theirs, old = (folder / n for n in ("mine", "theirs", "old"))
    for path in (mine, theirs, old):
        (path / "Session1").mkdir(parents=True)
        (path / "Session1" / "take.txt").write_text("1 2 3")
    month_ago = time.time() - 30 * 86400
    for path in (mine, old):
        os.utime(path, (month_ago, month_ago))
    (folder / ".mine.partial-x").mkdir()  # being generated right now
    current = {"synth": lambda p: p.name == "mine"}
    assert store.prune(current, dry_run=True) == {old: 5}
    assert store.prune(current) == {old: 5}
    assert sorted(p.name for p in folder.iterdir()) == [".mine.partial-x", "mine", "theirs"]
    assert store.prune(current, keep_days=0) == {theirs: 5}
    assert store.prune({"records": lambda p: True, "nothing": lambda p: False}) == {}


def test_the_store_defaults_to_the_checkout_and_nothing_when_installed(monkeypatch, tmp_path):
    monkeypatch.delenv("RETARGET_RESULTS")
    assert store.results_dir() == Path(__file__).resolve().parent.parent / "results"
    monkeypatch.setattr(store, "CHECKOUT", tmp_path)  # an installed package: no checkout
    assert store.results_dir() is None
    assert not store.recording()
    monkeypatch.setenv("RETARGET_RECORD", "1")
    assert store.recording()


@pytest.mark.slow
def test_importing_any_module_changes_nothing_in_the_process():
    """No environment variable, no numpy alias: a library used in someone else's program."""
    code = """
import importlib, os, pkgutil, numpy
import retarget_lib
names = [m.name for m in pkgutil.walk_packages(retarget_lib.__path__, "retarget_lib.")]
before = dict(os.environ)
for name in names:
    importlib.import_module(name)
    assert dict(os.environ) == before, name
    assert not hasattr(numpy, "infty"), name
print(len(names))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert int(out.stdout) > 25


def test_only_the_books_runner_changes_the_allocator(monkeypatch, tmp_path):
    from retarget_lib import experiments
    from retarget_lib.rnn import RNNConfig, RNNRetargeter, batched

    calls = []
    monkeypatch.setattr(batched, "keep_freed_memory", lambda: calls.append(1) or True)
    monkeypatch.setattr(experiments, "keep_freed_memory", batched.keep_freed_memory)
    rng = np.random.default_rng(0)
    frames = rng.normal(size=(400, 53, 3))
    weights = rng.random((400, 14))
    small = RNNConfig(hidden=4, first_iterations=3, second_iterations=3, blendshapes=("smile",))
    RNNRetargeter(small).fit(frames, weights, np.arange(20, 380), progress=False)
    assert calls == []  # the library's training leaves the process alone
    from retarget_lib import protocol
    from retarget_lib.corpus import RunData
    from retarget_lib.markers import EXPRESSIONS
    from retarget_lib.rig import Rig

    labels = np.repeat(np.array(EXPRESSIONS), 4800)
    frames = rng.normal(size=(len(labels), 53, 3))
    corpus = protocol.Corpus(
        frames, rng.random((len(labels), 14)), labels, np.zeros(len(labels), int), ("d",), 120.0
    )
    run = RunData.of(corpus, Rig(frames[0], rng.normal(size=(14, 53, 3))))
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    experiments.cross_validate(small, run_data=run, scale=False, use_cache=False)
    assert calls == [1]  # the runner asks for it
