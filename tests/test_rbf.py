"""The RBFN of section 5.2: the formulas, interpolation, duplicates, selections, bad input."""

from __future__ import annotations

import re

import numpy as np
import pytest

from retarget_lib import rbf
from retarget_lib.rbf import RBFN


def _frames(n: int, seed: int = 0) -> np.ndarray:
    """Face-like frames in mm: a fixed layout plus a few mm of motion per frame."""
    rng = np.random.default_rng(seed)
    layout = rng.normal(0.0, 40.0, size=(53, 3))
    return layout + rng.normal(0.0, 3.0, size=(n, 53, 3))


def _targets(n: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 1.0, size=(n, 14))


def _direct(kernel: str, centres: np.ndarray, targets: np.ndarray, query: np.ndarray) -> np.ndarray:
    """The formulas of section 5.2 evaluated literally, pair by pair."""
    c = centres.reshape(len(centres), -1)
    q = query.reshape(len(query), -1)
    n = len(c)
    s = np.array([min(np.linalg.norm(c[j] - c[i]) for i in range(n) if i != j) for j in range(n)])

    def phi(x: np.ndarray, j: int) -> float:
        r = float(np.linalg.norm(x - c[j]))
        if kernel == "hardy":
            return np.sqrt(r**2 + s[j] ** 2)
        if kernel == "gaussian":
            return np.exp(-(r**2) / s[j] ** 2)
        if kernel == "inverse_multiquadric":
            return 1.0 / np.sqrt(r**2 + s[j] ** 2)
        return 0.0 if r == 0 else r**2 * np.log(r)

    h = np.array([[phi(c[i], j) for j in range(n)] for i in range(n)])
    w = np.linalg.solve(h, targets)
    return np.array([[phi(x, j) for j in range(n)] for x in q]) @ w


@pytest.mark.parametrize("kernel", rbf.KERNELS)
def test_matches_a_direct_evaluation_of_the_formulas(kernel):
    centres, targets, query = _frames(40), _targets(40), _frames(25, seed=5)
    net = RBFN(kernel, clip=False).fit(centres, targets)
    expected = _direct(kernel, centres, targets, query)
    assert np.abs(net.predict(query) - expected).max() <= 1e-9 * max(1.0, np.abs(expected).max())


@pytest.mark.parametrize("kernel", rbf.KERNELS)
def test_interpolates_its_centres(kernel):
    centres, targets = _frames(60), _targets(60)
    net = RBFN(kernel, clip=False).fit(centres, targets)
    assert np.abs(net.predict(centres) - targets).max() < 1e-9


def test_widths_are_distances_to_the_nearest_other_centre():
    centres = _frames(30)
    net = RBFN().fit(centres, _targets(30))
    flat = centres.reshape(30, -1)
    d = np.linalg.norm(flat[:, None] - flat[None], axis=2) + np.diag(np.full(30, np.inf))
    np.testing.assert_allclose(net.widths, d.min(axis=1), rtol=1e-12)
    scaled = RBFN(scale=2.5).fit(centres, _targets(30))
    np.testing.assert_allclose(scaled.widths, 2.5 * d.min(axis=1), rtol=1e-12)


def test_flattened_frames_and_other_feature_sizes_are_accepted():
    centres, targets, query = _frames(20), _targets(20), _frames(7, seed=3)
    a = RBFN().fit(centres, targets).predict(query)
    b = RBFN().fit(centres.reshape(20, -1), targets).predict(query.reshape(7, -1))
    np.testing.assert_array_equal(a, b)
    pca_like = np.random.default_rng(2).normal(size=(20, 16))
    net = RBFN().fit(pca_like, targets)
    assert net.predict(pca_like[:3]).shape == (3, 14)
    with pytest.raises(ValueError, match="fitted on 16"):
        net.predict(query)


def test_clipping_keeps_weights_in_range_and_can_be_turned_off():
    centres, targets = _frames(30), _targets(30)
    mean = centres.mean(axis=0)
    query = np.concatenate([mean + k * (centres - mean) for k in (-3, 0.5, 2)])
    raw = RBFN(clip=False).fit(centres, targets).predict(query)
    clipped = RBFN().fit(centres, targets).predict(query)
    # extrapolation leaves the range on both sides; interpolation stays inside
    assert (raw < 0).any() and (raw > 1).any() and ((raw > 0) & (raw < 1)).mean() > 0.5
    np.testing.assert_array_equal(clipped, np.clip(raw, 0, 1))


