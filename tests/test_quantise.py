"""The RNN's weight classes (section 5.3.1): the schemes' dozens, the split and the join."""

from __future__ import annotations

import numpy as np
import pytest

from retarget_lib.rnn import quantise


@pytest.mark.parametrize("scheme", quantise.SCHEMES)
def test_split_and_join_are_an_exact_bijection_on_hundredths(scheme):
    v = np.arange(101)
    first, second = quantise.split_weights(v / 100, scheme)
    np.testing.assert_array_equal(np.rint(100 * quantise.join_weights(first, second, scheme)), v)
    pairs = set(zip(first.tolist(), second.tolist(), strict=True))
    assert len(pairs) == 101
    sizes = quantise.n_second(scheme)
    assert all(0 <= s < sizes[f] for f, s in pairs)


def test_dozen_sizes_follow_section_5_3_1():
    assert quantise.n_first("basic") == 101 and set(quantise.n_second("basic")) == {1}
    assert quantise.n_second("ceil") == (1,) + (10,) * 10
    assert quantise.n_second("floor") == (10,) * 10 + (1,)
    assert quantise.n_second("round") == (5,) + (10,) * 9 + (6,)
    assert quantise.dozens("ceil")[1] == tuple(range(1, 11))
    assert quantise.dozens("round")[10] == tuple(range(95, 101))


def test_weights_round_half_up_and_are_clipped():
    np.testing.assert_array_equal(quantise.to_integers([0.005, 0.015, -0.2, 1.3]), [1, 2, 0, 100])
    first, _ = quantise.split_weights(np.array([0.05, 0.15]), "round")
    np.testing.assert_array_equal(first, [1, 2])  # halves up
    with pytest.raises(ValueError, match="scheme must be"):
        quantise.split_weights(np.zeros(3), "nearest")
    with pytest.raises(ValueError, match="outside its dozen"):
        quantise.join_weights(np.array([0]), np.array([3]), "ceil")
    with pytest.raises(ValueError, match="finite"):
        quantise.to_integers([np.nan])


def test_the_dozens_of_each_scheme_and_their_lowest_values():
    assert quantise.dozens("basic") == tuple((v,) for v in range(101))
    assert quantise.dozens("ceil")[0] == (0,) and quantise.dozens("ceil")[10] == tuple(
        range(91, 101)
    )
    assert quantise.dozens("floor")[0] == tuple(range(10)) and quantise.dozens("floor")[10] == (
        100,
    )
    assert quantise.dozens("round")[0] == tuple(range(5)) and quantise.dozens("round")[1] == tuple(
        range(5, 15)
    )
    first, second = quantise.split_weights(np.array([[0.0, 0.09], [0.1, 1.0]]), "floor")
    assert first.tolist() == [[0, 0], [1, 10]] and second.tolist() == [[0, 9], [0, 0]]
    first, second = quantise.split_weights(np.array([0.0, 0.01, 0.1, 0.11, 1.0]), "ceil")
    assert first.tolist() == [0, 1, 1, 2, 10] and second.tolist() == [0, 0, 9, 0, 9]
    with pytest.raises(
        ValueError, match=r"^scheme must be one of \('basic', 'ceil', 'floor', 'round'\), got 'x'$"
    ):
        quantise.dozens("x")


def test_join_refuses_classes_that_name_no_weight():
    np.testing.assert_array_equal(
        quantise.join_weights([[1, 10]], [[9, 0]], "floor"), [[0.19, 1.0]]
    )
    assert quantise.join_weights(np.zeros(0, int), np.zeros(0, int), "round").shape == (0,)
    with pytest.raises(
        ValueError, match=r"^first and second must have the same shape, got \(2,\) and \(1,\)$"
    ):
        quantise.join_weights([1, 2], [0], "ceil")
    for first in ([-1], [11]):
        with pytest.raises(
            ValueError, match=r"^first classes must lie in 0..10 for scheme 'ceil'$"
        ):
            quantise.join_weights(first, [0], "ceil")
    with pytest.raises(
        ValueError, match=r"^a second class lies outside its dozen for scheme 'round'$"
    ):
        quantise.join_weights([0], [-1], "round")
    with pytest.raises(
        ValueError, match=r"^a second class lies outside its dozen for scheme 'round'$"
    ):
        quantise.join_weights([0], [5], "round")  # the first dozen of round holds 0..4
    assert quantise.join_weights([0], [4], "round").tolist() == [0.04]
    with pytest.raises(ValueError, match=r"^weights must be finite to be turned into classes$"):
        quantise.to_integers([0.5, np.inf])


def test_classes_given_as_floats_are_read_as_integers():
    # a classifier's outputs may arrive as floats (an argmax kept in a float array)
    np.testing.assert_allclose(
        quantise.join_weights(np.array([1.0]), np.array([2.0]), "floor"), [0.12]
    )
