"""The marker-space rig, the blendshape solve (section 5.1) and the smoothness measures."""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from retarget_lib import evaluate
from retarget_lib.iemocap import Mocap
from retarget_lib.markers import BLENDSHAPES
from retarget_lib.rig import Rig, RigFileError, read_rig, write_rig
from retarget_lib.solve import _hill_climb, _reference, fit_cost, solve


def _rig(seed: int = 0, correlated: bool = True) -> Rig:
    rng = np.random.default_rng(seed)
    neutral = rng.normal(0.0, 40.0, size=(53, 3))
    deltas = rng.normal(0.0, 3.0, size=(14, 53, 3)) * (rng.random((14, 53, 1)) < 0.3)
    if correlated:  # overlapping shapes, like smile and mouth_smile
        deltas[12] = 0.8 * deltas[2] + 0.3 * deltas[12]
        deltas[3] = 0.6 * deltas[10] + 0.6 * deltas[11] + 0.2 * deltas[3]
    return Rig(neutral, deltas)


def _frames(rig: Rig, n: int, seed: int = 1, noise: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = rng.uniform(-0.4, 1.4, size=(n, 14)) * (rng.random((n, 14)) < 0.5)
    return rig.reconstruct(np.clip(w, -0.3, 1.3)) + rng.normal(0.0, noise, size=(n, 53, 3))


def _bvls(rig: Rig, frame: np.ndarray) -> np.ndarray:
    b = (frame - rig.neutral).reshape(-1)
    known = ~np.isnan(b)
    return lsq_linear(rig.basis[known], b[known], bounds=(0.0, 1.0), method="bvls").x


def test_reconstruct_is_neutral_plus_weighted_deltas():
    rig = _rig()
    w = np.random.default_rng(2).random((5, 14))
    expected = rig.neutral + np.einsum("tk,kmc->tmc", w, rig.deltas)
    np.testing.assert_allclose(rig.reconstruct(w), expected)
    np.testing.assert_allclose(rig.reconstruct(w[0]), expected[0])
    np.testing.assert_array_equal(rig.reconstruct(np.zeros(14)), rig.neutral)
    with pytest.raises(ValueError, match="weights must be"):
        rig.reconstruct(np.zeros((5, 13)))


def test_rig_validates_shapes():
    with pytest.raises(ValueError, match="neutral must have shape"):
        Rig(np.zeros((55, 3)), np.zeros((14, 53, 3)))
    with pytest.raises(ValueError, match="deltas must have shape"):
        Rig(np.zeros((53, 3)), np.zeros((13, 53, 3)))
    with pytest.raises(ValueError, match="finite"):
        Rig(np.full((53, 3), np.nan), np.zeros((14, 53, 3)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_matches_bvls_to_1e9(seed):
    rig = _rig(seed)
    frames = _frames(rig, 300, seed + 10)
    w = solve(frames, rig, "exact")
    ref = np.array([_bvls(rig, f) for f in frames])
    ours, theirs = fit_cost(frames, rig, w), fit_cost(frames, rig, ref)
    assert np.all(ours <= theirs * (1 + 1e-9) + 1e-12)
    assert w.min() >= 0.0 and w.max() <= 1.0


def test_exact_recovers_weights_of_noise_free_frames():
    rig = _rig(3)
    w = np.random.default_rng(4).random((200, 14)) * (
        np.random.default_rng(5).random((200, 14)) < 0.5
    )
    np.testing.assert_allclose(solve(rig.reconstruct(w), rig), w, atol=1e-8)


def test_short_sequences_with_every_weight_inside_the_box_are_recovered():
    # Fewer frames than the warm start needs: the first sets come from the
    # clipped unconstrained solution, all weights free.
    rig = _rig(15, correlated=False)
    w = np.random.default_rng(16).uniform(0.05, 0.95, size=(30, 14))
    np.testing.assert_allclose(solve(rig.reconstruct(w), rig), w, atol=1e-8)


def test_long_sequences_use_the_warm_start_and_stay_exact():
    rig = _rig(6)
    t = np.arange(3000) / 120.0
    w = np.clip(0.5 + 0.7 * np.sin(np.outer(t, np.linspace(0.5, 3.0, 14))), 0, 1)
    frames = rig.reconstruct(w) + np.random.default_rng(7).normal(0.0, 0.5, size=(3000, 53, 3))
    ours = solve(frames, rig)
    idx = np.arange(0, 3000, 37)
    ref = np.array([_bvls(rig, frames[i]) for i in idx])
    assert np.all(
        fit_cost(frames[idx], rig, ours[idx])
        <= fit_cost(frames[idx], rig, ref) * (1 + 1e-9) + 1e-12
    )


def test_monotone_fallback_reaches_the_optimum_from_any_feasible_start():
    # The few frames on which the primal-dual rounds cycle finish with the
    # monotone active-set method; it must get there from wherever they stopped.
    from retarget_lib import solve as solve_module

    rig = _rig(12)
    frames = _frames(rig, 200, 13)
    ((rows, gram, c, _),) = solve_module._normal_equations(*solve_module._check(frames, rig), rig)
    start = np.random.default_rng(14).random(c.shape)
    w, left = solve_module._primal_active_set(
        gram, c, start, 1e-9, 200, solve_module._Inverses(gram)
    )
    assert not left.any()
    ref = np.array([_bvls(rig, f) for f in frames[rows]])
    assert np.all(
        fit_cost(frames[rows], rig, w) <= fit_cost(frames[rows], rig, ref) * (1 + 1e-9) + 1e-12
    )


def test_missing_coordinates_are_left_out_of_that_frame():
    rig = _rig(8)
    frames = _frames(rig, 40, 9)
    frames[::3, 5, :] = np.nan
    frames[1::4, 20, 1] = np.nan
    w = solve(frames, rig)
    for i in range(40):
        ref = _bvls(rig, frames[i])
        assert (
            fit_cost(frames[i : i + 1], rig, w[i : i + 1])[0]
            <= fit_cost(frames[i : i + 1], rig, ref[None])[0] * (1 + 1e-9) + 1e-12
        )
    assert np.isfinite(w).all()


def test_unidentifiable_weight_still_gives_a_finite_optimum():
    rig = _rig(10)
    deltas = np.zeros_like(rig.deltas)
    deltas[9, 22] = [0.0, 0.0, -10.0]  # left_eye_closed moves only LLID (marker 22)
    deltas[:9] = rig.deltas[:9]
    rig = Rig(rig.neutral, deltas)
    frames = _frames(rig, 10, 11)
    frames[:, 22] = np.nan  # LLID lost: left_eye_closed cannot be seen
    w = solve(frames, rig)
    assert np.isfinite(w).all() and w.min() >= 0 and w.max() <= 1


def test_hill_climb_is_close_to_but_never_better_than_exact():
    rig = _rig(12)
    frames = _frames(rig, 200, 13)
    exact = fit_cost(frames, rig, solve(frames, rig, "exact"))
    climb = fit_cost(frames, rig, solve(frames, rig, "hill_climb"))
    assert np.all(climb >= exact * (1 - 1e-12))
    assert np.median(climb / exact) < 1.05
    coarse = fit_cost(frames, rig, solve(frames, rig, "hill_climb", start=0.5, stop=0.25))
    assert coarse.mean() > climb.mean()  # a coarser climb stops further away


def _objective(rig: Rig, frames: np.ndarray, w: np.ndarray, ridge: float) -> np.ndarray:
    return fit_cost(frames, rig, w) + ridge * (w**2).sum(axis=1)


def _ridge_bvls(rig: Rig, frame: np.ndarray, ridge: float) -> np.ndarray:
    k = len(rig.names)
    a = np.vstack([rig.basis, np.sqrt(ridge) * np.eye(k)])
    b = np.concatenate([(frame - rig.neutral).reshape(-1), np.zeros(k)])
    return lsq_linear(a, b, bounds=(0.0, 1.0), method="bvls").x


@pytest.mark.parametrize("ridge", [0.0, 2.0])
def test_a_rig_of_many_shapes_is_solved_to_the_optimum(ridge):
    rng = np.random.default_rng(30)
    names = tuple(f"shape{i}" for i in range(40))  # past the cached path's 16
    deltas = rng.normal(0.0, 3.0, size=(40, 53, 3)) * (rng.random((40, 53, 1)) < 0.3)
    deltas[39] = 0.7 * deltas[0] + 0.3 * deltas[1]  # nearly one another, as ARKit's pairs are
    rig = Rig(rng.normal(0.0, 40.0, size=(53, 3)), deltas, names)
    w = rng.uniform(-0.4, 1.4, size=(300, 40)) * (rng.random((300, 40)) < 0.3)
    frames = rig.reconstruct(w) + rng.normal(0.0, 1.0, size=(300, 53, 3))
    got = solve(frames, rig, ridge=ridge)
    best = np.array([_ridge_bvls(rig, f, ridge) for f in frames])
    assert got.shape == (300, 40) and got.min() >= 0 and got.max() <= 1
    mine, theirs = _objective(rig, frames, got, ridge), _objective(rig, frames, best, ridge)
    np.testing.assert_allclose(mine, theirs, rtol=1e-9)


def test_a_many_shape_rig_with_a_repeated_shape_falls_back_to_bvls():
    rng = np.random.default_rng(31)
    deltas = rng.normal(0.0, 3.0, size=(20, 53, 3))
    deltas[19] = deltas[18]  # a singular free block once both are free
    rig = Rig(rng.normal(size=(53, 3)), deltas, tuple(f"s{i}" for i in range(20)))
    frames = rig.reconstruct(np.full((5, 20), 0.4))
    got = solve(frames, rig)
    np.testing.assert_allclose(fit_cost(frames, rig, got), 0.0, atol=1e-9)


def test_a_ridge_matches_bvls_on_the_augmented_problem_and_shrinks_the_weights():
    rig = _rig(32)
    frames = _frames(rig, 120, 33, noise=3.0)
    plain, damped = solve(frames, rig), solve(frames, rig, ridge=50.0)
    best = np.array([_ridge_bvls(rig, f, 50.0) for f in frames])
    np.testing.assert_allclose(
        _objective(rig, frames, damped, 50.0), _objective(rig, frames, best, 50.0), rtol=1e-9
    )
    assert (damped**2).sum() < (plain**2).sum()
    # the fallback for rows the rounds do not settle solves the same augmented problem
    every = np.ones(159, dtype=bool)
    np.testing.assert_allclose(_reference(frames[0], rig, every, 50.0), best[0], atol=1e-9)
    with pytest.raises(ValueError, match="ridge must be"):
        solve(frames, rig, ridge=-1.0)


def test_a_rig_file_round_trips_and_bad_files_are_named(tmp_path):
    rig = _rig(34)
    path = write_rig(tmp_path / "rig.npz", rig, {"capture": "take.c3d"})
    back, about = read_rig(path)
    np.testing.assert_array_equal(back.neutral, rig.neutral)
    np.testing.assert_array_equal(back.deltas, rig.deltas)
    assert back.names == rig.names and about == {"capture": "take.c3d"}
    with pytest.raises(RigFileError, match=r"nothing\.npz: no such file"):
        read_rig(tmp_path / "nothing.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(RigFileError, match=r"text\.npz: not a rig file"):
        read_rig(tmp_path / "text.npz")
    np.savez(tmp_path / "part.npz", neutral=rig.neutral)
    with pytest.raises(RigFileError, match=r"part\.npz: array 'deltas' is missing"):
        read_rig(tmp_path / "part.npz")
    names = np.array(rig.names[:13])
    np.savez(
        tmp_path / "short.npz", neutral=rig.neutral, deltas=rig.deltas, names=names, about="{}"
    )
    with pytest.raises(RigFileError, match=r"short.npz: Rig: deltas must have shape \(13, 53, 3\)"):
        read_rig(tmp_path / "short.npz")


def test_solve_reports_bad_input():
    rig = _rig()
    with pytest.raises(ValueError, match=r"\(T, 53, 3\).*mocap.face"):
        solve(np.zeros((4, 55, 3)), rig)
    with pytest.raises(ValueError, match="method must be one of"):
        solve(np.zeros((4, 53, 3)), rig, "newton")
    with pytest.raises(ValueError, match="no known coordinate"):
        solve(np.full((2, 53, 3), np.nan), rig)
    with pytest.raises(ValueError, match="stop <= start"):
        solve(np.zeros((4, 53, 3)), rig, "hill_climb", start=0.01, stop=0.1)


def test_from_calibration_recovers_a_linear_face():
    rig = _rig(14)
    poses, weights = {"neutral": np.arange(0, 20)}, [np.zeros((20, 14))]
    for i, name in enumerate(BLENDSHAPES):
        held = np.zeros((20, 14))
        held[:, i] = 1.0
        poses[name] = np.arange(20 * (i + 1), 20 * (i + 2))
        weights.append(held)
    face = rig.reconstruct(np.concatenate(weights))
    xyz = np.concatenate([face, np.zeros((len(face), 2, 3))], axis=1)
    mocap = Mocap(np.arange(1, len(face) + 1), np.arange(len(face)) / 120, xyz)
    built = Rig.from_calibration(mocap, poses)
    np.testing.assert_allclose(built.neutral, rig.neutral)
    np.testing.assert_allclose(built.deltas, rig.deltas, atol=1e-12)
    with pytest.raises(ValueError, match="poses lack"):
        Rig.from_calibration(mocap, {"neutral": poses["neutral"]})


def test_from_character_scales_to_the_actor():
    rng = np.random.default_rng(15)
    character = rng.normal(size=(53, 3))
    deltas = rng.normal(size=(14, 53, 3))
    actor = 3.0 * character + 5.0
    rig = Rig.from_character(actor, deltas, character)
    np.testing.assert_allclose(rig.deltas, 3.0 * deltas)
    np.testing.assert_array_equal(rig.neutral, actor)


def test_without_neutral_drops_only_the_neutral():
    rig = _rig(16)
    plain = rig.without_neutral()
    np.testing.assert_array_equal(plain.neutral, 0.0)
    np.testing.assert_array_equal(plain.deltas, rig.deltas)


def test_jitter_and_eye_asymmetry():
    t = np.linspace(0, 1, 200)
    smooth = np.tile(np.sin(2 * np.pi * t)[:, None], (1, 14))
    shaky = smooth + 0.05 * np.random.default_rng(17).choice([-1, 1], size=smooth.shape)
    assert np.all(evaluate.jitter(shaky) > 10 * evaluate.jitter(smooth))
    w = np.zeros((3, 14))
    w[:, BLENDSHAPES.index("left_eye_closed")] = [0.0, 0.5, 1.0]
    np.testing.assert_allclose(evaluate.eye_asymmetry(w), [0.0, 0.5, 1.0])
    np.testing.assert_allclose(
        evaluate.weight_error(w, np.zeros((3, 14)))[BLENDSHAPES.index("left_eye_closed")], 0.5
    )
    with pytest.raises(ValueError, match="at least 3 frames"):
        evaluate.jitter(np.zeros((2, 14)))
    with pytest.raises(ValueError, match=r"shape \(T, 14\)"):
        evaluate.eye_asymmetry(np.zeros((3, 13)))


def _book_slice() -> tuple[np.ndarray, Rig]:
    """4,000 cleaned frames of the book's session (its first dialog) where weights flicker near
    zero and the primal-dual rounds cycle on some rows; and the book's rig."""
    from retarget_lib import data
    from retarget_lib.clean import clean

    session = data.book_session()
    return clean(session.dialogs[0].mocap)[0].face[14_000:18_000], data.book_rig(session)


def _assert_optimal(frames: np.ndarray, rig: Rig, w: np.ndarray) -> None:
    """Each frame's cost is BVLS's to 1e-9 relative (the optimum may not be unique, its cost is)."""
    best = np.array([_bvls(rig, f) for f in frames])
    mine, theirs = fit_cost(frames, rig, w), fit_cost(frames, rig, best)
    assert np.all(mine <= theirs * (1 + 1e-9) + 1e-9), np.max(mine / theirs - 1)


def _counting(monkeypatch, name: str) -> dict[str, int]:
    """Count the rows that reach ``retarget_lib.solve.<name>`` (the monotone finish or BVLS)."""
    import retarget_lib.solve as module

    seen = {"rows": 0}
    original = getattr(module, name)

    def counted(*args, **kwargs):
        seen["rows"] += len(args[1]) if name == "_primal_active_set" else 1
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return seen


@pytest.mark.slow
def test_on_the_books_flickering_frames_cycling_rows_reach_the_monotone_finish(monkeypatch):
    frames, rig = _book_slice()
    finished = _counting(monkeypatch, "_primal_active_set")
    w = solve(frames, rig)
    assert finished["rows"] >= 10  # this slice has rows on which the rounds cycle
    _assert_optimal(frames, rig, w)


@pytest.mark.slow
def test_rows_the_monotone_finish_leaves_go_to_bvls(monkeypatch):
    import retarget_lib.solve as module

    frames, rig = _book_slice()
    monkeypatch.setattr(module, "_ACTIVE_SET_STEPS", 1)  # the finish gives up at once
    referred = _counting(monkeypatch, "_reference")
    w = solve(frames, rig)
    assert referred["rows"] >= 10
    _assert_optimal(frames, rig, w)


def test_a_lost_lid_marker_on_the_books_frames_leaves_its_shape_at_zero():
    from retarget_lib.characters import load_character
    from retarget_lib.markers import FACE_MARKERS

    frames, _ = _book_slice()
    human = load_character("human")  # its left_eye_closed moves LLID and nothing else
    rig = Rig.from_character(frames[0], human.marker_deltas(), human.marker_positions())
    frames = frames[:400].copy()
    frames[1::2, FACE_MARKERS.index("LLID")] = np.nan  # lost: left_eye_closed cannot be seen
    w = solve(frames, rig)
    assert np.isfinite(w).all() and not w[1::2, BLENDSHAPES.index("left_eye_closed")].any()
    _assert_optimal(frames, rig, w)


def test_a_singular_free_block_goes_to_the_monotone_finish(monkeypatch):
    """A weight that moves nothing, guessed free: its block cannot be inverted, in a batch or alone.

    (Through ``solve`` such a weight starts at 0, where its zero gradient keeps it, so only a
    guess can free it.) Those rows are finished by the monotone method, which never frees a
    weight without a pull, and come out at the optimum.
    """
    from retarget_lib.solve import _box_qp_exact

    rng = np.random.default_rng(41)
    a = rng.normal(size=(159, 14))
    a[:, 3] = 0.0
    b = rng.normal(size=(6, 159)) * 3.0
    gram, c = a.T @ a, b @ a
    guess = np.full((6, 14), 0.5)
    guess[:3, 3] = 0.0  # these rows can be solved; the others meet the singular block
    finished = _counting(monkeypatch, "_primal_active_set")
    w, unsettled = _box_qp_exact(gram, c, guess)
    assert finished["rows"] == 3 and not unsettled.any()
    for row, target in zip(w, b, strict=True):
        best = lsq_linear(a, target, bounds=(0.0, 1.0), method="bvls").x
        assert ((a @ row - target) ** 2).sum() <= ((a @ best - target) ** 2).sum() * (1 + 1e-9)


def test_no_frames_give_no_weights():
    assert solve(np.zeros((0, 53, 3)), _rig()).shape == (0, 14)


def test_the_hill_climber_halves_its_step():
    """Independent shapes with optimum 0.35 and 0.6: steps 0.1 then 0.05 (halved) reach both
    exactly before the climb stops at 0.05; a step quartered to 0.025 would stop at 0.3 or 0.4."""
    deltas = np.zeros((14, 53, 3))
    for k in range(14):
        deltas[k, k, 0] = 1.0  # each shape moves its own marker: the weights do not interact
    rig = Rig(np.zeros((53, 3)), deltas)
    truth = np.zeros(14)
    truth[:2] = 0.35, 0.6
    w = solve(rig.reconstruct(truth)[None], rig, "hill_climb", start=0.1, stop=0.05)
    np.testing.assert_allclose(w[0], truth, atol=1e-12)
    coarse = solve(rig.reconstruct(truth)[None], rig, "hill_climb", start=0.1, stop=0.1)
    assert abs(coarse[0, 0] - 0.35) == pytest.approx(0.05)  # without the halving: a step off


# --- each layer of the exact solve alone, on the book's flickering frames ------------------


@functools.cache
def _book_problem() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Rig]:
    """The book slice as G, c, its frames, the BVLS optimum of every frame, and the rig."""
    frames, rig = _book_slice()
    a = rig.basis
    c = (frames.reshape(len(frames), -1) - rig.neutral.reshape(-1)) @ a
    best = np.array([_bvls(rig, f) for f in frames])
    return a.T @ a, c, frames, best, rig


def _costs_match(w: np.ndarray, rows: np.ndarray | slice = slice(None)) -> None:
    _, _, frames, best, rig = _book_problem()
    mine, theirs = fit_cost(frames[rows], rig, w), fit_cost(frames[rows], rig, best[rows])
    np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_the_monotone_finish_alone_reaches_the_optimum_from_any_start():
    from retarget_lib.solve import _Inverses, _primal_active_set

    gram, c, _, _, _ = _book_problem()
    inverses = _Inverses(gram)
    rng = np.random.default_rng(40)
    for start in (np.zeros(c.shape), np.ones(c.shape), rng.uniform(-0.5, 1.5, size=c.shape)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the divisions by a zero step are silenced
            w, left = _primal_active_set(gram, c, start, 1e-10 * np.abs(c).max(), 200, inverses)
        assert not left.any() and w.min() >= 0.0 and w.max() <= 1.0
        _costs_match(w)
    _, left = _primal_active_set(gram, c, np.zeros(c.shape), 1e-10 * np.abs(c).max(), 2, inverses)
    assert left.mean() > 0.5  # two steps are too few for most rows: they are handed on


def test_the_primal_dual_rounds_settle_almost_every_row_and_settled_rows_are_optimal():
    from retarget_lib.solve import _box_qp_dense

    gram, c, _, best, _ = _book_problem()
    w, unsettled = _box_qp_dense(gram, c)  # the rounds alone: no monotone finish, no BVLS
    assert unsettled.mean() < 0.05, unsettled.mean()
    _costs_match(w[~unsettled], ~unsettled)
    at_bounds = np.where(best < 1e-9, 0.0, np.where(best > 1.0 - 1e-9, 1.0, best))
    warm, unsettled_warm = _box_qp_dense(gram, c, at_bounds)  # the optimum's sets: one round
    assert not unsettled_warm.any()
    _costs_match(warm)


def test_the_cached_and_the_direct_solves_of_a_pair_of_sets_agree():
    from retarget_lib.solve import _Inverses, _solve_free, _solve_sets

    gram, c, _, _, _ = _book_problem()
    rng = np.random.default_rng(41)
    low = rng.random(c.shape) < 0.4
    high = ~low & (rng.random(c.shape) < 0.2)
    high[:50] = ~low[:50]  # rows with no free weight
    low[50:100], high[50:100] = True, False
    low[50:100, 3] = False  # rows with one free weight
    direct, singular = _solve_free(gram, c, low, high)
    cached, singular_cached = _solve_sets(c, low, high, _Inverses(gram))
    assert not singular.any() and not singular_cached.any()
    np.testing.assert_allclose(direct, cached, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(direct[:50], high[:50])
    free = ~(low | high)
    # the free weights solve their block of G w = c with the others held
    resid = c - direct @ gram
    np.testing.assert_allclose(resid[free], 0.0, atol=1e-8 * np.abs(c).max())


def test_the_exact_rounds_alone_leave_nothing_unsettled_on_the_book_frames():
    from retarget_lib.solve import _box_qp_exact

    gram, c, _, _, _ = _book_problem()
    w, unsettled = _box_qp_exact(gram, c)  # rounds, then the monotone finish
    assert not unsettled.any()
    _costs_match(w)


def test_hill_climbing_respects_the_box_while_it_climbs():
    # two coupled weights whose unconstrained optimum (2, -0.5) lies outside the box: the climb
    # must stop the first at 1, and the second's moves must see it there
    gram = np.array([[1.0, 0.6], [0.6, 1.0]])
    c = (gram @ np.array([2.0, -0.5]))[None, :]
    w = _hill_climb(gram, c, 0.1, 0.001)
    best = lsq_linear(np.linalg.cholesky(gram).T, np.linalg.solve(np.linalg.cholesky(gram), c[0]),
                      bounds=(0.0, 1.0), method="bvls").x  # fmt: skip
    np.testing.assert_allclose(w[0], best, atol=2e-3)
    assert w[0, 0] == 1.0


def test_a_singular_block_is_marked_and_its_batch_still_solved():
    from retarget_lib.solve import _solve_free

    gram = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 2.0]])  # weights 0, 1 alike
    c = np.array([[1.0, 1.0, 1.0], [0.5, 0.3, 0.8]])
    low = np.array([[False, False, True], [False, True, False]])  # free {0, 1}, then {0, 2}
    out, singular = _solve_free(gram, c, low, np.zeros_like(low))
    assert singular.tolist() == [True, False]
    np.testing.assert_allclose(out[1], [0.5, 0.0, 0.4])


def test_more_rows_of_one_free_count_than_several_batches_are_all_solved():
    """2,500 rows that all leave 15 of 20 weights free: three batches of direct solves."""
    from retarget_lib.solve import _DENSE_CHUNK, _solve_free

    rng = np.random.default_rng(5)
    basis = rng.normal(size=(40, 20))
    gram = basis.T @ basis
    n = 2500
    assert n > 2 * _DENSE_CHUNK
    c = rng.normal(size=(n, 20))
    fixed = np.argsort(rng.random((n, 20)), axis=1)[:, :5]  # five weights held per row
    low, high = np.zeros((n, 20), dtype=bool), np.zeros((n, 20), dtype=bool)
    np.put_along_axis(low, fixed[:, :3], True, axis=1)
    np.put_along_axis(high, fixed[:, 3:], True, axis=1)
    out, singular = _solve_free(gram, c, low, high)
    assert not singular.any()
    for row in (0, _DENSE_CHUNK, 2 * _DENSE_CHUNK, n - 1):
        free = ~(low[row] | high[row])
        rhs = c[row] - high[row] @ gram
        expected = np.where(high[row], 1.0, 0.0)
        expected[free] = np.linalg.solve(gram[np.ix_(free, free)], rhs[free])
        np.testing.assert_allclose(out[row], expected, rtol=1e-9, atol=1e-12)


def test_the_reference_solver_is_plain_bvls_unless_given_a_ridge():
    rig = _rig(42)
    frame = _frames(rig, 1, 43)[0]
    every = np.ones(159, dtype=bool)
    np.testing.assert_allclose(_reference(frame, rig, every), _bvls(rig, frame), atol=1e-12)
    np.testing.assert_allclose(
        _reference(frame, rig, every, 0.5), _ridge_bvls(rig, frame, 0.5), atol=1e-12
    )


def test_solve_names_shapes_empty_frames_and_climber_steps_exactly():
    rig = _rig()
    with pytest.raises(
        ValueError,
        match=r"^solve: frames must have shape \(T, 53, 3\), got \(4, 55, 3\) "
        r"\(use mocap\.face for the 53 face markers\)$",
    ):
        solve(np.zeros((4, 55, 3)), rig)
    with pytest.raises(
        ValueError, match=r"^solve: frames must have shape \(T, 53, 3\), got \(4, 53, 2\)$"
    ):
        solve(np.zeros((4, 53, 2)), rig)
    frames = _frames(rig, 5)
    frames[[1, 3]] = np.nan
    with pytest.raises(
        ValueError, match=r"^solve: frame 1 has no known coordinate; nothing to fit$"
    ):
        solve(frames, rig)
    for start, stop in ((1.5, 0.1), (0.1, 0.0)):
        with pytest.raises(
            ValueError,
            match=rf"^solve: need 0 < stop <= start <= 1, got start={start}, stop={stop}$",
        ):
            solve(np.zeros((4, 53, 3)), rig, "hill_climb", start=start, stop=stop)
    assert solve(_frames(rig, 3), rig, "hill_climb", start=1.0, stop=0.5).shape == (3, 14)


def test_one_gappy_frame_and_the_climber_on_gappy_frames():
    rig = _rig(44)
    frames = _frames(rig, 30, 45)
    frames[7, 12] = np.nan  # exactly one frame misses coordinates
    w = solve(frames, rig)
    assert np.isfinite(w).all()
    assert (
        fit_cost(frames[7:8], rig, w[7:8])[0]
        <= fit_cost(frames[7:8], rig, _bvls(rig, frames[7])[None])[0] * (1 + 1e-9) + 1e-12
    )
    frames[20, 3, 1] = np.nan  # a second pattern of gaps: the climber solves every group
    climbed = solve(frames, rig, "hill_climb")
    assert np.isfinite(climbed).all() and climbed.min() >= 0 and climbed.max() <= 1
    np.testing.assert_allclose(climbed, solve(frames, rig), atol=0.05)


def test_rows_that_reach_bvls_keep_the_ridge(monkeypatch):
    import retarget_lib.solve as module

    frames, rig = _book_slice()
    frames = frames[:1000]
    monkeypatch.setattr(module, "_PDAS_ROUNDS", 0)  # one round, then
    monkeypatch.setattr(module, "_ACTIVE_SET_STEPS", 1)  # the finish gives up at once
    referred = _counting(monkeypatch, "_reference")
    w = solve(frames, rig, ridge=30.0)
    assert referred["rows"] >= 10
    best = np.array([_ridge_bvls(rig, f, 30.0) for f in frames])
    np.testing.assert_allclose(
        _objective(rig, frames, w, 30.0), _objective(rig, frames, best, 30.0), rtol=1e-9
    )


def test_the_monotone_finish_hands_on_a_row_whose_block_is_singular():
    from retarget_lib.solve import _Inverses, _primal_active_set

    gram = np.array([[1.0, 1.0], [1.0, 1.0]])  # two shapes that move the markers alike
    _, left = _primal_active_set(gram, np.array([[0.5, 0.5]]), np.full((1, 2), 0.3), 1e-10, 50,
                                 _Inverses(gram))  # fmt: skip
    assert left.tolist() == [True]


def test_two_identical_shapes_are_solved_to_the_optimum_by_the_cached_path():
    # their blocks are singular only up to rounding: numpy inverts them without an error,
    # into nonsense, which once gave answers up to 21 % worse than the optimum
    base = _rig(50)
    deltas = base.deltas.copy()
    deltas[13] = deltas[12]
    rig = Rig(base.neutral, deltas)
    frames = _frames(rig, 3000, 51, noise=2.0)
    _assert_optimal(frames, rig, solve(frames, rig))
