"""Blendshape weights as classes: the thesis's one-stage and two-stage predictions (section 5.3.1).

The RNN classifies instead of regressing: a weight ``w`` in [0, 1] becomes the
integer ``v = round(100 w)`` in 0..100. Scheme ``"basic"`` predicts ``v``
directly (101 classes). The two-stage schemes first predict a *dozen* ``d``
(11 classes; the thesis's word for a group of about ten values) and then the
*unit* ``u``, the position of ``v`` inside its dozen:

============  ====================  ============================================
scheme        dozen of ``v``        values in dozen ``d``
============  ====================  ============================================
``ceil``      ``ceil(v / 10)``      0 alone for d = 0; else ``10d - 9 .. 10d``
``floor``     ``floor(v / 10)``     ``10d .. 10d + 9``; 100 alone for d = 10
``round``     ``floor(v/10 + 1/2)`` ``10d - 5 .. 10d + 4``; 0..4 for d = 0 (5
                                    values) and 95..100 for d = 10 (6 values)
============  ====================  ============================================

``u = v - (lowest value of the dozen)``, so ``v = lowest + u`` is an exact
bijection between 0..100 and the pairs ``(d, u)``. A dozen that holds a single
value needs no second stage (its ``u`` is always 0).

The thesis's Algorithm 1 writes the join as "first prediction - (second
prediction - 9)" after multiplying the dozen by ten: for ``ceil`` that is
``10d - 9 + u'`` with ``u' = 9 - u`` counted from the top of the dozen. Both
readings are the same bijection up to the order of the unit labels, which a
classifier cannot tell apart; the library counts units from the bottom of the
dozen because that reading also works for ``floor`` and ``round``.
"""

from __future__ import annotations

from functools import cache

import numpy as np

SCHEMES: tuple[str, ...] = ("basic", "ceil", "floor", "round")
"""The ways of splitting a prediction that section 5.3.1 compares."""

WEIGHT_STEPS = 100
"""Weights are predicted as integers 0..100 (hundredths)."""


def _check_scheme(scheme: str) -> None:
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")


def to_integers(weights: np.ndarray) -> np.ndarray:
    """Weights in [0, 1] as integers 0..100, rounding halves up (values outside are clipped)."""
    w = np.asarray(weights, dtype=np.float64)
    if not np.isfinite(w).all():
        raise ValueError("weights must be finite to be turned into classes")
    return np.floor(np.clip(w, 0.0, 1.0) * WEIGHT_STEPS + 0.5).astype(np.int64)


def _dozen_of(v: np.ndarray, scheme: str) -> np.ndarray:
    if scheme == "basic":  # one class per value
        return v
    if scheme == "ceil":
        return -((-v) // 10)
    if scheme == "floor":
        return v // 10
    return (v + 5) // 10  # round, halves up


@cache
def dozens(scheme: str) -> tuple[tuple[int, ...], ...]:
    """The integer values of each first-stage class, in order (one class each for ``basic``)."""
    _check_scheme(scheme)
    values = np.arange(WEIGHT_STEPS + 1)
    d = _dozen_of(values, scheme)
    return tuple(tuple(int(v) for v in values[d == k]) for k in range(d.max() + 1))


def n_first(scheme: str) -> int:
    """Number of first-stage classes: 101 for ``basic``, 11 for the others."""
    return len(dozens(scheme))


def n_second(scheme: str) -> tuple[int, ...]:
    """Number of second-stage classes for each first-stage class (1: no second stage needed)."""
    return tuple(len(v) for v in dozens(scheme))


def _lowest(scheme: str) -> np.ndarray:
    return np.array([v[0] for v in dozens(scheme)])


def split_weights(weights: np.ndarray, scheme: str) -> tuple[np.ndarray, np.ndarray]:
    """Weights (any shape) to ``(first, second)`` integer classes of the same shape.

    ``first`` is the value itself for ``basic`` and the dozen otherwise;
    ``second`` is the unit inside the dozen (always 0 for ``basic`` and for
    single-value dozens).
    """
    _check_scheme(scheme)
    v = to_integers(weights)
    d = _dozen_of(v, scheme)
    return d, v - _lowest(scheme)[d]


def join_weights(first: np.ndarray, second: np.ndarray, scheme: str) -> np.ndarray:
    """The inverse of :func:`split_weights`: classes back to weights in [0, 1]."""
    _check_scheme(scheme)
    f = np.asarray(first, dtype=np.int64)
    s = np.asarray(second, dtype=np.int64)
    sizes = np.array(n_second(scheme))
    if f.shape != s.shape:
        raise ValueError(f"first and second must have the same shape, got {f.shape} and {s.shape}")
    if f.size and (f.min() < 0 or f.max() >= len(sizes)):
        raise ValueError(f"first classes must lie in 0..{len(sizes) - 1} for scheme {scheme!r}")
    if s.size and (s.min() < 0 or (s >= sizes[f]).any()):
        raise ValueError(f"a second class lies outside its dozen for scheme {scheme!r}")
    return (_lowest(scheme)[f] + s) / WEIGHT_STEPS
