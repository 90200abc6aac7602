"""The measures of evaluate beyond the cost: their values on series worked by hand, their
limits, and the t-tests' edge cases (the cost itself is tested in test_cost.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from retarget_lib import evaluate
from retarget_lib.evaluate import SurveyAnswer, TTest
from retarget_lib.markers import BLENDSHAPES


def _quadratic(frames: int) -> np.ndarray:
    """Weight k of frame t is k t² / 1000: its second difference is the constant 2k / 1000."""
    t = np.arange(frames, dtype=float)[:, None]
    return np.arange(14)[None, :] * t**2 / 1000


def test_jitter_is_the_mean_absolute_second_difference_per_shape():
    w = _quadratic(5)
    w[:, 0] = [0.0, 0.5, 0.0, 0.5, 0.0]  # second differences ±1
    expected = np.arange(14) * 2 / 1000
    expected[0] = 1.0
    np.testing.assert_allclose(evaluate.jitter(w), expected, atol=1e-15)
    np.testing.assert_allclose(evaluate.jitter(_quadratic(3)), np.arange(14) * 2 / 1000)
    with pytest.raises(ValueError, match=r"^jitter needs at least 3 frames, got 2$"):
        evaluate.jitter(_quadratic(2))


def test_eye_asymmetry_is_left_minus_right():
    w = np.zeros((2, 14))
    w[:, BLENDSHAPES.index("left_eye_closed")] = [0.8, 0.1]
    w[:, BLENDSHAPES.index("right_eye_closed")] = [0.3, 0.4]
    np.testing.assert_allclose(evaluate.eye_asymmetry(w), [0.5, -0.3])


def test_weight_error_per_shape_and_its_refusals():
    estimate, truth = np.full((4, 3), 0.2), np.full((4, 3), 0.5)
    truth[:, 2] = [0.2, 0.2, 0.6, 0.6]
    np.testing.assert_allclose(evaluate.weight_error(estimate, truth), [0.3, 0.3, 0.2])
    gap = estimate.copy()
    gap[1] = np.nan
    with pytest.raises(ValueError, match=r"^estimate has NaN or infinite values in 1 frames"):
        evaluate.weight_error(gap, truth)
    with pytest.raises(ValueError, match=r"^truth has NaN or infinite values in 1 frames"):
        evaluate.weight_error(truth, gap)
    with pytest.raises(
        ValueError,
        match=r"^estimate and truth must have the same shape, got \(4, 3\) and \(3, 3\)$",
    ):
        evaluate.weight_error(estimate, truth[:3])


def test_plateaus_and_jumps_on_two_frames_and_at_the_threshold():
    w = np.zeros((2, 14))
    w[1, :7] = 0.25  # seven shapes step by exactly the threshold, seven hold still
    np.testing.assert_allclose(evaluate.plateau_length(w), [1.0] * 7 + [2.0] * 7)
    assert evaluate.jump_share(w, threshold=0.25).tolist() == [0.0] * 14  # not larger
    assert evaluate.jump_share(w, threshold=0.2).tolist() == [1.0] * 7 + [0.0] * 7
    with pytest.raises(ValueError, match=r"^plateau_length needs at least 2 frames, got 1$"):
        evaluate.plateau_length(w[:1])
    with pytest.raises(ValueError, match=r"^jump_share needs at least 2 frames, got 1$"):
        evaluate.jump_share(w[:1])


def test_paired_difference_refuses_folds_that_are_not_a_list():
    with pytest.raises(ValueError, match=r"got \(2, 2\) and \(2, 2\)$"):
        evaluate.paired_difference([[1.0, 2.0], [3.0, 4.0]], [[1.0, 2.0], [3.0, 5.0]])
    assert evaluate.paired_difference([1, 2, 4], [2, 2, 2]) == evaluate.PairedDifference(
        1 / 3, pytest.approx(1 / 3 / (np.std([-1, 0, 2], ddof=1) / np.sqrt(3))), 1, 3
    )


def test_common_frames_names_what_is_wrong():
    with pytest.raises(ValueError, match=r"^common_frames needs at least one array of weights$"):
        evaluate.common_frames()
    with pytest.raises(ValueError, match=r"^weights\[1\] must have shape \(T, 14\), got \(3, 2\)$"):
        evaluate.common_frames(np.zeros((3, 14)), np.zeros((3, 2)))


def test_a_p_value_equal_to_alpha_is_not_significant():
    at = TTest(3.0, 1.0, 10, 4.0, -2.0, 0.05, "less")
    assert at.verdict(alpha=0.05) == "No significance"
    assert at.verdict(alpha=0.0501) == "RBFN significantly better"


def test_ttest_from_summary_keeps_what_it_was_given():
    result = evaluate.ttest_from_summary(3.0, 2.0, 2, mu=3.5)
    assert (result.mean, result.sd, result.n, result.mu) == (3.0, 2.0, 2, 3.5)
    assert result.t == pytest.approx(-0.5 / (2.0 / np.sqrt(2)))
    assert result.p == pytest.approx(stats.t.cdf(result.t, 1))
    with pytest.raises(ValueError, match=r"^mean must be a finite number, got nan$"):
        evaluate.ttest_from_summary(float("nan"), 1.0, 5)


def _answers(ratings, expression="sad"):
    return [SurveyAnswer(f"P{i}", "human", expression, r, False) for i, r in enumerate(ratings)]


def _fields(test: TTest) -> tuple:
    return tuple(
        "nan" if isinstance(v, float) and math.isnan(v) else v for v in vars(test).values()
    )


def test_the_limiting_tests_of_one_rating_and_of_unanimous_ratings():
    one = evaluate.survey(_answers([5])).total
    assert _fields(one) == (5.0, "nan", 1, 4.0, "nan", "nan", "less")
    at_mu = evaluate.survey(_answers([4, 4]), alternative="greater").total
    assert _fields(at_mu) == (4.0, 0.0, 2, 4.0, 0.0, 0.5, "greater")
    above = evaluate.survey(_answers([5, 5])).total
    assert _fields(above) == (5.0, 0.0, 2, 4.0, np.inf, 1.0, "less")
    greater = evaluate.survey(_answers([5, 5]), mu=3.0, alternative="greater").total
    assert _fields(greater) == (5.0, 0.0, 2, 3.0, np.inf, 0.0, "greater")
    spread = evaluate.survey(_answers([4, 5])).total  # sd 0.71: an ordinary test
    assert spread == evaluate.ttest_from_summary(4.5, np.std([4, 5], ddof=1), 2)


def test_survey_lists_blanks_orders_expressions_and_names_bad_answers():
    answers = [
        *_answers([3, None, 5], "sad"),
        *_answers([2, 6], "bored"),  # not one of the thesis's five: after them
        *_answers([4, 6], "angry"),
    ]
    result = evaluate.survey(answers)
    assert list(result.by_expression) == ["angry", "sad", "bored"]
    assert result.blank == (("P1", "human", "sad"),)
    with pytest.raises(
        ValueError,
        match=r"^survey: 'P0' answered 0 for human/sad; answers are integers 1 to 7 or blank$",
    ):
        evaluate.survey(_answers([0]))
    with pytest.raises(ValueError, match=r"^survey: no answered pair to analyse$"):
        evaluate.survey(_answers([None]))


def test_power_on_few_ratings_matches_a_simulation():
    # with 4 ratings the degrees of freedom (n - 1 = 3) matter: 2 or 5 would be far off
    rng = np.random.default_rng(1)
    shift, sd, n = 1.0, 1.0, 4
    ratings = rng.normal(shift, sd, size=(40000, n))
    t = ratings.mean(axis=1) / (ratings.std(axis=1, ddof=1) / np.sqrt(n))
    simulated = np.mean(t > stats.t.ppf(0.95, n - 1))
    assert evaluate.ttest_power(shift, sd, n) == pytest.approx(simulated, abs=0.01)
    assert evaluate.ttest_power(-shift, 0.5, 2) > 0.05  # two ratings, and a small sd, are allowed
    for bad_sd, bad_alpha in ((np.inf, 0.05), (0.0, 0.05), (1.0, 0.0), (1.0, 1.0)):
        with pytest.raises(
            ValueError,
            match=rf"^need sd > 0 and 0 < alpha < 1, got sd={bad_sd!r}, alpha={bad_alpha!r}$",
        ):
            evaluate.ttest_power(shift, bad_sd, n, alpha=bad_alpha)
