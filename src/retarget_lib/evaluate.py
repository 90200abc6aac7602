"""How good retargeted weights are: the thesis's cost, what that cost cannot see, and the survey.

**The cost** (sections 5 and 6.1 of the thesis) lives in :mod:`retarget_lib.cost`
and is re-exported here: :func:`marker_distances`, :func:`cost`, :func:`cost_table`
and :data:`COST_REGIONS`. :func:`common_frames` picks the frames every method
predicted, as section 6.1 compares the RBFN and the RNN only where both have an answer.

**Faults by eye.** The thesis noticed two faults by eye: solved weights *shake* (section 5.1,
eyelids, mouth and brows tremble from frame to frame) and the eyes close *out
of step* (one eye half closed while the other is open). Both are measured
here so that the solve, the RBFN and the RNN can be compared on them:

* :func:`jitter`: the mean absolute second difference of each weight,
  ``|w[t+1] - 2 w[t] + w[t-1]|``. Smooth motion has small second differences
  whatever its speed; frame-to-frame trembling has large ones.
* :func:`eye_asymmetry`: left minus right eye-closed weight, per frame.

:func:`plateau_length` and :func:`jump_share` describe the stepwise output of
a classifier (weights that sit still, then jump).

On synthetic data the true weights are known, so :func:`weight_error` compares
any estimate with them directly.

**Comparing settings.** :func:`paired_difference` compares the fold costs of
two settings run on the same folds (a paired t over the folds).

**The user study** (section 6.2): participants rated pairs of clips on a
7-point Likert scale, oriented so that 7 favours the RNN and 1 the RBFN, and
each group of ratings was tested against the neutral 4 with a one-sided
Student's t-test. :func:`ttest_from_summary` redoes that test from a published
mean, standard deviation and count (the thesis's Table 4); :func:`survey`
does it from raw answers (:class:`SurveyAnswer`), per expression, per
character and in total.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import stats

from .cost import COST_REGIONS, check_weights, cost, cost_table, marker_distances
from .markers import BLENDSHAPES, EXPRESSIONS

__all__ = [
    "COST_REGIONS",
    "PairedDifference",
    "SurveyAnswer",
    "SurveyResult",
    "TTest",
    "common_frames",
    "cost",
    "cost_table",
    "eye_asymmetry",
    "jitter",
    "jump_share",
    "marker_distances",
    "paired_difference",
    "plateau_length",
    "survey",
    "ttest_from_summary",
    "ttest_power",
    "weight_error",
]

_LEFT_EYE = BLENDSHAPES.index("left_eye_closed")
_RIGHT_EYE = BLENDSHAPES.index("right_eye_closed")


def jitter(weights: np.ndarray) -> np.ndarray:
    """``(14,)``: the mean absolute second difference of each blendshape weight over time."""
    w = check_weights(weights, finite=True)
    if len(w) < 3:
        raise ValueError(f"jitter needs at least 3 frames, got {len(w)}")
    return np.abs(np.diff(w, n=2, axis=0)).mean(axis=0)


def eye_asymmetry(weights: np.ndarray) -> np.ndarray:
    """``(T,)``: left minus right eye-closed weight (0 when both eyes move together)."""
    w = check_weights(weights, finite=True)
    return w[:, _LEFT_EYE] - w[:, _RIGHT_EYE]


def weight_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``(K,)``: the mean absolute difference between estimated and true weights ``(T, K)``, per shape.

    K is the thesis's 14, or any other number of shapes (the face model's 53 controls).
    """
    e = check_weights(estimate, "estimate", finite=True, shapes=None)
    t = check_weights(truth, "truth", finite=True, shapes=None)
    if e.shape != t.shape:
        raise ValueError(
            f"estimate and truth must have the same shape, got {e.shape} and {t.shape}"
        )
    return np.abs(e - t).mean(axis=0)


def plateau_length(weights: np.ndarray) -> np.ndarray:
    """``(14,)``: the mean length, in frames, of runs over which a weight does not change at all.

    Section 4.2 of the thesis describes RNN output that "is the same for a
    couple of frames" and then jumps; this measures the first half of that.
    Continuous estimates (the solve, the RBFN) give runs of 1 to 2 frames. A
    blendshape that stays at 0 for long stretches (as true weights do) has long
    runs too, so compare estimates of the same sequences, not them with the truth.
    """
    w = check_weights(weights, finite=True)
    if len(w) < 2:
        raise ValueError(f"plateau_length needs at least 2 frames, got {len(w)}")
    changes = (np.diff(w, axis=0) != 0).sum(axis=0)
    return len(w) / (changes + 1)


def jump_share(weights: np.ndarray, threshold: float = 0.1) -> np.ndarray:
    """``(14,)``: the share of frame-to-frame steps larger than ``threshold`` (the other half)."""
    w = check_weights(weights, finite=True)
    if len(w) < 2:
        raise ValueError(f"jump_share needs at least 2 frames, got {len(w)}")
    return (np.abs(np.diff(w, axis=0)) > threshold).mean(axis=0)


