"""The thesis's cost (sections 5 and 6.1): rig reconstruction, distances by region, tables."""

from __future__ import annotations

import numpy as np
import pytest

from retarget_lib import evaluate
from retarget_lib.markers import FACE_MARKERS
from retarget_lib.rig import Rig


def _rig(seed: int = 0) -> Rig:
    rng = np.random.default_rng(seed)
    return Rig(rng.normal(0, 40, size=(53, 3)), rng.normal(0, 3, size=(14, 53, 3)))


def test_perfect_weights_cost_nothing():
    rig = _rig()
    w = np.random.default_rng(1).uniform(size=(20, 14))
    assert evaluate.cost(w, rig.reconstruct(w), rig) == pytest.approx(
        dict.fromkeys(evaluate.COST_REGIONS, 0.0), abs=1e-9
    )


def test_cost_sums_euclidean_distances_per_region():
    rig = _rig()
    w = np.zeros((4, 14))
    frames = rig.reconstruct(w).copy()
    mouth = FACE_MARKERS.index("Mou1")
    eye = FACE_MARKERS.index("RLID")
    cheek = FACE_MARKERS.index("LC1")  # in no cost region: counts in the total only
    frames[:, mouth] += [3.0, 4.0, 0.0]  # 5 mm each frame
    frames[2, eye] += [0.0, 0.0, -2.0]
    frames[1, cheek] += [1.0, 0.0, 0.0]
    c = evaluate.cost(w, frames, rig)
    assert c == pytest.approx({"eyes": 2.0, "brows": 0.0, "mouth": 20.0, "total": 23.0})
    d = evaluate.marker_distances(w, frames, rig)
    assert d.shape == (4, 53) and d[0, mouth] == pytest.approx(5.0)


def test_cost_table_has_one_row_per_expression_and_a_total():
    rig = _rig()
    rng = np.random.default_rng(2)
    weights = {e: rng.uniform(size=(10, 14)) for e in ("sad", "angry")}
    frames = {
        e: rig.reconstruct(w) + rng.normal(0, 1, size=(10, 53, 3)) for e, w in weights.items()
    }
    table = evaluate.cost_table(weights, frames, rig)
    assert list(table) == ["angry", "sad", "total"]
    for r in evaluate.COST_REGIONS:
        assert table["total"][r] == pytest.approx(table["angry"][r] + table["sad"][r])
    assert table["sad"] == evaluate.cost(weights["sad"], frames["sad"], rig)


def test_cost_rejects_mismatched_or_missing_input():
    rig = _rig()
    w = np.zeros((5, 14))
    frames = rig.reconstruct(w)
    with pytest.raises(ValueError, match=r"frames must have shape \(5, 53, 3\)"):
        evaluate.cost(w, frames[:4], rig)
    holes = frames.copy()
    holes[3, 7, 0] = np.nan
    with pytest.raises(ValueError, match=r"1 frames \(first: 3\); clean"):
        evaluate.cost(w, holes, rig)
    unanswered = w.copy()
    unanswered[[1, 4]] = np.nan  # an RNN gives no answer at a sequence's edges
    with pytest.raises(ValueError, match=r"weights has NaN .* 2 frames \(first: 1\); keep"):
        evaluate.cost(unanswered, frames, rig)
    with pytest.raises(ValueError, match="same sequences"):
        evaluate.cost_table({"angry": w}, {"sad": frames}, rig)
    with pytest.raises(
        ValueError, match=r"^'total' is the name of the sum row; name the sequences otherwise$"
    ):
        evaluate.cost_table({"total": w}, {"total": frames}, rig)


def test_check_weights_gives_float64_and_names_the_shape_it_expects():
    assert evaluate.check_weights(np.zeros((3, 14), dtype=int)).dtype == np.float64
    assert evaluate.check_weights(np.zeros((2, 53)), shapes=None).shape == (2, 53)
    with pytest.raises(ValueError, match=r"^weights must have shape \(T, 14\), got \(14,\)$"):
        evaluate.check_weights(np.zeros(14))
    with pytest.raises(ValueError, match=r"^truth must have shape \(T, K\), got \(2, 3, 1\)$"):
        evaluate.check_weights(np.zeros((2, 3, 1)), "truth", shapes=None)


def test_the_measures_of_weights_reject_a_forgotten_common_frames():
    w = np.random.default_rng(0).random((6, 14))
    unanswered = w.copy()
    unanswered[[0, 5]] = np.nan  # the RNN's margins, not cut away
    for measure in (
        evaluate.jitter,
        evaluate.plateau_length,
        evaluate.jump_share,
        evaluate.eye_asymmetry,
    ):
        with pytest.raises(ValueError, match=r"weights has NaN .* 2 frames \(first: 0\)"):
            measure(unanswered)
        assert np.isfinite(measure(w)).all()
    with pytest.raises(ValueError, match=r"truth has NaN .* 2 frames"):
        evaluate.weight_error(w, unanswered)
    controls = evaluate.weight_error(
        np.zeros((4, 53)), np.full((4, 53), 0.25)
    )  # any number of shapes
    np.testing.assert_allclose(controls, np.full(53, 0.25))
    with pytest.raises(ValueError, match="same shape"):
        evaluate.weight_error(np.zeros((4, 53)), np.zeros((4, 14)))
    keep = evaluate.common_frames(w, unanswered)  # what the caller forgot: still takes NaN
    assert keep.tolist() == [False, True, True, True, True, False]
    assert np.isfinite(evaluate.jitter(unanswered[keep])).all()


def test_plateaus_and_jumps_tell_steps_from_smooth_motion():
    t = np.linspace(0, 1, 120)
    smooth = np.tile(0.5 + 0.4 * np.sin(2 * np.pi * t)[:, None], (1, 14))
    steps = np.round(smooth * 2) / 2  # three levels, long plateaus and big jumps
    assert np.all(evaluate.plateau_length(smooth) == pytest.approx(1.0))
    assert np.all(evaluate.plateau_length(steps) > 20)
    assert np.all(evaluate.jump_share(smooth) == 0)
    assert np.all(evaluate.jump_share(steps) > 0)
    assert evaluate.plateau_length(np.zeros((10, 14)))[0] == 10
    with pytest.raises(ValueError, match="at least 2 frames"):
        evaluate.jump_share(np.zeros((1, 14)))


def test_paired_difference_of_fold_costs():
    d = evaluate.paired_difference([10.0, 11.0, 9.0, 10.5, 10.0], [11.0, 12.5, 9.5, 11.0, 11.5])
    assert d.mean == pytest.approx(-1.0) and d.wins == 5 and d.n == 5
    diffs = np.array([-1.0, -1.5, -0.5, -0.5, -1.5])
    assert d.t == pytest.approx(diffs.mean() / (diffs.std(ddof=1) / np.sqrt(5)))
    with pytest.raises(ValueError, match="equal-length"):
        evaluate.paired_difference([1.0, 2.0], [1.0])
    same = evaluate.paired_difference([3.0, 4.0, 5.0], [3.0, 4.0, 5.0])
    assert same.t == 0.0 and same.mean == 0.0 and same.wins == 0  # a setting against itself
    assert evaluate.paired_difference([1.0, 2.0], [2.0, 3.0]).t == -np.inf