def test_ridge_trades_interpolation_for_smoothness():
    centres, targets = _frames(30), _targets(30)
    exact = RBFN(clip=False).fit(centres, targets).predict(centres)
    smooth = RBFN(clip=False, ridge=50.0).fit(centres, targets).predict(centres)
    assert np.abs(smooth - targets).mean() > np.abs(exact - targets).mean() + 1e-3
    assert np.isfinite(smooth).all()


def test_duplicate_frames_are_named_or_merged_never_nan():
    centres, targets = _frames(10), _targets(10)
    centres[7] = centres[2]
    with pytest.raises(ValueError, match=r"rows 2, 7.*singular"):
        RBFN().fit(centres, targets)
    with pytest.warns(UserWarning, match="merged 1 repeated"):
        net = RBFN(on_duplicate="merge").fit(centres, targets)
    assert len(net.coef) == 9
    out = net.predict(centres)
    assert np.isfinite(out).all()
    with pytest.warns(UserWarning):
        raw = RBFN(clip=False, on_duplicate="merge").fit(centres, targets)
    np.testing.assert_allclose(
        raw.predict(centres[[2]])[0], (targets[2] + targets[7]) / 2, atol=1e-9
    )


def test_bad_input_gets_clear_errors():
    centres, targets = _frames(10), _targets(10)
    with pytest.raises(ValueError, match="kernel must be one of"):
        RBFN("cubic")
    with pytest.raises(ValueError, match="scale"):
        RBFN(scale=0)
    with pytest.raises(ValueError, match="ridge"):
        RBFN(ridge=-1)
    with pytest.raises(ValueError, match="on_duplicate"):
        RBFN(on_duplicate="ignore")
    with pytest.raises(ValueError, match=r"weights must be \(10, 14\)"):
        RBFN().fit(centres, targets[:9])
    holes = centres.copy()
    holes[4, 3, 1] = np.nan
    with pytest.raises(ValueError, match="row 4"):
        RBFN().fit(holes, targets)
    with pytest.raises(ValueError, match="at least 2 distinct"):
        RBFN().fit(centres[:1], targets[:1])
    with pytest.raises(ValueError, match=r"\(N, 53, 3\)"):
        RBFN().fit(np.zeros((10, 52, 3)), targets)
    with pytest.raises(RuntimeError, match="call fit"):
        RBFN().predict(centres)
    nan_targets = targets.copy()
    nan_targets[0, 0] = np.inf
    with pytest.raises(ValueError, match="weights has missing"):
        RBFN().fit(centres, nan_targets)


def test_a_singular_kernel_matrix_is_reported_not_returned_as_nan():
    # The thin-plate kernel r^2 log r is 0 at r = 0 and at r = 1: for the corners
    # of a unit equilateral triangle every entry of H is 0.
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    with pytest.raises(ValueError, match="singular for kernel 'thin_plate'"):
        RBFN("thin_plate").fit(triangle, np.eye(3))
    assert np.isfinite(RBFN("thin_plate", ridge=1e-3).fit(triangle, np.eye(3)).coef).all()


def test_minmax_selections_match_brute_force():
    frames = _frames(200, seed=4)
    chosen = rbf.minmax_markers(frames)
    r = np.linalg.norm(frames, axis=2)
    expected = {int(i) for m in range(53) for i in (r[:, m].argmin(), r[:, m].argmax())}
    assert set(chosen.tolist()) == expected and len(chosen) <= 106
    assert np.all(np.diff(chosen) > 0)
    coords = rbf.minmax_coordinates(frames)
    flat = frames.reshape(200, -1)
    expected = {int(i) for k in range(159) for i in (flat[:, k].argmin(), flat[:, k].argmax())}
    assert set(coords.tolist()) == expected and len(coords) <= 318


def test_repr_names_the_settings():
    assert "kernel='gaussian'" in repr(RBFN("gaussian", ridge=0.5))