@dataclass(frozen=True)
class PairedDifference:
    """Fold-by-fold comparison of two settings run on the same folds.

    Attributes:
        mean: mean over the folds of ``a - b`` (negative: ``a`` costs less).
        t: the paired t statistic, ``mean / (sd / sqrt(n))``; about 2.8 or more
            in size is significant at 5 % (two-sided) for five folds.
        wins: in how many folds ``a`` costs less than ``b``.
        n: number of folds.
    """

    mean: float
    t: float
    wins: int
    n: int


def paired_difference(a: Sequence[float], b: Sequence[float]) -> PairedDifference:
    """Compare per-fold costs ``a`` and ``b`` (same folds, same order)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1 or len(x) < 2:
        raise ValueError(
            f"paired_difference: need two equal-length lists of >= 2 folds, got {x.shape} and {y.shape}"
        )
    d = x - y
    sd = d.std(ddof=1)
    if sd == 0:  # every fold differs by the same amount: no spread to divide by
        t = 0.0 if d.mean() == 0 else float(np.copysign(np.inf, d.mean()))
    else:
        t = d.mean() / (sd / np.sqrt(len(d)))
    return PairedDifference(float(d.mean()), float(t), int((d < 0).sum()), len(d))


def common_frames(*weights: np.ndarray) -> np.ndarray:
    """``(T,)`` bool: the frames for which every one of ``weights`` has a finite prediction.

    An RNN whose windows reach past either end of a sequence gives NaN rows
    there; section 6.1 skips those frames for every method it compares.
    """
    if not weights:
        raise ValueError("common_frames needs at least one array of weights")
    arrays = [check_weights(w, f"weights[{i}]") for i, w in enumerate(weights)]
    if len({len(w) for w in arrays}) != 1:
        raise ValueError(f"the weights cover different frame counts: {[len(w) for w in arrays]}")
    return np.logical_and.reduce([np.isfinite(w).all(axis=1) for w in arrays])


@dataclass(frozen=True)
class TTest:
    """A one-sample Student's t-test of ratings against a neutral value.

    Attributes:
        mean, sd, n: the ratings' mean, standard deviation and count. :func:`survey`
            uses the sample sd (divisor ``n - 1``), as a one-sample t-test should;
            :func:`ttest_from_summary` uses whatever sd it is given.
        mu: the value tested against (4, the middle of a 7-point scale).
        t: ``(mean - mu) / (sd / sqrt(n))``; infinite when every rating is the same
            and differs from ``mu``, NaN when there are fewer than 2 ratings.
        p: the one-sided p-value in the direction of ``alternative`` (NaN with ``t``).
        alternative: ``"less"`` (the ratings lean to 1) or ``"greater"`` (to 7).
    """

    mean: float
    sd: float
    n: int
    mu: float
    t: float
    p: float
    alternative: Literal["less", "greater"]

    def verdict(self, alpha: float = 0.05, low: str = "RBFN", high: str = "RNN") -> str:
        """The thesis's wording of the outcome at level ``alpha`` (Table 4's last column)."""
        if not self.p < alpha:  # NaN (too few ratings) is no evidence either
            return "No significance"
        return f"{low if self.alternative == 'less' else high} significantly better"


def ttest_from_summary(
    mean: float,
    sd: float,
    n: int,
    mu: float = 4.0,
    alternative: Literal["less", "greater"] = "less",
) -> TTest:
    """The one-sided one-sample t-test from summary statistics (mean, sd, count).

    ``t = (mean - mu) / (sd / sqrt(n))`` with ``n - 1`` degrees of freedom. A
    textbook test passes the sample sd; to reproduce a published table pass
    the sd it printed (the thesis's Table 4 printed population sds, divisor n).
    """
    if alternative not in ("less", "greater"):
        raise ValueError(f"alternative must be 'less' or 'greater', got {alternative!r}")
    if int(n) != n or n < 2:
        raise ValueError(f"n must be an integer of at least 2, got {n!r}")
    if not (np.isfinite(sd) and sd > 0):
        raise ValueError(f"sd must be a positive number, got {sd!r}")
    if not np.isfinite(mean):
        raise ValueError(f"mean must be a finite number, got {mean!r}")
    t = (mean - mu) / (sd / np.sqrt(n))
    tail = stats.t.cdf if alternative == "less" else stats.t.sf
    return TTest(
        float(mean), float(sd), int(n), float(mu), float(t), float(tail(t, n - 1)), alternative
    )


LIKERT = range(1, 8)
"""The answers of the survey's 7-point scale: 1 = the first clip is a lot better, 7 = the second."""


@dataclass(frozen=True)
class SurveyAnswer:
    """One participant's rating of one pair of clips, as given.

    Attributes:
        participant: who answered.
        character, expression: what the pair showed.
        answer: 1..7 on the scale of :data:`LIKERT`, or ``None`` when left blank.
        rnn_first: whether the RNN's clip was the first of the pair.
    """

    participant: str
    character: str
    expression: str
    answer: int | None
    rnn_first: bool

    @property
    def rating(self) -> int | None:
        """The answer turned so that 7 means "the RNN is a lot better" (``None`` when blank)."""
        if self.answer is None:
            return None
        return 8 - self.answer if self.rnn_first else self.answer


@dataclass(frozen=True)
class SurveyResult:
    """Section 6.2's analysis of a survey: t-tests against the neutral rating.

    Attributes:
        by_expression, by_character: one :class:`TTest` per expression and per character.
        total: the test over every rating.
        blank: the ``(participant, character, expression)`` of each unanswered pair;
            these are left out of the tests and counted here, as the thesis did
            with its one blank answer.
    """

    by_expression: dict[str, TTest]
    by_character: dict[str, TTest]
    total: TTest
    blank: tuple[tuple[str, str, str], ...]

    def rows(self) -> dict[str, TTest]:
        """Every test in Table 4's layout: the expressions, the characters, then ``"total"``."""
        return {**self.by_expression, **self.by_character, "total": self.total}


def _ttest(ratings: Sequence[int], mu: float, alternative: Literal["less", "greater"]) -> TTest:
    """The test of one group; a unanimous group or a single rating gets a limit, not an error."""
    x = np.asarray(ratings, dtype=np.float64)
    if len(x) < 2:
        return TTest(
            float(x.mean()), float("nan"), len(x), mu, float("nan"), float("nan"), alternative
        )
    sd = x.std(ddof=1)
    if sd > 0:
        return ttest_from_summary(x.mean(), sd, len(x), mu, alternative)
    shift = x[0] - mu  # every rating the same: certain if it is off mu, no evidence if it is mu
    t = 0.0 if shift == 0 else float(np.copysign(np.inf, shift))
    toward = (t < 0) if alternative == "less" else (t > 0)
    p = 0.5 if t == 0 else (0.0 if toward else 1.0)
    return TTest(float(x[0]), 0.0, len(x), mu, t, p, alternative)


def survey(
    answers: Iterable[SurveyAnswer],
    mu: float = 4.0,
    alternative: Literal["less", "greater"] = "less",
) -> SurveyResult:
    """Analyse raw Likert answers the way section 6.2 does.

    Each answer is turned so that 7 favours the RNN (:attr:`SurveyAnswer.rating`);
    blanks are set aside (and listed in :attr:`SurveyResult.blank`); each
    expression, each character and all ratings together are tested against
    ``mu`` with a one-sided t-test (``alternative="less"``: is the RBFN better?).
    Expressions come in the order of :data:`~retarget_lib.markers.EXPRESSIONS`
    (others after them), characters in the order they first occur. A group
    whose ratings are all the same, or that has one rating, gets the limiting
    test that :class:`TTest` describes rather than an error.
    """
    groups: dict[str, dict[str, list[int]]] = {"expression": {}, "character": {}}
    every: list[int] = []
    blank: list[tuple[str, str, str]] = []
    seen: set[tuple[str, str, str]] = set()
    for a in answers:
        pair = (a.participant, a.character, a.expression)
        if pair in seen:
            raise ValueError(f"survey: {a.participant!r} rated {a.character}/{a.expression} twice")
        seen.add(pair)
        if a.answer is not None and a.answer not in LIKERT:
            raise ValueError(
                f"survey: {a.participant!r} answered {a.answer!r} for {a.character}/{a.expression}; "
                "answers are integers 1 to 7 or blank"
            )
        if a.rating is None:
            blank.append(pair)
            continue
        groups["expression"].setdefault(a.expression, []).append(a.rating)
        groups["character"].setdefault(a.character, []).append(a.rating)
        every.append(a.rating)
    if not every:
        raise ValueError("survey: no answered pair to analyse")
    if alternative not in ("less", "greater"):
        raise ValueError(f"alternative must be 'less' or 'greater', got {alternative!r}")
    rank = {e: i for i, e in enumerate(EXPRESSIONS)}
    by_expression = sorted(groups["expression"].items(), key=lambda kv: rank.get(kv[0], len(rank)))
    return SurveyResult(
        {name: _ttest(r, mu, alternative) for name, r in by_expression},
        {name: _ttest(r, mu, alternative) for name, r in groups["character"].items()},
        _ttest(every, mu, alternative),
        tuple(blank),
    )


def ttest_power(shift: float, sd: float, n: int, alpha: float = 0.05) -> float:
    """The chance that the one-sided one-sample t-test at ``alpha`` detects a true shift.

    ``shift`` is how far the true mean rating lies from the tested value, in the
    direction the test looks (its size is what matters), ``sd`` the ratings'
    standard deviation and ``n`` their count. Uses the noncentral t distribution.
    """
    if int(n) != n or n < 2:
        raise ValueError(f"n must be an integer of at least 2, got {n!r}")
    if not (np.isfinite(sd) and sd > 0) or not 0 < alpha < 1:
        raise ValueError(f"need sd > 0 and 0 < alpha < 1, got sd={sd!r}, alpha={alpha!r}")
    df = n - 1
    critical = stats.t.ppf(1 - alpha, df)
    return float(stats.nct.sf(critical, df, abs(shift) / (sd / np.sqrt(n))))
