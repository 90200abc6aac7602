"""Data source selection and the pipeline diagram."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

from retarget_lib import data, diagrams
from retarget_lib.iemocap import Mocap, Turn, write_emo_evaluation, write_mocap


def test_retarget_data_points_at_a_release(tmp_path, monkeypatch):
    d = tmp_path / "Session1" / "dialog"
    m = Mocap(np.arange(1, 4), np.arange(3) / 120, np.zeros((3, 55, 3)))
    write_mocap(d / "MOCAP_rotated" / "Ses01F_impro01.txt", m)
    write_emo_evaluation(
        d / "EmoEvaluation" / "Ses01F_impro01.txt",
        [Turn(0.0, 0.02, "Ses01F_impro01_F000", "neu", 2, 2, 2)],
    )
    monkeypatch.setenv(data.ENV_VAR, str(tmp_path))
    assert data.session_root() == tmp_path
    assert not data.is_synthetic()
    assert [x.name for x in data.book_session()] == ["Ses01F_impro01"]


def test_retarget_data_must_exist(tmp_path, monkeypatch):
    monkeypatch.setenv(data.ENV_VAR, str(tmp_path / "missing"))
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
