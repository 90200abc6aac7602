"""Blind pairs for the user study: export, answer key kept apart, answers read back."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from retarget_lib import evaluate, study


def _clips(chars=("human", "beast"), exprs=("angry", "sad", "happy")):
    rng = np.random.default_rng(0)
    return {
        (c, e): {m: rng.integers(0, 255, size=(3, 16, 16, 3), dtype=np.uint8) for m in ("RBFN", "RNN")}
        for c in chars
        for e in exprs
    }  # fmt: skip


@pytest.mark.slow
def test_export_writes_blind_pairs_and_a_separate_key(tmp_path):
    clips = _clips()
    paths = study.export_pairs(clips, tmp_path / "survey", tmp_path / "key" / "key.json", seed=3)
    names = sorted(p.name for p in paths)
    assert len([n for n in names if n.endswith(".mp4")]) == 2 * len(clips)
    assert "answers.csv" in names and "instructions.txt" in names
    assert not any("RNN" in n or "RBFN" in n for n in names)  # nothing on the participants' side
    pairs = study.read_key(tmp_path / "key" / "key.json")
    assert sorted((p["character"], p["expression"]) for p in pairs.values()) == sorted(clips)
    firsts = [p["option_1"] for p in pairs.values()]
    assert set(firsts) == {"RBFN", "RNN"}  # both sides occur with this seed
    again = study.export_pairs(clips, tmp_path / "again", tmp_path / "k2.json", seed=3)
    assert len(again) == len(paths) and study.read_key(tmp_path / "k2.json") == pairs


def test_export_refuses_a_key_inside_the_folder_or_a_used_folder(tmp_path):
    with pytest.raises(ValueError, match="kept apart"):
        study.export_pairs(_clips(), tmp_path / "s", tmp_path / "s" / "key.json")
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "old.txt").write_text("x")
    with pytest.raises(ValueError, match="is not empty"):
        study.export_pairs(_clips(), tmp_path / "used", tmp_path / "key.json")
    odd = {("human", "sad"): {"RBFN": np.zeros((2, 8, 8, 3), np.uint8)}}
    with pytest.raises(ValueError, match="same two methods"):
        study.export_pairs(odd, tmp_path / "n", tmp_path / "key.json")


def _fill(sheet, rows):
    header = next(csv.reader(sheet.open()))
    with sheet.open("a", newline="") as f:
        for who, values in rows:
            csv.writer(f).writerow([who, *values])
    return header[1:]


def test_answers_are_oriented_by_the_key(tmp_path):
    study.export_pairs(_clips(), tmp_path / "s", tmp_path / "key.json", seed=1)
    pairs = study.read_key(tmp_path / "key.json")
    sheet = tmp_path / "s" / "answers.csv"
    header = next(csv.reader(sheet.open()))[1:]
    # P1 always picks the RNN's side strongly; P2 leaves the first pair blank
    p1 = ["1" if pairs[h]["option_1"] == "RNN" else "7" for h in header]
    p2 = ["", *("4" for _ in header[1:])]
    _fill(sheet, [("P1", p1), ("P2", p2)])
    answers = study.read_answers(sheet, tmp_path / "key.json")
    assert len(answers) == 2 * len(header)
    assert all(a.rating == 7 for a in answers if a.participant == "P1")
    assert next(a.answer for a in answers if a.participant == "P2") is None
    result = evaluate.survey(answers, alternative="greater")
    assert result.blank == (
        (("P2", pairs[header[0]]["character"], pairs[header[0]]["expression"])),
    )
    assert result.total.n == 2 * len(header) - 1


def test_bad_answer_sheets_name_the_file_line_and_pair(tmp_path):
    study.export_pairs(_clips(), tmp_path / "s", tmp_path / "key.json")
    sheet = tmp_path / "s" / "answers.csv"
    header = _fill(sheet, [("P1", ["3"] * 5 + ["8"])])
    with pytest.raises(
        ValueError, match=rf"answers.csv, line 2, {header[5]}: '8' is not an answer"
    ):
        study.read_answers(sheet, tmp_path / "key.json")
    sheet.write_text("participant,pair_99\nP1,3\n")
    with pytest.raises(ValueError, match=r"line 1: pairs \['pair_99'\] are not in the key"):
        study.read_answers(sheet, tmp_path / "key.json")
    sheet.write_text(
        ",".join(["participant", *header])
        + "\nP1,"
        + ",".join("4" * 6)
        + "\nP1,"
        + ",".join("4" * 6)
        + "\n"
    )
    with pytest.raises(ValueError, match="line 3: participant 'P1' is empty or repeated"):
        study.read_answers(sheet, tmp_path / "key.json")
    (tmp_path / "bad.json").write_text(json.dumps({"version": 0}))
    with pytest.raises(ValueError, match="not an answer key"):
        study.read_answers(sheet, tmp_path / "bad.json")


def test_sheets_from_spreadsheets_and_repeated_columns(tmp_path):
    study.export_pairs(_clips(), tmp_path / "s", tmp_path / "key.json")
    sheet = tmp_path / "s" / "answers.csv"
    header = next(csv.reader(sheet.open()))
    sheet.write_bytes(("\ufeff" + ",".join(header) + "\nP1," + ",".join("4" * 6) + "\n").encode())
    assert len(study.read_answers(sheet, tmp_path / "key.json")) == 6  # a BOM is no problem
    sheet.write_text(";".join(header) + "\n")
    with pytest.raises(ValueError, match="with commas between cells"):
        study.read_answers(sheet, tmp_path / "key.json")
    sheet.write_text(",".join([*header, header[1]]) + "\n")
    with pytest.raises(
        ValueError, match=r"line 1: the columns \['pair_01'\] appear more than once"
    ):
        study.read_answers(sheet, tmp_path / "key.json")


def test_blank_rows_are_skipped_and_a_key_must_hold_the_rnn(tmp_path):
    study.export_pairs(_clips(), tmp_path / "s", tmp_path / "key.json")
    sheet = tmp_path / "s" / "answers.csv"
    header = next(csv.reader(sheet.open()))
    blank = ",".join([""] * len(header))  # a spreadsheet's empty row, commas and all
    sheet.write_text(
        "\n".join(
            [",".join(header), "P1," + ",".join("4" * 6), blank, "", "P2," + ",".join("5" * 6)]
        )
        + "\n"
    )
    answers = study.read_answers(sheet, tmp_path / "key.json")
    assert [a.participant for a in answers] == ["P1"] * 6 + ["P2"] * 6
    with pytest.raises(ValueError, match="method 'LSTM' is not in every pair of the key"):
        study.read_answers(sheet, tmp_path / "key.json", rnn="LSTM")


def test_export_pairs_defaults_folders_and_the_files_written(tmp_path):
    import imageio.v2 as imageio

    clips = _clips(chars=("human",), exprs=("angry", "sad"))
    survey = tmp_path / "new" / "deeper" / "survey"  # parents made
    key = tmp_path / "keys" / "deeper" / "key.json"
    paths = study.export_pairs(clips, survey, key)
    assert sorted(p.name for p in paths) == [
        "answers.csv", "instructions.txt", "pair_01_option_1.mp4", "pair_01_option_2.mp4",
        "pair_02_option_1.mp4", "pair_02_option_2.mp4",
    ]  # fmt: skip
    assert (survey / "instructions.txt").read_text() == study.INSTRUCTIONS
    assert (survey / "answers.csv").read_bytes() == b"participant,pair_01,pair_02\r\n"
    with imageio.get_reader(survey / "pair_01_option_1.mp4") as reader:
        assert reader.get_meta_data()["fps"] == 24.0  # the default frame rate
    record = json.loads(key.read_text())
    assert key.read_text().startswith('{\n "version": 1,\n "seed": 0,\n "pairs": {')
    assert record["seed"] == 0 and record["pairs"] == study.read_key(key)
    empty = tmp_path / "empty"
    empty.mkdir()  # an existing empty folder is fine
    study.export_pairs(clips, empty, tmp_path / "k0.json", seed=0, fps=30)
    assert study.read_key(tmp_path / "k0.json") == record["pairs"]  # seed 0 is the default
    with imageio.get_reader(empty / "pair_01_option_1.mp4") as reader:
        assert reader.get_meta_data()["fps"] == 30.0
    with pytest.raises(ValueError, match=r"^export_pairs: no clips given$"):
        study.export_pairs({}, tmp_path / "none", tmp_path / "k1.json")


def test_the_order_and_sides_of_a_seed_stay_the_same_across_versions(tmp_path):
    # A published study's key must be reproducible from its seed: pairs in this
    # order, the RNN on these sides (numpy's PCG64 stream; recorded 2026-12-18).
    study.export_pairs(_clips(), tmp_path / "s", tmp_path / "key.json", seed=3)
    pairs = study.read_key(tmp_path / "key.json")
    assert [(p["character"], p["expression"], p["option_1"]) for p in pairs.values()] == [
        ("human", "happy", "RNN"), ("beast", "happy", "RNN"), ("beast", "sad", "RNN"),
        ("human", "sad", "RBFN"), ("beast", "angry", "RBFN"), ("human", "angry", "RBFN"),
    ]  # fmt: skip


def test_a_broken_key_is_named_with_what_it_lacks(tmp_path):
    missing = tmp_path / "missing.json"
    with pytest.raises(ValueError, match=rf"^{missing}: not a readable answer key \(\[Errno 2\]"):
        study.read_key(missing)
    fields = "\\['character', 'expression', 'option_1', 'option_2'\\]"
    bad = tmp_path / "bad.json"
    for pairs in ([], {"pair_01": {"character": "human", "expression": "sad"}}):
        bad.write_text(json.dumps({"version": study.KEY_VERSION, "pairs": pairs}))
        with pytest.raises(ValueError, match=rf"^{bad}: every pair needs the fields {fields}$"):
            study.read_key(bad)


def test_answer_sheets_without_answers_or_with_short_rows(tmp_path):
    study.export_pairs(_clips(), tmp_path / "s", tmp_path / "key.json")
    sheet = tmp_path / "s" / "answers.csv"
    header = next(csv.reader(sheet.open()))
    key = tmp_path / "key.json"
    with pytest.raises(ValueError, match=rf"^{sheet}: no participant's answers below the header$"):
        study.read_answers(sheet, key)
    sheet.write_text("")
    with pytest.raises(
        ValueError, match=rf"^{sheet}, line 1: .* with commas between cells, got \[\]$"
    ):
        study.read_answers(sheet, key)
    sheet.write_text("who,pair_01,pair_02,pair_03\n")
    with pytest.raises(ValueError, match=r"got \['who', 'pair_01', 'pair_02'\]$"):
        study.read_answers(sheet, key)
    sheet.write_text(",".join(header) + "\nP1,4,4\n")
    with pytest.raises(ValueError, match=rf"^{sheet}, line 2: 3 cells, the header has 7$"):
        study.read_answers(sheet, key)


def test_each_method_is_shown_first_about_half_the_time(tmp_path, monkeypatch):
    # the key is what matters here, so the clips are not encoded
    monkeypatch.setattr(study, "write_mp4", lambda frames, path, fps: path)
    clip = np.zeros((1, 2, 2, 3), np.uint8)
    clips = {(f"c{i}", "sad"): {"RBFN": clip, "RNN": clip} for i in range(400)}
    study.export_pairs(clips, tmp_path / "s", tmp_path / "key.json", seed=5)
    firsts = [p["option_1"] for p in study.read_key(tmp_path / "key.json").values()]
    assert 170 <= firsts.count("RNN") <= 230  # 200 ± 3 standard deviations
