"""Section 6.2's statistics: Table 4 from its summary numbers, and raw Likert answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from retarget_lib import evaluate, thesis
from retarget_lib.evaluate import SurveyAnswer


@pytest.mark.parametrize("group", list(thesis.TABLE_4))
def test_table_4_recomputed_from_its_summary_statistics(group):
    mean, sd, n, t, outcome = thesis.TABLE_4[group]
    test = evaluate.ttest_from_summary(mean, sd, n, mu=4.0)
    assert round(test.t, 3) == round(t, 3)
    assert test.verdict(thesis.SURVEY_ALPHA) == outcome
    assert test.p == pytest.approx(stats.t.cdf(t, n - 1), rel=1e-6)


def test_greater_alternative_and_bad_summaries():
    up = evaluate.ttest_from_summary(4.5, 1.0, 30, alternative="greater")
    assert up.t > 0 and up.p < 0.05 and up.verdict() == "RNN significantly better"
    assert evaluate.ttest_from_summary(4.5, 1.0, 30).p > 0.95  # the other tail
    with pytest.raises(ValueError, match="n must be an integer"):
        evaluate.ttest_from_summary(3.0, 1.0, 1)
    with pytest.raises(ValueError, match="sd must be a positive"):
        evaluate.ttest_from_summary(3.0, 0.0, 10)
    with pytest.raises(ValueError, match="alternative"):
        evaluate.ttest_from_summary(3.0, 1.0, 10, alternative="two-sided")


def _answers(seed: int = 0, blank: int = 3) -> list[SurveyAnswer]:
    rng = np.random.default_rng(seed)
    out = []
    for p in range(20):
        for c in ("human", "cartoon", "beast"):
            for e in ("angry", "sad"):
                out.append(
                    SurveyAnswer(f"P{p}", c, e, int(rng.integers(1, 8)), bool(rng.integers(2)))
                )
    for k in rng.choice(len(out), blank, replace=False):
        a = out[k]
        out[k] = SurveyAnswer(a.participant, a.character, a.expression, None, a.rnn_first)
    return out


def test_survey_matches_scipy_on_generated_answers():
    answers = _answers()
    result = evaluate.survey(answers)
    rated = [a for a in answers if a.answer is not None]
    oriented = {a: (8 - a.answer if a.rnn_first else a.answer) for a in rated}
    groups = {
        **{e: [oriented[a] for a in rated if a.expression == e] for e in ("angry", "sad")},
        **{c: [oriented[a] for a in rated if a.character == c] for c in ("human", "cartoon", "beast")},
        "total": list(oriented.values()),
    }  # fmt: skip
    assert list(result.rows()) == list(groups)
    for name, ratings in groups.items():
        ours = result.rows()[name]
        ref = stats.ttest_1samp(ratings, 4.0, alternative="less")
        assert ours.n == len(ratings)
        assert ours.t == pytest.approx(ref.statistic, rel=1e-10)
        assert ours.p == pytest.approx(ref.pvalue, rel=1e-10)
    assert len(result.blank) == 3 and result.total.n == len(answers) - 3


def test_orientation_makes_seven_favour_the_rnn():
    # everyone prefers the RNN's clip, whichever side of the pair it is shown on
    answers = [
        SurveyAnswer(f"P{p}{first}", "human", "happy", (1 if first else 7), first)
        for p in range(10)
        for first in (True, False)
        if not (p == 0 and first)
    ]
    answers.append(SurveyAnswer("P0True", "human", "happy", 2, True))  # one 6, so the sd is not 0
    assert sorted(a.rating for a in answers)[:2] == [6, 7]
    result = evaluate.survey(answers, alternative="greater")
    assert result.total.mean > 6.5 and result.total.verdict() == "RNN significantly better"
    assert evaluate.survey(answers).total.p > 0.99  # the "RBFN better" tail finds nothing


def test_survey_rejects_bad_answers():
    with pytest.raises(ValueError, match=r"'P1' answered 9 for human/sad"):
        evaluate.survey([SurveyAnswer("P1", "human", "sad", 9, False)])
    twice = [SurveyAnswer("P1", "human", "sad", 3, False)] * 2
    with pytest.raises(ValueError, match="rated human/sad twice"):
        evaluate.survey(twice)
    with pytest.raises(ValueError, match="no answered pair"):
        evaluate.survey([SurveyAnswer("P1", "human", "sad", None, False)])


def test_unanimous_and_single_rating_groups_get_limits_not_errors():
    same = [SurveyAnswer(f"P{i}", "human", "sad", 3, False) for i in range(5)]
    one = [SurveyAnswer("P9", "beast", "angry", 5, False)]
    result = evaluate.survey(same + one)
    sad, angry = result.by_expression["sad"], result.by_expression["angry"]
    assert list(result.by_expression) == ["angry", "sad"]  # the book's order of expressions
    assert sad.t == -np.inf and sad.p == 0.0 and sad.verdict() == "RBFN significantly better"
    assert np.isnan(angry.t) and np.isnan(angry.p) and angry.verdict() == "No significance"
    assert evaluate.survey(same, alternative="greater").total.p == 1.0
    neutral = [SurveyAnswer(f"P{i}", "human", "sad", 4, False) for i in range(3)]
    assert evaluate.survey(neutral).total.verdict() == "No significance"
    with pytest.raises(ValueError, match="alternative"):
        evaluate.survey(same, alternative="both")


def test_common_frames_skips_rows_any_method_left_out():
    a = np.zeros((6, 14))
    b = np.zeros((6, 14))
    b[[0, 5]] = np.nan
    assert evaluate.common_frames(a, b).tolist() == [False, True, True, True, True, False]
    with pytest.raises(ValueError, match="different frame counts"):
        evaluate.common_frames(a, b[:4])


def test_power_matches_a_simulation():
    rng = np.random.default_rng(0)
    shift, sd, n = -0.4, 1.3, 40
    ratings = rng.normal(4.0 + shift, sd, size=(4000, n))
    t = (ratings.mean(axis=1) - 4.0) / (ratings.std(axis=1, ddof=1) / np.sqrt(n))
    simulated = np.mean(stats.t.cdf(t, n - 1) < 0.05)
    assert evaluate.ttest_power(shift, sd, n) == pytest.approx(simulated, abs=0.025)
    assert evaluate.ttest_power(0.0, sd, n) == pytest.approx(0.05)  # no shift: the false-alarm rate
    assert evaluate.ttest_power(shift, sd, 4 * n) > evaluate.ttest_power(shift, sd, n)
    with pytest.raises(ValueError, match="n must be"):
        evaluate.ttest_power(shift, sd, 1)
