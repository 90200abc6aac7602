"""Data source selection and the pipeline diagram."""

from __future__ import annotations

import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

from retarget_lib import align, data, diagrams, profiles, source
from retarget_lib.iemocap import Mocap, Turn, write_emo_evaluation, write_mocap
from retarget_lib.markers import BLENDSHAPES, FACE_MARKERS


def test_retarget_data_points_at_a_release(tmp_path, monkeypatch):
    d = tmp_path / "Session1" / "dialog"
    m = Mocap(np.arange(1, 4), np.arange(3) / 120, np.zeros((3, 55, 3)))
    write_mocap(d / "MOCAP_rotated" / "Ses01F_impro01.txt", m)
    write_emo_evaluation(
        d / "EmoEvaluation" / "Ses01F_impro01.txt",
        [Turn(0.0, 0.02, "Ses01F_impro01_F000", "neu", 2, 2, 2)],
    )
    monkeypatch.setenv(source.ENV_DATA, str(tmp_path))
    assert data.session_root() == tmp_path
    assert not data.is_synthetic() and not data.is_scanned()
    book = data.open_book()
    assert book.root == tmp_path and not book.synthetic
    assert book.source.describe() == f"IEMOCAP release at {tmp_path}"
    assert [x.name for x in data.book_session()] == ["Ses01F_impro01"]


def test_retarget_data_must_exist(tmp_path, monkeypatch):
    monkeypatch.setenv(source.ENV_DATA, str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="RETARGET_DATA"):
        data.session_root()


def test_pipeline_figure_has_every_step_and_edge():
    fig = diagrams.pipeline_figure()
    ax = fig.axes[0]
    boxes = [p.get_gid() for p in ax.patches if isinstance(p, FancyBboxPatch)]
    arrows = [p.get_gid() for p in ax.patches if isinstance(p, FancyArrowPatch)]
    assert boxes == [f"step-{s.key}" for s in diagrams.PIPELINE_STEPS]
    assert arrows == [f"edge-{a}-{b}" for a, b in diagrams.PIPELINE_EDGES]
    keys = {s.key for s in diagrams.PIPELINE_STEPS}
    assert all(a in keys and b in keys for a, b in diagrams.PIPELINE_EDGES)
    texts = " ".join(t.get_text() for t in ax.texts)
    for section in ("§4.1", "§4.2", "§5.1", "§5.2", "§5.3", "§6.1", "§6.2"):
        assert section in texts


def test_one_source_names_the_actor_and_the_profile_read_from_the_environment(monkeypatch):
    for name in (source.ENV_ACTOR, source.ENV_PROFILE, source.ENV_DATA):
        monkeypatch.delenv(name, raising=False)
    assert source.book_source() == source.BookSource("scan", "book", None)
    assert source.book_source().scanned and source.book_source().dialogs == 6
    monkeypatch.setenv(source.ENV_ACTOR, "procedural")
    monkeypatch.setenv(source.ENV_PROFILE, "paper")
    chosen = source.book_source()
    assert (chosen.actor, chosen.profile, chosen.dialogs, chosen.scanned) == (
        "procedural",
        "paper",
        14,
        False,
    )
    assert chosen.describe() == "synthetic actor (procedural)" and data.is_synthetic()
    monkeypatch.setenv(source.ENV_ACTOR, "puppet")
    with pytest.raises(
        ValueError, match=r"RETARGET_ACTOR='puppet': expected one of \('procedural', 'scan'\)"
    ):
        source.book_source()
    monkeypatch.setenv(source.ENV_ACTOR, "scan")
    monkeypatch.setenv(source.ENV_PROFILE, "huge")
    with pytest.raises(ValueError, match=r"unknown profile 'huge' \(from RETARGET_PROFILE\)"):
        source.book_source()
    with pytest.raises(ValueError, match=r"profile 'huge': expected one of \['book', 'paper'\]"):
        source.BookSource(profile="huge")
    monkeypatch.setenv(source.ENV_PROFILE, "paper")
    monkeypatch.setenv(source.ENV_DATA, "/no/such/release")  # the profile alone does not need it
    assert source.profile_name() == "paper" == profiles.profile().name
    # a profile sizes both the data and the networks, and the records' keys hold its dialogs
    assert set(source.DIALOGS) == set(profiles.PROFILES)
    assert all(p.dialogs == source.DIALOGS[name] for name, p in profiles.PROFILES.items())