def test_the_ridge_is_added_once_to_the_kernel_matrix():
    rng = np.random.default_rng(50)
    x, t = rng.normal(size=(30, 6)), rng.random((30, 2))
    d2 = ((x[:, None] - x[None]) ** 2).sum(axis=2)
    nearest = np.where(np.eye(30, dtype=bool), np.inf, d2).min(axis=1)
    h = np.sqrt(d2 + nearest[None, :])  # the Hardy kernel with each centre's width
    net = RBFN(ridge=0.5).fit(x, t)
    np.testing.assert_allclose(net.coef, np.linalg.solve(h + 0.5 * np.eye(30), t), rtol=1e-9)


def test_each_kernel_of_a_squared_distance_and_a_squared_width():
    r2, s2 = np.array([3.0, 0.0]), np.array([1.0, 1.0])
    expected = {
        "hardy": [2.0, 1.0],
        "gaussian": [np.exp(-3.0), 1.0],
        "inverse_multiquadric": [0.5, 1.0],
        "thin_plate": [0.5 * 3.0 * np.log(3.0), 0.0],  # r² log r, 0 at r = 0
    }
    for kernel, values in expected.items():
        np.testing.assert_allclose(rbf._KERNEL_FUNCTIONS[kernel](r2.copy(), s2), values)


def test_one_dimensional_targets_two_frames_and_many_queries():
    x = np.array([[0.0], [1.0]])
    net = RBFN(clip=False).fit(x, np.array([0.25, 0.75]))  # (N,) targets: one output
    np.testing.assert_allclose(net.predict(x), [[0.25], [0.75]], atol=1e-12)
    query = np.linspace(-1.0, 2.0, 2 * rbf._CHUNK + 60)[:, None]  # more than two chunks
    whole = net.predict(query)
    np.testing.assert_allclose(whole[-60:], net.predict(query[-60:]), rtol=1e-12)
    assert np.isfinite(whole).all()


def test_more_messages_name_what_is_wrong():
    with pytest.raises(
        ValueError,
        match=r"^frames must be \(N, 53, 3\) face markers or \(N, D\) features, got shape \(4,\)$",
    ):
        rbf.as_features(np.zeros(4))
    holes = np.zeros((3, 6))
    holes[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"in 1 rows \(first: row 1\); clean the frames first$"):
        rbf.as_features(holes)
    bad = np.zeros((3, 14))
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match=r"^RBFN.fit: weights has missing or infinite values$"):
        RBFN().fit(_frames(3), bad)
    with pytest.raises(
        RuntimeError, match=r"^RBFN: call fit\(frames, weights\) before predicting$"
    ):
        RBFN().predict(_frames(2))
    with pytest.raises(ValueError, match=r"^frames must be \(N, 53, 3\), got \(4, 53, 2\)$"):
        rbf.minmax_markers(np.zeros((4, 53, 2)))
    with (
        np.errstate(all="ignore"),  # the squared distance overflows, on purpose
        pytest.raises(ValueError, match=r"non-finite weights for kernel 'hardy'; try ridge > 0$"),
    ):
        RBFN().fit(np.array([[0.0], [1e200]]), np.array([[0.0], [1.0]]))


def _repeated(groups: int) -> np.ndarray:
    frames = _frames(2 * groups + 2)
    frames[groups : 2 * groups] = frames[:groups]
    return frames


def test_repeated_frames_are_listed_up_to_five_groups(points_at_caller):
    targets = _targets(14)
    with pytest.raises(ValueError) as five:
        RBFN().fit(_repeated(5)[:12], targets[:12])
    assert re.fullmatch(
        r"RBFN.fit: 5 training frames occur more than once \(rows (\d, \d; ){4}\d, \d\); "
        r"identical centres make H singular. Remove them or pass on_duplicate='merge'",
        str(five.value),
    )
    with pytest.raises(ValueError, match=r"\(rows (\d+, \d+; ){4}\d+, \d+ ...\); identical"):
        RBFN().fit(_repeated(6), targets)
    with pytest.warns(UserWarning) as caught:
        net = RBFN(on_duplicate="merge").fit(_repeated(6), targets)
    points_at_caller(caught[0], __file__)
    assert str(caught[0].message) == (
        "RBFN.fit: merged 6 repeated training frames into 6 centres (targets averaged)"
    )
    assert len(net.centres) == 8
