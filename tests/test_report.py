"""Markdown tables and timings for chapters."""

from __future__ import annotations

import time

import pytest

from retarget_lib.report import best_time, markdown_table, timed_in_turn


def test_markdown_table_formats_cells():
    md = markdown_table(
        ["name", "n", "share"], [["a|b", 12345, 0.12345], ["c", 7, float("nan")]], digits=3
    )
    lines = md.data.splitlines()
    assert lines[0] == "| name | n | share |"
    assert lines[1] == "|:--|--:|--:|"
    assert lines[2] == "| a\\|b | 12,345 | 0.123 |"
    assert lines[3] == "| c | 7 | – |"


def test_markdown_table_checks_rows_and_alignment():
    with pytest.raises(ValueError, match="every row needs 2 cells"):
        markdown_table(["a", "b"], [[1]])
    with pytest.raises(ValueError, match="align must be"):
        markdown_table(["a", "b"], [[1, 2]], align="lx")


def test_best_time_is_the_fastest_call_and_warms_up_once():
    calls = []
    delays = iter([0.0, 0.03, 0.001, 0.02])

    def work():
        calls.append(1)
        time.sleep(next(delays))

    t = best_time(work, 3)
    assert len(calls) == 4 and 0.001 <= t < 0.02
    with pytest.raises(ValueError, match="repeats"):
        best_time(work, 0)


def test_timed_in_turn_warms_up_alternates_and_keeps_each_best():
    order = []
    delays = {"ours": iter([0.0, 0.02, 0.001]), "theirs": iter([0.0, 0.004, 0.03])}

    def side(name):
        def work():
            order.append(name)
            time.sleep(next(delays[name]))

        return work

    best = timed_in_turn({"ours": side("ours"), "theirs": side("theirs")}, repeats=2)
    assert order == ["ours", "theirs"] * 3  # one warm-up each, then two rounds in turn
    assert 0.001 <= best["ours"] < 0.02 and 0.004 <= best["theirs"] < 0.03
    with pytest.raises(ValueError, match="repeats"):
        timed_in_turn({"ours": side("ours")}, repeats=0)


def test_fold_table_has_the_thesis_layout():
    from retarget_lib.report import fold_table

    md = fold_table({"a": [1, 2, 3, 4, 5, 15], "b": [2, 2, 2, 2, 2, 10]}, "this book").data
    lines = md.splitlines()
    assert lines[0] == "| this book | a | b |" and lines[2] == "| Fold 1 | 1 | 2 |"
    assert lines[-1] == "| Total | 15 | 10 |"
    with pytest.raises(ValueError, match="6 values"):
        fold_table({"a": [1, 2, 3]})


def test_paired_table_puts_our_comparison_beside_the_thesis():
    from retarget_lib.report import paired_table

    base = [10.0, 12.0, 11.0, 13.0, 9.0, 55.0]
    better = [9.0, 11.0, 10.5, 12.0, 8.0, 50.5]
    md = paired_table({"new vs base": (better, base)}, {"new vs base": (base, better)}).data
    row = md.splitlines()[2].split(" | ")
    assert row[0] == "| new vs base" and float(row[1]) == -8.2  # -4.5 / 11 of the mean fold
    assert row[3] == "5" and row[6].startswith("0")  # folds better: ours all, thesis's none
    assert float(row[2]) < -2.8 < 2.8 < float(row[5])
    with pytest.raises(ValueError, match="thesis rows"):
        paired_table({"a": (base, base)}, {"b": (base, base)})


def test_paper_hours_scale_the_measured_rate_to_the_thesis_sizes():
    from dataclasses import replace

    from retarget_lib import experiments
    from retarget_lib.report import achieved_rate, paper_hours

    thesis_cfg = experiments.thesis_config(blendshapes=("smile",))
    small = experiments.profile("book").scale(thesis_cfg)
    flops = experiments.training_flops(small)
    result = experiments.CVResult(small, "book", (), (), (), (), 1000, train_s=2.0, predict_s=0.0)
    assert achieved_rate(result) == pytest.approx(5 * flops / 2.0)
    full = experiments.training_flops(replace(thesis_cfg, blendshapes=experiments.BLENDSHAPES))
    assert paper_hours(thesis_cfg, result) == pytest.approx(5 * full / (5 * flops / 2.0) / 3600)
    with pytest.raises(ValueError, match="no training time"):
        achieved_rate(replace(result, train_s=0.0))


def test_loss_fall_measures_the_slope_of_the_training_loss():
    from dataclasses import replace

    from retarget_lib import experiments
    from retarget_lib.report import loss_fall

    cfg = experiments.thesis_config()
    loss = tuple(1.0 - 0.002 * i for i in range(100))  # falls 0.002 per entry, an entry every 5 it.
    r = experiments.CVResult(cfg, "book", (), (), (), (), 1000, 1.0, 0.0, loss, loss_every=5)
    assert loss_fall(r) == pytest.approx(0.4)  # 0.002 per 5 iterations = 0.4 per 1000
    assert loss_fall(r, until=250) == pytest.approx(0.4)
    flat = replace(r, first_loss=(0.5,) * 100)
    assert loss_fall(flat) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="fewer than 2 loss entries"):
        loss_fall(r, until=5)