def test_opening_a_session_imports_no_torch():
    code = (
        "import sys; from retarget_lib import data, source; "
        "data.is_synthetic(); data.is_scanned(); source.book_source().dialogs; "
        "assert 'torch' not in sys.modules, 'torch was imported'"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr


@pytest.fixture(scope="module")
def scanned_root(tmp_path_factory):
    from retarget_lib.synth import scanned

    mp = pytest.MonkeyPatch()
    mp.setattr(scanned, "DIALOG_S", (40.0, 45.0))
    try:
        return scanned.generate(tmp_path_factory.mktemp("scan"), scanned.ScannedSession(dialogs=2))
    finally:
        mp.undo()


@pytest.mark.slow
def test_rigs_of_a_scanned_session(scanned_root):
    from retarget_lib.characters import load_character
    from retarget_lib.iemocap import open_session

    session = open_session(scanned_root, sessions=(1,))
    assert data.is_scanned(scanned_root) and data.is_synthetic(scanned_root)
    calibration = data.calibration_rig(session)
    thesis_way = data.character_rig(session)
    assert data.book_rig(session).deltas.tobytes() == thesis_way.deltas.tobytes()
    # the character rig: the scan character's marker displacements, turned into her frame
    # and sized to her face by the fit of her neutral onto the character's markers
    scan = load_character("scan")
    frame = align.fit(thesis_way.neutral, scan.marker_positions())
    np.testing.assert_allclose(
        thesis_way.deltas, frame.directions(scan.marker_deltas()), atol=1e-12
    )
    length = np.linalg.norm(scan.marker_deltas(), axis=2)
    ratio = np.linalg.norm(thesis_way.deltas, axis=2) / np.where(length == 0, np.nan, length)
    assert np.nanstd(ratio) < 1e-9 and 0.8 < np.nanmean(ratio) < 1.25  # a turn keeps lengths
    assert 1.0 < frame.turn_deg < 15.0  # her face and the generic head differ: a small turn
    # the calibration rig measures her own shapes: blinking moves her lid about as far in both
    i, lid = BLENDSHAPES.index("left_eye_closed"), FACE_MARKERS.index("LLID")
    assert abs(calibration.deltas[i, lid, 2] - thesis_way.deltas[i, lid, 2]) < 4.0


def test_session_statistics_measure_a_session(scanned_root):
    from retarget_lib import difficulty
    from retarget_lib.iemocap import open_session
    from retarget_lib.synth import load_ground_truth

    session = open_session(scanned_root, sessions=(1,))
    rig = data.calibration_rig(session)
    st = difficulty.session_statistics(session, rig)
    turns = [t for d in session for t in d.turns]
    assert st.dialogs == 2 and st.turns == len(turns)
    assert st.minutes == pytest.approx(sum(len(d.mocap) for d in session) / 120 / 60)
    assert sum(st.label_shares.values()) == pytest.approx(1.0)
    assert st.turn_max_s == pytest.approx(max(t.end - t.start for t in turns))
    assert 0.5 < st.explained < 1.0 and st.residual_mm > 0.1
    assert 0 < st.zero_share < 1 and 0 <= st.jump_still < st.jump_moving < 1
    # the session keeps the 53 control curves beside the 14 weights
    truth = load_ground_truth(scanned_root, session.dialogs[0].name)
    assert truth.controls is not None and truth.controls.shape[1] == 53


def test_session_statistics_need_labels(tmp_path):
    from retarget_lib import difficulty
    from retarget_lib.iemocap import open_session
    from retarget_lib.rig import Rig

    d = tmp_path / "Session1" / "dialog" / "MOCAP_rotated"
    write_mocap(
        d / "Ses01F_impro01.txt", Mocap(np.arange(1, 4), np.arange(3) / 120, np.zeros((3, 55, 3)))
    )
    session = open_session(tmp_path, sessions=(1,))
    with pytest.raises(ValueError, match=r"no dialog of .* has a label file"):
        difficulty.session_statistics(session, Rig(np.zeros((53, 3)), np.zeros((14, 53, 3))))
