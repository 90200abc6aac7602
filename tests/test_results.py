"""Section 6.1's comparison: methods on the test sequences, Table 3, percentages, quality."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from retarget_lib import evaluate, results
from retarget_lib.rig import Rig
from retarget_lib.solve import solve


def _setup(seed: int = 0):
    rng = np.random.default_rng(seed)
    rig = Rig(rng.normal(0, 40, size=(53, 3)), rng.normal(0, 3, size=(14, 53, 3)))
    truth = {e: rng.uniform(size=(30, 14)) for e in ("angry", "sad")}
    offsets = {"angry": 0, "sad": 30}
    frames = np.concatenate([rig.reconstruct(w) for w in truth.values()])
    corpus = SimpleNamespace(frames=frames)
    split = SimpleNamespace(
        tests={e: SimpleNamespace(index=np.arange(offsets[e], offsets[e] + 30)) for e in truth}
    )
    return rig, truth, corpus, split


def _edges_missing(frames: np.ndarray, rig: Rig) -> np.ndarray:
    w = solve(frames, rig)
    w[[0, -1]] = np.nan
    return w


def test_run_tests_skips_the_edges_for_every_method():
    rig, truth, corpus, split = _setup()
    rng = np.random.default_rng(1)
    methods = {
        "noisy": lambda f: np.clip(solve(f, rig) + rng.normal(0, 0.05, (len(f), 14)), 0, 1),
        "edges missing": lambda f: _edges_missing(f, rig),
    }
    run = results.run_tests(corpus, split, methods)
    assert run.methods == ["noisy", "edges missing"] and set(run.seconds) == set(methods)
    for e in truth:
        assert run.keep[e].sum() == 28 and not run.keep[e][[0, -1]].any()
    tables = run.cost_tables(rig)
    assert tables["edges missing"]["total"]["total"] == pytest.approx(0, abs=1e-4)
    kept = {e: run.frames[e][run.keep[e]] for e in truth}
    assert tables["noisy"] == evaluate.cost_table(run.kept("noisy"), kept, rig)
    q = run.quality(truth)
    assert q["edges missing"]["error"] == pytest.approx(0, abs=1e-6)
    assert q["noisy"]["error"] > 0.02 and q["noisy"]["jitter"] > q["edges missing"]["jitter"]
    assert list(q["noisy"]) == list(results.QUALITY_MEASURES)
    assert "error" not in run.quality()["noisy"] and "jitter" in run.quality()["noisy"]


def test_thesis_cost_tables_reshape_table_3_and_add_the_total():
    from retarget_lib import thesis
    from retarget_lib.markers import EXPRESSIONS

    tables = results.thesis_cost_tables()
    assert set(tables) == set(thesis.TABLE_3)
    for m, regions in thesis.TABLE_3.items():
        assert list(tables[m]) == [*EXPRESSIONS, "total"]
        for r, values in regions.items():
            assert [tables[m][e][r] for e in EXPRESSIONS] == list(values)
            assert tables[m]["total"][r] == pytest.approx(sum(values))


def test_percent_more_is_the_ratio_minus_one():
    a = {"sad": {"eyes": 100.0, "total": 200.0}}
    b = {"sad": {"eyes": 80.0, "total": 300.0}}
    assert results.percent_more(a, b) == {
        "sad": {"eyes": pytest.approx(-20.0), "total": pytest.approx(50.0)}
    }
    with pytest.raises(ValueError, match="different rows"):
        results.percent_more(a, {"happy": b["sad"]})


def test_run_tests_rejects_a_method_of_the_wrong_shape():
    _, _, corpus, split = _setup()
    with pytest.raises(ValueError, match=r"method 'short' gave \(30, 13\) for the angry sequence"):
        results.run_tests(corpus, split, {"short": lambda f: np.zeros((len(f), 13))})
    with pytest.raises(ValueError, match="at least one method"):
        results.run_tests(corpus, split, {})
