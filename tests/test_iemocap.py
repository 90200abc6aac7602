"""Reading and writing IEMOCAP files: round trips, variants and clear errors."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from retarget_lib.errors import FormatError
from retarget_lib.iemocap import (
    Dialog,
    Mocap,
    Turn,
    expression_of,
    label_frames,
    open_session,
    read_emo_evaluation,
    read_mocap,
    write_emo_evaluation,
    write_mocap,
)
from retarget_lib.markers import COORD_LABELS, MARKERS

_NO_MATCH = (
    "turn line does not match '[START - END]<TAB>TURN_NAME<TAB>LABEL<TAB>[V, A, D]' (tab separated)"
)


def _mocap(t: int = 50, seed: int = 0) -> Mocap:
    rng = np.random.default_rng(seed)
    xyz = rng.normal(0.0, 40.0, size=(t, 55, 3))
    xyz[rng.random((t, 55)) < 0.05] = np.nan
    return Mocap(frame=np.arange(1, t + 1), time=np.arange(t) / 120.0 + 0.5, xyz=xyz)


def _file(
    tmp_path: Path, rows: list[str], head1: str | None = None, head2: str | None = None
) -> Path:
    head1 = head1 if head1 is not None else "Frame# Time " + " ".join(MARKERS)
    head2 = head2 if head2 is not None else " ".join(COORD_LABELS)
    path = tmp_path / "Ses01F_impro01.txt"
    path.write_text("\n".join([head1, head2, *rows]) + "\n")
    return path


def _row(frame: int = 1, value: str = "1.5") -> str:
    return f"{frame} {frame / 120:.5f} " + " ".join([value] * 165)


def test_round_trip_is_exact(tmp_path):
    m = _mocap()
    back = read_mocap(write_mocap(tmp_path / "a.txt", m))
    np.testing.assert_array_equal(back.frame, m.frame)
    np.testing.assert_array_equal(back.time, m.time)
    np.testing.assert_array_equal(back.xyz, m.xyz)  # NaN compare equal in assert_array_equal
    assert back.names == MARKERS and back.fps == 120.0 and back.source == tmp_path / "a.txt"


def test_round_trip_with_decimals(tmp_path):
    m = _mocap()
    back = read_mocap(write_mocap(tmp_path / "a.txt", m, decimals=4))
    np.testing.assert_allclose(back.xyz, m.xyz, atol=0.5e-4, rtol=0)
    assert np.array_equal(np.isnan(back.xyz), np.isnan(m.xyz))


def test_written_file_has_iemocap_layout(tmp_path):
    path = write_mocap(tmp_path / "a.txt", _mocap(3), decimals=3)
    lines = path.read_text().splitlines()
    assert lines[0].split()[:3] == ["Frame#", "Time", "CH1"] and len(lines[0].split()) == 57
    assert lines[1].split() == list(COORD_LABELS)
    assert all(len(line.split()) == 167 for line in lines[2:])
    assert "NaN" in path.read_text() or not np.isnan(_mocap(3).xyz).any()


def test_crlf_trailing_blanks_and_spelling_variants(tmp_path):
    names = " ".join(MARKERS).replace("Mou", "MOU").replace("LBRO1", "LBR01") + " "
    rows = [_row(1) + "  ", _row(2).replace(" 1.5 ", " NaN ", 1)]
    path = tmp_path / "v.txt"
    path.write_bytes(
        "\r\n".join([f"Frame# Time {names}", " ".join(COORD_LABELS) + " ", *rows, ""]).encode()
    )
    m = read_mocap(path)
    assert m.names == MARKERS and m.xyz.shape == (2, 55, 3)
    assert np.isnan(m.xyz[1, 0, 0]) and m.xyz[0, 0, 0] == 1.5


def test_columns_in_another_order_are_reordered(tmp_path):
    m = _mocap(4)
    path = write_mocap(tmp_path / "a.txt", m)
    lines = path.read_text().splitlines()
    # swap CH1 and CH2 (columns 3..5 and 6..8) in every line consistently
    head = lines[0].split()
    head[2], head[3] = head[3], head[2]
    labels = lines[1].split()
    labels[0:3], labels[3:6] = labels[3:6], labels[0:3]
    body = []
    for line in lines[2:]:
        tok = line.split()
        tok[2:5], tok[5:8] = tok[5:8], tok[2:5]
        body.append(" ".join(tok))
    path.write_text("\n".join([" ".join(head), " ".join(labels), *body]) + "\n")
    np.testing.assert_array_equal(read_mocap(path).xyz, m.xyz)


def _tokens(row: str, **at: str) -> str:
    """``row`` with its tokens replaced, ``c3="NaN"`` for column 3 (1-based)."""
    tokens = row.split()
    for key, value in at.items():
        tokens[int(key[1:]) - 1] = value
    return " ".join(tokens)


_COLUMNS = "expected 167 (frame, time, 55 x 3)"


@pytest.mark.parametrize(
    ("rows", "line", "reason"),
    [
        ([_row(1), _row(2)[:-10]], 4, f"truncated row: 165 values, {_COLUMNS}"),
        ([_row(1), _row(2) + " 3.0"], 4, f"too many values: 168 values, {_COLUMNS}"),
        ([_row(1), "", _row(2)[:-10]], 5, f"truncated row: 165 values, {_COLUMNS}"),
        ([_row(1), "# a note"], 4, f"truncated row: 3 values, {_COLUMNS}"),  # no comments
        ([_row(1), _tokens(_row(2), c3="1.5x")], 4, "column 3: '1.5x' is not a number or NaN"),
        ([_row(1), _tokens(_row(2), c5="--")], 4, "column 5: '--' is not a number or NaN"),
        ([_tokens(_row(1), c3="NaN", c11="1.5x")], 3, "column 11: '1.5x' is not a number or NaN"),
        (["NaN 0.1 " + " ".join(["1"] * 165)], 3, "column 1: 'NaN' is not a frame number"),
        ([_tokens(_row(1), c2="soon")], 3, "column 2: 'soon' is not a time"),
        ([_tokens(_row(1), c2="NaN")], 3, "column 2: 'NaN' is not a time"),
        ([_row(2), _row(1)], 4, "frame numbers must increase from row to row"),
        ([_row(1), _row(3), _row(4), _row(4)], 6, "frame numbers must increase from row to row"),
        ([_row(1), _tokens(_row(2), c3="inf")], 4, "infinite value; expected a finite number or NaN"),
    ],
)  # fmt: skip
def test_bad_rows_name_file_line_and_expectation(tmp_path, rows, line, reason):
    path = _file(tmp_path, rows)
    with pytest.raises(FormatError) as info:
        read_mocap(path)
    assert (info.value.line, info.value.reason) == (line, reason)
    assert str(info.value) == f"{path}, line {line}: {reason}"
    assert isinstance(info.value, ValueError)


def test_a_bad_row_of_a_crlf_file_or_with_foreign_bytes_is_named(tmp_path):
    path = _file(tmp_path, [_row(1), _row(2)[:-10]])
    path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    with pytest.raises(
        FormatError, match=re.escape(f"line 4: truncated row: 165 values, {_COLUMNS}")
    ):
        read_mocap(path)
    path.write_bytes(_file(tmp_path, [_row(1)]).read_bytes().replace(b" 1.5 ", b" 1\xff5 ", 1))
    with pytest.raises(FormatError, match="line 3: column 3: '1\ufffd5' is not a number or NaN"):
        read_mocap(path)


def test_blank_lines_are_counted_in_error_line_numbers(tmp_path):
    path = _file(tmp_path, [_row(1), "", _row(3), _row(2)])
    with pytest.raises(FormatError, match="line 6: frame numbers must increase"):
        read_mocap(path)


_EXPECTED = "expected 'Frame# Time' followed by the 55 marker names"
_LABELS = "coordinate labels X01 Y01 Z01 ... Z61 expected"
_ALL = "Frame# Time " + " ".join(MARKERS)


@pytest.mark.parametrize(
    ("head1", "head2", "line", "reason"),
    [
        ("X01 Y01 Z01 X02", None, 1, f"missing or foreign header: {_EXPECTED}, found 'X01 Y01 Z01'"),
        ("Frame#", None, 1, f"missing or foreign header: {_EXPECTED}, found 'Frame#'"),
        (_ALL.replace("Time", "Times"), None, 1,
         f"missing or foreign header: {_EXPECTED}, found 'Frame# Times CH1'"),
        (_ALL.replace("Frame#", "Index"), None, 1,
         f"missing or foreign header: {_EXPECTED}, found 'Index Time CH1'"),
        ("Frame# Time", None, 1, f"header names 0 markers; {_EXPECTED} (57 tokens)"),
        ("Frame# Time CH1 CH2", None, 1, f"header names 2 markers; {_EXPECTED} (57 tokens)"),
        (_ALL.replace("CH2", "CH9"), None, 1,
         f"unknown marker name 'CH9'; expected one of the 55 IEMOCAP markers ({', '.join(MARKERS)})"
         " or a known spelling variant"),
        (_ALL.replace("CH2", "CH1"), None, 1,
         "marker names repeated: ['CH1']; expected each of the 55 once"),
        (_ALL.replace("CH2", "CH1").replace("CH3", "CH1"), None, 1,
         "marker names repeated: ['CH1']; expected each of the 55 once"),
        (None, " ".join(COORD_LABELS[:-1]), 2, f"{_LABELS}: 164 labels, expected 165"),
        (None, " ".join(COORD_LABELS).replace("X02", "X99"), 2,
         f"{_LABELS}: token 4 is 'X99', expected 'X02'"),
        (None, " ".join(COORD_LABELS).replace("X01", "x99"), 2,
         f"{_LABELS}: token 1 is 'x99', expected 'X01'"),
        (None, " ", 2, "missing second header line (X01 Y01 Z01 ... Z61)"),
    ],
)  # fmt: skip
def test_bad_headers(tmp_path, head1, head2, line, reason):
    path = _file(tmp_path, [_row(1)], head1=head1, head2=head2)
    with pytest.raises(FormatError) as info:
        read_mocap(path)
    assert (info.value.line, info.value.reason) == (line, reason)
    assert str(info.value) == f"{path}, line {line}: {reason}"


def test_foreign_bytes_in_a_header_are_shown_not_raised(tmp_path):
    path = _file(tmp_path, [_row(1)])
    path.write_bytes(path.read_bytes().replace(b"Frame#", b"Fr\xffme#", 1))
    with pytest.raises(FormatError, match="found 'Fr\ufffdme# Time CH1'"):
        read_mocap(path)
    path = _file(tmp_path, [_row(1)])
    path.write_bytes(path.read_bytes().replace(b"X01", b"X\xff1", 1))
    with pytest.raises(FormatError, match="token 1 is 'X\ufffd1', expected 'X01'"):
        read_mocap(path)


def test_empty_file(tmp_path):
    path = tmp_path / "e.txt"
    path.write_text("  \n")
    with pytest.raises(
        FormatError, match=rf"^{path}: empty file; expected a MOCAP_rotated header and data rows$"
    ):
        read_mocap(path)
    path.write_text("\n\n" + _row(1) + "\n")  # rows below two blank lines: not empty
    with pytest.raises(FormatError, match=f"line 1: missing or foreign header: {_EXPECTED}"):
        read_mocap(path)


def test_header_only_file_has_no_frames(tmp_path):
    m = read_mocap(_file(tmp_path, []))
    assert len(m) == 0 and m.xyz.shape == (0, 55, 3)


def test_mocap_validates_shapes():
    with pytest.raises(ValueError, match=r"xyz must have shape"):
        Mocap(np.arange(3), np.zeros(3), np.zeros((3, 53, 3)))
    with pytest.raises(ValueError, match="frame and time"):
        Mocap(np.arange(3), np.zeros(2), np.zeros((3, 55, 3)))
    m = _mocap(10)
    assert m.face.shape == (10, 53, 3) and len(m.take(slice(2, 5))) == 3


EMO = (
    "% [START_TIME - END_TIME] TURN_NAME EMOTION [V, A, D]\n\n"
    "[6.2901 - 8.2357]\tSes01F_impro01_F000\tneu\t[2.5000, 2.5000, 2.5000]\n"
    "C-E2:\tNeutral;\t()\n"
    "A-E3:\tval 3; act 2; dom  2;\t()\n\n"
    "[10.0100 - 11.3925]\tSes01F_impro01_M000\tang\t[1.5000, 3.5000, 4.0000]\n"
    "C-E1:\tAnger;\t()\n\n"
    "[11.0000 - 12.5000]\tSes01F_impro01_F001\texc\t[4.0000, 4.0000, 3.0000]\n"
)


def test_read_emo_evaluation(tmp_path):
    path = tmp_path / "emo.txt"
    path.write_text(EMO.replace("\n", "\r\n"))
    turns = read_emo_evaluation(path)
    assert [t.label for t in turns] == ["neu", "ang", "exc"]
    t = turns[0]
    assert (t.start, t.end, t.name) == (6.2901, 8.2357, "Ses01F_impro01_F000")
    assert (t.valence, t.arousal, t.dominance) == (2.5, 2.5, 2.5)
    assert t.votes == ("C-E2:\tNeutral;\t()", "A-E3:\tval 3; act 2; dom  2;\t()")
    assert t.speaker == "F" and turns[1].speaker == "M"
    back = read_emo_evaluation(write_emo_evaluation(tmp_path / "b.txt", turns))
    assert back == turns


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        ("[6.2901 - 8.2357] Ses01F_impro01_F000 neu [2.5, 2.5, 2.5]\n", 1,
         f"{_NO_MATCH}: '[6.2901 - 8.2357] Ses01F_impro01_F000 neu [2.5, 2.5, 2.5]'"),
        ("[6.29 - 8.23]\tSes01F_F000\tneu\t[2.5000, 2.5000]\n", 1,
         f"{_NO_MATCH}: '[6.29 - 8.23]\\tSes01F_F000\\tneu\\t[2.5000, 2.5000]'"),
        ("[8.2901 - 6.2357]\tS_F000\tneu\t[2.5000, 2.5000, 2.5000]\n", 1,
         "turn ends (6.2357) before it starts (8.2901)"),
        ("C-E2:\tNeutral;\t()\n", 1, "evaluator line before any turn line: 'C-E2:\\tNeutral;\\t()'"),
        ("[6.2901 - 8.2357]\tS_F000\tneu\t[2.5000, 2.5000, 2.5000]\nhello there\n", 2,
         "expected a turn line '[START - END] ...' or an evaluator line, got 'hello there'"),
    ],
)  # fmt: skip
def test_bad_emo_lines(tmp_path, text, line, reason):
    path = tmp_path / "emo.txt"
    path.write_text(text)
    with pytest.raises(FormatError) as info:
        read_emo_evaluation(path)
    assert (info.value.line, info.value.reason) == (line, reason)
    assert str(info.value) == f"{path}, line {line}: {reason}"


def test_emo_turns_of_no_length_trailing_blanks_and_foreign_bytes(tmp_path):
    path = tmp_path / "emo.txt"
    path.write_bytes(
        b"[6.2901 - 6.2901]\tS_F000\tneu\t[2.5000, 3.0000, 3.5000]   \nC-E2:\tNeutr\xffl;\t()\n"
    )
    (turn,) = read_emo_evaluation(path)
    assert (turn.start, turn.end) == (6.2901, 6.2901)  # a turn may last no time
    assert (turn.valence, turn.arousal, turn.dominance) == (2.5, 3.0, 3.5)
    assert turn.votes == ("C-E2:\tNeutr\ufffdl;\t()",)
    nested = write_emo_evaluation(tmp_path / "new" / "deeper" / "emo.txt", [turn])
    assert read_emo_evaluation(nested) == [turn]


def test_emo_without_turns_or_empty(tmp_path):
    path = tmp_path / "emo.txt"
    path.write_text("% header only\n")
    with pytest.raises(
        FormatError,
        match=re.escape(f"{path}: no turn lines found; expected '[START - END] ...' lines"),
    ):
        read_emo_evaluation(path)
    path.write_text("")
    with pytest.raises(
        FormatError, match=rf"^{path}: empty file; expected EmoEvaluation turn lines$"
    ):
        read_emo_evaluation(path)


def _turn(start, end, label, name="S_F000"):
    return Turn(start, end, name, label, 3.0, 3.0, 3.0)


def test_label_frames():
    time = np.arange(0, 10, 0.5)
    turns = [_turn(1.0, 2.0, "ang"), _turn(3.0, 4.0, "exc", "S_M000"), _turn(5.0, 6.0, "sad")]
    labels = label_frames(time, turns)
    assert labels[time == 1.5][0] == "angry" and labels[time == 2.0][0] == "angry"
    assert labels[time == 3.5][0] == "other"  # exc is not happy by default
    assert labels[time == 0.5][0] == "other"  # outside every turn
    assert label_frames(time, turns, merge_excited=True)[time == 3.5][0] == "happy"
    only_f = label_frames(time, turns, speaker="F", merge_excited=True)
    assert only_f[time == 3.5][0] == "other" and only_f[time == 5.5][0] == "sad"
    only_m = label_frames(time, turns, speaker="M", merge_excited=True)
    assert only_m[time == 3.5][0] == "happy" and only_m[time == 1.5][0] == "other"
    assert expression_of("exc") == "other" and expression_of("exc", True) == "happy"
    with pytest.raises(ValueError, match="speaker"):
        label_frames(time, turns, speaker="X")


def test_overlapping_turns_that_disagree_become_other():
    time = np.arange(0, 5, 0.5)
    labels = label_frames(time, [_turn(1.0, 3.0, "ang"), _turn(2.0, 4.0, "sad", "S_M000")])
    assert labels[time == 1.5][0] == "angry"
    assert labels[time == 2.5][0] == "other"
    assert labels[time == 3.5][0] == "sad"
    # a third turn that agrees with the first does not undo the disagreement
    agree = [_turn(1.0, 3.0, "ang"), _turn(2.0, 4.0, "sad", "S_M000"), _turn(2.0, 3.0, "ang")]
    assert label_frames(time, agree)[time == 2.5][0] == "other"


def _release(tmp_path: Path) -> Path:
    root = tmp_path / "IEMOCAP_full_release"
    for sess, name, label_name in [
        (1, "Ses01F_impro01", "Ses01F_impro01"),
        (5, "Ses05M_script01_1", "Ses05M_script01_1b"),
        (5, "Ses05F_impro02", None),
    ]:
        d = root / f"Session{sess}" / "dialog"
        write_mocap(d / "MOCAP_rotated" / f"{name}.txt", _mocap(5), decimals=3)
        if label_name:
            (d / "EmoEvaluation").mkdir(parents=True, exist_ok=True)
            (d / "EmoEvaluation" / f"{label_name}.txt").write_text(EMO)
    (root / "Session5" / "dialog" / "EmoEvaluation" / "Ses05F_script03_2.txt").write_text(EMO)
    return root


def test_open_session_pairs_files_including_the_1b_oddity(tmp_path, points_at_caller):
    root = _release(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        session = open_session(root)
    assert [d.name for d in session] == ["Ses01F_impro01", "Ses05F_impro02", "Ses05M_script01_1"]
    assert session["Ses05M_script01_1"].labels_path.name == "Ses05M_script01_1b.txt"
    assert session["Ses05F_impro02"].turns == []
    assert [p.name for p in session.unpaired_labels] == ["Ses05F_script03_2.txt"]
    assert any("Ses05F_script03_2" in str(w.message) for w in caught)
    d = session["Ses01F_impro01"]
    assert d.actor == "F" and d.mocap.xyz.shape == (5, 55, 3) and len(d.turns) == 3
    assert d.frame_labels().shape == (5,)
    assert session.root == root
    points_at_caller(caught[0], __file__)
    assert str(caught[0].message) == (
        "open_session: 1 label file(s) without a motion file: Ses05F_script03_2.txt"
    )
    (root / "Session5" / "dialog" / "EmoEvaluation" / "Ses05M_script09.txt").write_text(EMO)
    with pytest.warns(UserWarning) as two:
        open_session(root)
    assert str(two[0].message).endswith(
        "2 label file(s) without a motion file: Ses05F_script03_2.txt, Ses05M_script09.txt"
    )
    late = Mocap(np.arange(1, 6), np.array([6.5, 9.0, 10.5, 11.2, 12.0]), np.zeros((5, 55, 3)))
    dialog = Dialog("Ses01F_late", write_mocap(tmp_path / "late.txt", late), d.labels_path)
    assert dialog.frame_labels().tolist() == ["neutral", "other", "angry", "other", "other"]
    assert dialog.frame_labels(merge_excited=True)[4] == "happy"  # keywords passed on
    assert [x.name for x in open_session(root, sessions=(1,))] == ["Ses01F_impro01"]
    assert len(open_session(root / "Session1")) == 1
    extra = root / "SessionExtra" / "dialog" / "MOCAP_rotated"
    write_mocap(extra / "Ses01F_extra.txt", _mocap(3), decimals=3)
    assert [x.name for x in open_session(root, sessions=(1,))] == ["Ses01F_impro01"]


def test_open_session_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a folder"):
        open_session(tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="MOCAP_rotated"):
        open_session(tmp_path)
    with pytest.warns(UserWarning, match="without a motion file"):
        session = open_session(_release(tmp_path))
    with pytest.raises(KeyError, match="no dialog"):
        session["Ses09F_x"]


def test_speaker_frames():
    from retarget_lib.iemocap import speaker_frames

    time = np.arange(0, 6, 0.5)
    turns = [_turn(1.0, 2.0, "ang", "S_F000"), _turn(3.0, 4.0, "sad", "S_M000")]
    f = speaker_frames(time, turns, "F")
    assert time[f].tolist() == [1.0, 1.5, 2.0]
    assert time[speaker_frames(time, turns, "M")].tolist() == [3.0, 3.5, 4.0]
    with pytest.raises(ValueError, match="speaker"):
        speaker_frames(time, turns, "X")


def test_the_frame_rate_estimate_from_first_and_last_rows():
    from retarget_lib.iemocap import DEFAULT_FPS, _estimate_fps

    def fps(frame, time):
        return _estimate_fps(np.array(frame, float), np.array(time, float))

    assert fps([1, 2], [0.0, 1 / 60]) == 60.0  # two rows are enough
    assert fps([1, 2, 7], [0.5, 0.5, 0.6]) == 60.0  # a repeated (rounded) time is fine
    assert fps([1, 2, 7], [0.0, 0.6, 0.6]) == 10.0
    assert fps([1, 2], [0.5, 0.5]) == DEFAULT_FPS == fps([1], [0.5])
    assert fps([0, 1000], [0.0, 7.0]) == 142.857  # to 0.001


def test_mocap_checks_its_rate_and_keeps_its_fields():
    with pytest.raises(ValueError, match=r"^fps must be positive, got 0$"):
        Mocap(np.arange(2), np.zeros(2), np.zeros((2, 55, 3)), fps=0)
    assert Mocap(np.arange(2), np.zeros(2), np.zeros((2, 55, 3)), fps=0.5).fps == 0.5
    three = ("CH1", "CH2", "CH3")
    m = Mocap(np.arange(4), np.arange(4) / 60, np.ones((4, 3, 3)), three, 60.0, Path("a.txt"))
    for other in (m.take(slice(1, 3)), m.replace_xyz(np.zeros((4, 3, 3)))):
        assert (other.names, other.fps, other.source) == (three, 60.0, Path("a.txt"))
    moved = m.replace_xyz(np.zeros((4, 3, 3)))
    np.testing.assert_array_equal(moved.frame, m.frame)
    np.testing.assert_array_equal(moved.time, m.time)
    assert not moved.xyz.any()


def test_write_mocap_refuses_what_it_cannot_write(tmp_path):
    m = _mocap(3)
    with pytest.raises(
        ValueError, match=r"^write_mocap: decimals must be None or an integer >= 0, got -1$"
    ):
        write_mocap(tmp_path / "a.txt", m, decimals=-1)
    with pytest.raises(ValueError, match=r"got '3'$"):
        write_mocap(tmp_path / "a.txt", m, decimals="3")  # type: ignore[arg-type]
    lines = write_mocap(tmp_path / "a.txt", m, decimals=0).read_text().splitlines()
    assert lines[2].split()[:2] == ["1", "0"]
    lines = write_mocap(tmp_path / "a.txt", m, decimals=2).read_text().splitlines()
    assert lines[3].split()[:2] == ["2", "0.51"]
    swapped = Mocap(m.frame, m.time, m.xyz, MARKERS[::-1])
    with pytest.raises(
        ValueError, match=r"^write_mocap: mocap.names must be MARKERS in file order, got \('RHD'"
    ):
        write_mocap(tmp_path / "a.txt", swapped)
    assert read_mocap(tmp_path / "a.txt").frame.dtype == np.int64


def test_the_frame_rate_comes_from_the_frames_and_times(tmp_path):
    t = 240
    xyz = np.random.default_rng(51).normal(size=(t, 55, 3))
    sixty = Mocap(frame=np.arange(1, t + 1), time=np.arange(t) / 60.0, xyz=xyz)
    assert read_mocap(write_mocap(tmp_path / "sixty.txt", sixty)).fps == 60.0
    skipped = Mocap(frame=np.arange(1, 2 * t, 2), time=np.arange(0, 2 * t, 2) / 120.0, xyz=xyz)
    assert read_mocap(write_mocap(tmp_path / "skip.txt", skipped)).fps == 120.0


def test_a_frame_number_with_a_fraction_names_its_line(tmp_path):
    t = 5
    xyz = np.zeros((t, 55, 3))
    path = write_mocap(
        tmp_path / "a.txt", Mocap(frame=np.arange(1, t + 1), time=np.arange(t) / 120, xyz=xyz)
    )
    lines = path.read_text().splitlines()
    lines[4] = "3.5" + lines[4][1:]  # the third data row, line 5 of the file
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"a\.txt, line 5: frame number 3\.5 is not an integer"):
        read_mocap(path)
