"""Cleaning (thesis section 4.1): hand-made cases, properties, and clean == clean_reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from retarget_lib.clean import RULES, CleanReport, clean, clean_reference
from retarget_lib.iemocap import Mocap
from retarget_lib.markers import MARKERS, marker_index

NAN = math.nan
SMALL = ("LLID", "LC8", "RLID", "RC8", "CH1")  # the eyelid rule's markers and one more
LLID, LC8, RLID, RC8 = (int(i) for i in marker_index(["LLID", "LC8", "RLID", "RC8"]))
MASKS = ("missing", "eyelid", "jump")


def _series_array(values: list[float]) -> np.ndarray:
    """One marker whose x follows ``values``; y and z stay at zero."""
    xyz = np.zeros((len(values), 1, 3))
    xyz[:, 0, 0] = values
    return xyz


def _series(values: list[float], **kwargs) -> tuple[np.ndarray, CleanReport]:
    """Clean one series; return the cleaned x and the report."""
    out, report = clean(_series_array(values), eyelid_rule=False, **kwargs)
    return out[:, 0, 0], report


def _face(frames: int = 20, seed: int = 0) -> np.ndarray:
    """Clean 55-marker data: slow drift (< 0.1 mm a frame), eyelids 22 mm above the cheeks."""
    rng = np.random.default_rng(seed)
    base = rng.uniform(-60, 60, (len(MARKERS), 3))
    base[[LLID, RLID], 2], base[[LC8, RC8], 2] = 44.0, 22.0
    drift = np.cumsum(rng.uniform(-0.05, 0.05, (frames, len(MARKERS), 3)), axis=0)
    return base + drift


def _assert_same(fast: tuple, ref: tuple) -> None:
    (out, report), (out_ref, report_ref) = fast, ref
    np.testing.assert_array_equal(out, out_ref)
    for mask in MASKS:
        np.testing.assert_array_equal(getattr(report, mask), getattr(report_ref, mask), mask)
    assert (report.names, report.max_step) == (report_ref.names, report_ref.max_step)


# --- hand-made examples -------------------------------------------------------------


def test_single_spike_is_replaced_by_interpolation():
    values = [0.1 * t for t in range(10)]
    values[5] = 20.0
    out, report = _series(values)
    expected = np.array([0.1 * t for t in range(10)])
    expected[5] = 0.4 + (0.6 - 0.4) * 0.5
    np.testing.assert_array_equal(out, expected)
    assert report.jump[:, 0, 0].tolist() == [t == 5 for t in range(10)]
    assert not report.jump[:, 0, 1:].any() and not report.missing.any()
    assert report.counts()["jump"].tolist() == [1]


def test_nan_gap_is_filled_linearly():
    out, report = _series([1.0, NAN, NAN, NAN, 2.0], max_step=1.0)
    assert out.tolist() == [1.0, 1.25, 1.5, 1.75, 2.0]
    assert report.missing[:, 0, 0].tolist() == [False, True, True, True, False]
    assert not report.jump.any()


def test_edges_take_the_nearest_known_value():
    out, report = _series([NAN, NAN, 2.0, 2.25, NAN])
    assert out.tolist() == [2.0, 2.0, 2.0, 2.25, 2.25]
    assert report.missing[:, 0, 0].tolist() == [True, True, False, False, True]


def test_a_step_of_exactly_max_step_is_rejected_and_just_below_is_kept():
    out, report = _series([0.0, 0.5])
    assert out.tolist() == [0.0, 0.0] and report.jump[:, 0, 0].tolist() == [False, True]
    out, report = _series([0.0, 0.4999])
    assert out.tolist() == [0.0, 0.4999] and report.is_empty


def test_jump_allowance_grows_with_the_frames_since_the_last_accepted_value():
    # 1.2 is rejected after 0 (1 frame, limit 0.5); 1.2 two frames on is still too far
    # (limit 1.0); 1.3 three frames after 0 is within 1.5 and is accepted.
    out, report = _series([0.0, 1.2, 1.2, 1.3, 1.4])
    assert report.jump[:, 0, 0].tolist() == [False, True, True, False, False]
    np.testing.assert_allclose(out, [0.0, 1.3 / 3, 2.6 / 3, 1.3, 1.4], rtol=0, atol=1e-15)


def test_missing_frames_count_in_the_allowance_but_do_not_move_the_reference():
    # 0.9 two frames after 0 (one NaN between) is within 2 * 0.5 and accepted.
    out, report = _series([0.0, NAN, 0.9])
    assert out.tolist() == [0.0, 0.45, 0.9] and not report.jump.any()
    out, report = _series([0.0, NAN, 1.0])  # exactly 2 * 0.5: rejected
    assert out.tolist() == [0.0, 0.0, 0.0] and report.jump[:, 0, 0].tolist() == [0, 0, 1]


@pytest.mark.parametrize(
    ("values", "max_step"),
    [
        # |v - u| = 0.2 - 7e-16 < 2 * 0.1, but the filled middle value -4.0 is
        # 0.1 + 9e-17 from -3.9: the line test rejects it.
        ([-3.9, NAN, -4.1], 0.1),
        # |v - u| = 0.2 - 3e-17 < 2 * 0.1, and the filled -0.2 is exactly 0.1 from -0.1.
        ([-0.3, NAN, -0.1], 0.1),
        # The line steps all stay below 0.7, but |v - u| is not below 3 * 0.7 as
        # computed: the difference test rejects it.
        ([-0.6, NAN, NAN, 1.4999999999999996], 0.7),
    ],
)
def test_threshold_ties_in_floating_point_are_rejected_so_cleaning_is_idempotent(values, max_step):
    out, report = _series(values, max_step=max_step)
    assert report.jump[-1, 0, 0] and (out == values[0]).all()
    again, report_again = _series(out.tolist(), max_step=max_step)
    assert np.array_equal(again, out) and report_again.is_empty
    _assert_same(
        clean(_series_array(values), max_step, eyelid_rule=False),
        clean_reference(_series_array(values), max_step, eyelid_rule=False),
    )


def test_threshold_tie_after_a_long_gap_inside_a_rejected_run():
    # After the spike, 7 - 3e-15 twenty frames on passes |v - u| < 20 * 0.5 but one
    # step of its line reaches 0.5; the next value, 21 frames on, is accepted.
    tie = 6.999999999999997
    values = [-3.0, 100.0, *[NAN] * 18, tie, tie]
    out, report = _series(values)
    assert report.jump[:, 0, 0].nonzero()[0].tolist() == [1, 20]
    assert out[-1] == tie and (np.abs(np.diff(out)) < 0.5).all()
    _assert_same(
        clean(_series_array(values), eyelid_rule=False),
        clean_reference(_series_array(values), eyelid_rule=False),
    )


def test_first_frame_is_the_reference_even_if_it_is_an_outlier():
    out, report = _series([3.0] + [0.0] * 9)
    assert out[0] == 3.0 and not report.jump[0].any()
    # 0 is accepted once 3 < 0.5 * k, i.e. 7 frames on; the frames between ramp down.
    assert report.jump[:, 0, 0].tolist() == [False] + [True] * 6 + [False] * 3
    np.testing.assert_allclose(out[:8], 3.0 - 3.0 * np.arange(8) / 7, rtol=0, atol=1e-15)


def test_a_consistent_offset_is_ramped_into_not_removed():
    """The weakness the thesis names: a stretch of offset values survives."""
    values = [0.0] * 20 + [5.0] * 40 + [0.0] * 20
    out, report = _series(values)
    assert out[35] == 5.0  # the offset is kept ...
    assert report.jump[20:30, 0, 0].all() and not report.jump[30:60, 0, 0].any()
    assert (np.abs(np.diff(out)) < 0.5).all()  # ... but reached by a ramp


def test_fast_motion_is_flattened():
    """The other weakness: a real but fast move (1 mm a frame) is slowed to a ramp."""
    values = [0.0] * 5 + [float(i) for i in range(1, 6)] + [5.0] * 20
    out, report = _series(values)
    assert report.jump.any() and (np.abs(np.diff(out)) < 0.5).all()
    assert out[-1] == 5.0


def test_eyelid_below_its_cheek_is_treated_as_missing_and_reported():
    xyz = _face()
    xyz[7, LLID, 2] = xyz[7, LC8, 2] - 1.0
    out, report = clean(xyz)
    assert report.eyelid[7, LLID].all()
    assert report.eyelid.sum() == 3 and not report.jump.any() and not report.missing.any()
    expected = xyz[6, LLID] + (xyz[8, LLID] - xyz[6, LLID]) * ((7 - 6) / (8 - 6))
    np.testing.assert_array_equal(out[7, LLID], expected)
    mask = np.ones(xyz.shape, dtype=bool)
    mask[7, LLID] = False
    np.testing.assert_array_equal(out[mask], xyz[mask])
    assert report.rows() == [("LLID", 0, 1, 0)]
    assert "LLID" in report.summary() and "RLID" not in report.summary()


def test_eyelid_level_with_its_cheek_is_allowed():
    xyz = _face()
    xyz[:, RLID, 2] = xyz[:, RC8, 2]
    out, report = clean(xyz)
    assert report.is_empty and np.array_equal(out, xyz)


def test_interpolated_eyelid_below_a_rising_cheek_is_raised_to_it():
    frames = 12
    xyz = np.zeros((frames, 5, 3))
    xyz[:, 0, 2] = 10.0  # LLID
    xyz[3:9, 0] = NAN
    xyz[:, 1, 2] = [9.0, 9.0, 9.0, 9.4, 9.8, 10.2, 10.6, 10.2, 9.8, 9.4, 9.0, 9.0]  # LC8
    xyz[:, 2, 2], xyz[:, 3, 2] = 10.0, 9.0  # RLID above RC8
    out, report = clean(xyz, names=SMALL)
    np.testing.assert_array_equal(out[:, 0, 2], np.maximum(10.0, xyz[:, 1, 2]))
    raised = xyz[:, 1, 2] > 10.0
    assert report.eyelid[:, 0, 2].tolist() == raised.tolist()
    assert not report.eyelid[:, 0, :2].any() and report.missing[3:9, 0].all()
    again, report_again = clean(out, names=SMALL)
    assert np.array_equal(again, out) and report_again.is_empty
    _assert_same((out, report), clean_reference(xyz, names=SMALL))


def test_all_nan_series_raises_naming_marker_and_axis():
    xyz = _face()
    xyz[:, RLID] = NAN
    with pytest.raises(ValueError, match=r"RLID axis x: it is NaN in every frame"):
        clean(xyz)
    with pytest.raises(ValueError, match=r"RLID axis x"):
        clean_reference(xyz)


def test_eyelid_always_below_its_cheek_raises_naming_the_rule():
    xyz = _face()
    xyz[:, LLID, 2] = xyz[:, LC8, 2] - 5.0
    with pytest.raises(ValueError, match=r"LLID axis x: .*eyelid rule"):
        clean(xyz)
    out, report = clean(xyz, eyelid_rule=False)
    assert report.is_empty and np.array_equal(out, xyz)


def test_unnamed_markers_are_labelled_by_index():
    xyz = np.zeros((4, 2, 3))
    xyz[:, 1, 2] = NAN
    with pytest.raises(ValueError, match=r"marker #1 axis z"):
        clean(xyz, eyelid_rule=False)


def test_mocap_in_mocap_out_with_frames_and_times_unchanged():
    xyz = _face(30)
    xyz[10:13, 5] = NAN
    xyz[20, 7, 1] += 9.0
    mocap = Mocap(frame=np.arange(101, 131), time=np.arange(30) / 120 + 2.0, xyz=xyz)
    before = mocap.xyz.copy()
    out, report = clean(mocap)
    assert isinstance(out, Mocap) and out is not mocap
    assert out.frame is mocap.frame and out.time is mocap.time
    assert out.names == mocap.names and out.fps == mocap.fps
    assert not np.isnan(out.xyz).any()
    assert report.missing[10:13, 5].all() and report.jump[20, 7, 1]
    np.testing.assert_array_equal(mocap.xyz, before)
    ref, report_ref = clean_reference(mocap)
    _assert_same((out.xyz, report), (ref.xyz, report_ref))


def test_input_array_is_not_modified_and_output_is_new():
    xyz = _face()
    xyz[3, 4] = NAN
    xyz[9, LLID, 2] = -100.0
    before = xyz.copy()
    out, _ = clean(xyz)
    np.testing.assert_array_equal(xyz, before)
    assert out is not xyz and not np.shares_memory(out, xyz)


def test_face_markers_default_and_integer_input():
    xyz = _face()[:, :53]
    out, report = clean(xyz)
    assert report.names == MARKERS[:53] and report.is_empty
    ints = np.round(xyz).astype(np.int64)
    ints[:, LLID, 2], ints[:, LC8, 2] = 40, 20
    out, report = clean(ints, max_step=100)
    assert out.dtype == np.float64 and np.array_equal(out, ints)


def test_report_rows_counts_and_summary():
    xyz = _face()
    xyz[2:5, 0] = NAN
    xyz[8, 0, 1] += 30.0
    xyz[8, LLID, 2] = -10.0
    _, report = clean(xyz)
    assert report.rows() == [("CH1", 3, 0, 1), ("LLID", 0, 1, 0)]
    assert report.counts()["missing"][0] == 3 and set(report.counts()) == set(RULES)
    assert report.changed.sum() == 9 + 1 + 3
    assert report.summary() == "\n".join(
        [
            "frames changed per marker and rule, of 20 frames",
            "marker  missing   eyelid     jump",
            "CH1           3        0        1",
            "LLID          0        1        0",
            "total         3        1        1",
        ]
    )
    _, empty = clean(_face())
    assert empty.summary() == "no value changed (20 frames, 55 markers)"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_step": 0}, "max_step must be a positive finite"),
        ({"max_step": -0.5}, "max_step must be a positive finite"),
        ({"max_step": NAN}, "max_step must be a positive finite"),
        ({"max_step": math.inf}, "max_step must be a positive finite"),
        ({"max_step": "0.5"}, "max_step must be a number"),
        ({"max_step": True}, "max_step must be a number"),
        ({"data": np.zeros((10, 55))}, r"shape \(T, M, 3\).*got shape \(10, 55\)"),
        ({"data": np.zeros((10, 55, 2))}, r"got shape \(10, 55, 2\)"),
        ({"data": np.zeros((0, 55, 3))}, r"T >= 1 frames"),
        ({"data": np.zeros((5, 55, 3), dtype=complex)}, "real-valued array"),
        ({"data": np.zeros((5, 55, 3), dtype=bool)}, "real-valued array"),
        ({"data": np.full((5, 55, 3), np.inf)}, "finite values or NaN"),
        ({"data": np.zeros((5, 7, 3))}, r"eyelid rule needs marker names: data has 7 markers"),
        ({"data": np.zeros((5, 2, 3)), "names": ["LLID", "LC8"]}, r"needs markers RLID, RC8"),
        ({"data": np.zeros((5, 2, 3)), "names": ["a"]}, r"names must be 2 strings"),
        ({"data": np.zeros((5, 2, 3)), "names": ["a", "a"]}, r"names must be distinct"),
    ],
)
def test_bad_arguments_raise_informative_value_errors(kwargs, message):
    kwargs = {"data": _face(5), **kwargs}
    for func in (clean, clean_reference):
        with pytest.raises(ValueError, match=message):
            func(**kwargs)


def test_names_with_a_mocap_is_an_error():
    mocap = Mocap(frame=np.arange(5), time=np.arange(5) / 120, xyz=_face(5))
    with pytest.raises(ValueError, match="names must be None for a Mocap"):
        clean(mocap, names=MARKERS)


# --- properties -----------------------------------------------------------------------

_values = st.one_of(
    st.floats(-3.0, 3.0),
    st.just(NAN),
    st.sampled_from([0.0, 0.5, -0.5, 1.0, 0.25, 0.1, 0.2, 0.3]),
)
_arrays = st.integers(1, 30).flatmap(
    lambda frames: hnp.arrays(np.float64, (frames, len(SMALL), 3), elements=_values)
)
_steps = st.sampled_from([0.5, 0.1, 0.25, 1.0, 0.3])
_fast = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _unfillable(xyz: np.ndarray) -> bool:
    """Some series is NaN, or an eyelid below its cheek, in every frame."""
    unusable = np.isnan(xyz)
    for lid, cheek in ((0, 1), (2, 3)):
        unusable[xyz[:, lid, 2] < xyz[:, cheek, 2], lid] = True
    return bool(unusable.all(axis=0).any())


def _check_properties(xyz: np.ndarray, max_step: float, **kwargs) -> None:
    before = xyz.copy()
    try:
        fast = clean(xyz, max_step, **kwargs)
    except ValueError as error:
        assert _unfillable(xyz)
        with pytest.raises(ValueError) as ref_error:
            clean_reference(xyz, max_step, **kwargs)
        assert str(ref_error.value) == str(error)
        return
    np.testing.assert_array_equal(xyz, before)
    out, report = fast
    _assert_same(fast, clean_reference(xyz, max_step, **kwargs))
    assert not np.isnan(out).any()
    np.testing.assert_array_equal(report.missing, np.isnan(xyz))
    kept = ~report.changed
    np.testing.assert_array_equal(out[kept], xyz[kept])
    assert (np.abs(np.diff(out, axis=0)) < max_step).all()
    assert (out[:, 0, 2] >= out[:, 1, 2]).all() and (out[:, 2, 2] >= out[:, 3, 2]).all()
    again, report_again = clean(out, max_step, **kwargs)
    np.testing.assert_array_equal(again, out)
    assert report_again.is_empty


@pytest.mark.slow
@_fast
@given(_arrays, _steps)
def test_properties_on_arbitrary_values(xyz, max_step):
    """clean == clean_reference, no NaN out, every rule holds after, idempotent."""
    _check_properties(xyz, max_step, names=SMALL)


@pytest.mark.slow
@_fast
@given(_arrays, _steps)
def test_properties_without_the_eyelid_rule(xyz, max_step):
    xyz = xyz.copy()
    xyz[:, 0, 2] -= 10.0  # lids far below their cheeks: must not matter without the rule
    try:
        out, report = clean(xyz, max_step, eyelid_rule=False, names=SMALL)
    except ValueError:
        assert np.isnan(xyz).all(axis=0).any()
        return
    _assert_same((out, report), clean_reference(xyz, max_step, eyelid_rule=False, names=SMALL))
    assert not report.eyelid.any() and not np.isnan(out).any()


@st.composite
def _faulty(draw) -> tuple[np.ndarray, float]:
    """Plausible series with NaN gaps, spikes, offset stretches and lid dips (seeded)."""
    seed = draw(st.integers(0, 2**32 - 1))
    frames = draw(st.integers(2, 120))
    max_step = draw(_steps)
    rng = np.random.default_rng(seed)
    xyz = np.cumsum(rng.normal(0.0, 0.6 * max_step, (frames, len(SMALL), 3)), axis=0)
    xyz[:, [0, 2], 2] += rng.uniform(0.0, 3.0, 2)
    spikes = rng.random(xyz.shape) < 0.04
    xyz[spikes] += rng.normal(0.0, 10 * max_step, spikes.sum())
    for _ in range(rng.integers(0, 3)):
        start = rng.integers(frames)
        xyz[start : start + rng.integers(1, 30), rng.integers(5), rng.integers(3)] += rng.normal(
            0, 8 * max_step
        )
    for _ in range(rng.integers(0, 4)):
        start = rng.integers(frames)
        xyz[start : start + rng.integers(1, 15), rng.integers(5)] = NAN
    return xyz, max_step


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(_faulty())
def test_properties_on_plausible_faulty_series(case):
    _check_properties(*case, names=SMALL)


@settings(max_examples=200, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, 80),
    st.floats(0.0, 0.99),
    _steps,
)
def test_clean_data_comes_out_unchanged_with_an_empty_report(seed, frames, speed, max_step):
    rng = np.random.default_rng(seed)
    steps = rng.uniform(-1.0, 1.0, (frames, len(SMALL), 3)) * speed * max_step
    xyz = rng.uniform(-50, 50, (len(SMALL), 3)) + np.cumsum(steps, axis=0)
    xyz[:, [0, 2], 2] = np.maximum(xyz[:, [0, 2], 2], xyz[:, [1, 3], 2])
    # Keep the lids' own steps small too (the maximum above can only shrink them).
    assert (np.abs(np.diff(xyz, axis=0)) < max_step).all()
    out, report = clean(xyz, max_step, names=SMALL)
    np.testing.assert_array_equal(out, xyz)
    assert report.is_empty and report.rows() == []
    for mask in MASKS:
        assert getattr(report, mask).shape == xyz.shape


@pytest.mark.slow
def test_fast_equals_reference_on_a_longer_face_recording():
    rng = np.random.default_rng(7)
    xyz = _face(1500, seed=3)
    xyz += 2.0 * np.sin(np.arange(1500) / 40.0)[:, None, None] * rng.uniform(0, 1, (55, 3))
    idx = tuple(rng.integers(0, n, 300) for n in xyz.shape)
    xyz[idx] += rng.uniform(-15, 15, 300)
    for _ in range(30):
        start = rng.integers(1500)
        xyz[start : start + rng.integers(1, 100), rng.integers(55)] = NAN
    xyz[600:700, 17, 0] += 6.0  # an offset stretch
    xyz[900:905, LLID, 2] = xyz[900:905, LC8, 2] - 2.0  # lid dips below its cheek
    fast = clean(xyz)
    _assert_same(fast, clean_reference(xyz))
    out, report = fast
    assert report.jump.sum() > 300 and report.eyelid[900:905, LLID].all()
    again, report_again = clean(out)
    assert np.array_equal(again, out) and report_again.is_empty


@pytest.mark.slow
def test_fast_equals_reference_on_a_realistic_synthetic_recording():
    """The synthetic actor: noise, speech and blinks make thousands of jump-rule runs."""
    from retarget_lib import synth

    mocap, _, _ = synth.simulate(25.0, seed=0)  # with an eyelid below its cheek
    fast = clean(mocap)
    ref = clean_reference(mocap)
    _assert_same((fast[0].xyz, fast[1]), (ref[0].xyz, ref[1]))
    assert fast[1].jump.sum() > 3000 and fast[1].missing.any() and fast[1].eyelid.any()


def test_fast_equals_reference_on_long_runs_of_rejections():
    """Runs far longer than the first search of each suspect, some never ending."""
    rng = np.random.default_rng(11)
    xyz = _face(600, seed=4)
    xyz[0, 3, 0] += 80.0  # an outlier first value: 160 frames of ramp down from it
    xyz[100:400, 5, 1] += np.arange(300) * 1.0  # a fast move of 300 frames ...
    xyz[400:, 5, 1] += 299.0  # ... then still: the rule catches up 300 frames later
    xyz[300:, 6, 2] += np.arange(300) * 0.7  # faster than the rule to the end
    xyz[200:500, 8, 0] += 40.0  # a long offset stretch, with a gap in the ramp into it
    xyz[210:260, 8] = NAN
    xyz[rng.integers(0, 600, 200), rng.integers(0, 55, 200), rng.integers(0, 3, 200)] += 9.0
    fast = clean(xyz)
    _assert_same(fast, clean_reference(xyz))
    jump = fast[1].jump
    assert jump[1:150, 3, 0].all() and jump[101:500, 5, 1].sum() > 200
    assert jump[-1, 6, 2]


def test_fast_equals_reference_on_a_whole_number_of_blocks():
    """1024 frames: the steps are scanned in blocks of 512, and the last one ends the recording."""
    rng = np.random.default_rng(12)
    xyz = _face(1024, seed=5)[:, marker_index(list(SMALL))]
    xyz[rng.integers(0, 1024, 40), rng.integers(0, len(SMALL), 40), rng.integers(0, 3, 40)] += 9.0
    xyz[1023, 4, 0] += 9.0  # a spike on the very last frame
    fast = clean(xyz, names=SMALL)
    _assert_same(fast, clean_reference(xyz, names=SMALL))
    assert fast[1].jump[1023, 4, 0]


# --- judging against known faults ------------------------------------------


def test_fault_catches_counts_hits_and_false_alarms():
    from retarget_lib.clean import fault_catches

    t = np.linspace(0.0, 5.0, 200)
    xyz = np.zeros((200, 2, 3))
    xyz[:, 0, 2] = 0.05 * np.sin(t)
    xyz[:, 1, 2] = 0.05 * np.cos(t)
    spike = np.zeros((200, 2), dtype=bool)
    spike[50, 0] = True
    xyz[50, 0, 2] += 5.0
    gap = np.zeros((200, 2), dtype=bool)
    gap[100:110, 1] = True
    xyz[100:110, 1] = np.nan
    xyz[150, 1, 0] += 3.0  # an unlabelled jump: counts as a false alarm
    _, report = clean(xyz, names=["A", "B"], eyelid_rule=False)
    rows = {r.fault: r for r in fault_catches(report, {"spike": spike, "gap": gap})}
    assert rows["spike"].marker_frames == 1 and rows["spike"].caught == 1.0
    assert rows["spike"].by_rule["jump"] == 1.0 and rows["spike"].by_rule["missing"] == 0.0
    assert rows["gap"].marker_frames == 10 and rows["gap"].by_rule["missing"] == 1.0
    assert rows["none"].marker_frames == 400 - 11
    assert rows["none"].caught == pytest.approx(1 / 389)
    with pytest.raises(ValueError, match="fault mask 'gap'"):
        fault_catches(report, {"gap": gap[:10]})
    unseen = fault_catches(report, {"drift": np.zeros((200, 2), dtype=bool)})[0]
    assert unseen.marker_frames == 0 and math.isnan(unseen.caught)
    assert all(math.isnan(v) for v in unseen.by_rule.values())


def _catch(fault, n, caught, missing=0.0, eyelid=0.0, jump=0.0):
    from retarget_lib.clean import FaultCatch

    return FaultCatch(fault, n, {"missing": missing, "eyelid": eyelid, "jump": jump}, caught)


def test_combine_catches_weights_each_recording_by_its_marker_frames():
    from retarget_lib.clean import combine_catches

    first = [
        _catch("spike", 10, 1.0, jump=1.0),
        _catch("gap", 0, math.nan),
        _catch("none", 90, 0.1),
    ]
    second = [_catch("gap", 4, 0.5, missing=0.5), _catch("spike", 30, 0.6, jump=0.2, eyelid=0.4)]
    rows = combine_catches([first, second, []])
    assert [r.fault for r in rows] == ["spike", "gap", "none"]  # order of first appearance
    spike, gap, none = rows
    assert spike.marker_frames == 40 and spike.caught == pytest.approx((10 + 18) / 40)
    assert spike.by_rule == pytest.approx({"missing": 0.0, "eyelid": 12 / 40, "jump": 16 / 40})
    assert gap.marker_frames == 4 and gap.caught == 0.5 and gap.by_rule["missing"] == 0.5
    assert none.marker_frames == 90 and none.caught == pytest.approx(0.1)
    (never,) = combine_catches([[_catch("drift", 0, math.nan)], [_catch("drift", 0, math.nan)]])
    assert never.fault == "drift" and never.marker_frames == 0 and math.isnan(never.caught)
    assert all(math.isnan(v) for v in never.by_rule.values())


def test_fault_distances_split_by_kind():
    from retarget_lib.clean import fault_distances

    ref = np.zeros((4, 2, 3))
    xyz = np.zeros((4, 2, 3))
    xyz[:, 0, 0] = [3.0, 4.0, np.nan, 5.0]
    spike = np.zeros((4, 2), dtype=bool)
    spike[1, 0] = True
    out = fault_distances(xyz, ref, {"spike": spike})
    assert out["spike"].tolist() == [4.0]
    assert sorted(out["none"].tolist(), key=lambda v: (np.isnan(v), v))[:3] == [0.0, 0.0, 0.0]
    assert len(out["none"]) == 7 and np.isnan(out["none"]).sum() == 1
    moved = fault_distances(xyz + 1.0, ref + 1.0, {"spike": spike, "gap": ~spike})
    assert moved["spike"].tolist() == [4.0] and len(moved["gap"]) == 7
    assert len(moved["none"]) == 0  # every marker-frame carries one of the two kinds
    with pytest.raises(ValueError, match=r"\(T, M, 3\)"):
        fault_distances(xyz, ref[:, :1], {})
    with pytest.raises(ValueError, match=r"got \(4, 2, 2\) and \(4, 2, 2\)$"):
        fault_distances(xyz[..., :2], ref[..., :2], {})
    with pytest.raises(ValueError, match="fault mask 'spike'"):
        fault_distances(xyz, ref, {"spike": spike[:2]})


# --- paths the usual tests leave out -------------------------------------------------


def test_messages_of_bad_input_are_exact():
    mocap = Mocap(frame=np.arange(5), time=np.arange(5) / 120, xyz=_face(5))
    with pytest.raises(ValueError) as err:
        clean(mocap, names=MARKERS)
    assert str(err.value) == "names must be None for a Mocap: its own names are used"
    with pytest.raises(ValueError) as err:
        clean(np.full((5, 55, 3), np.inf))
    assert str(err.value) == "data must hold finite values or NaN (for missing); it holds inf"
    with pytest.raises(ValueError) as err:
        clean(np.zeros((5, 0, 3)), eyelid_rule=False)
    assert str(err.value) == (
        "data must have shape (T, M, 3) with T >= 1 frames and M >= 1 markers, got shape (5, 0, 3)"
    )


def test_unfillable_series_messages_name_the_rule_and_the_frame_count():
    xyz = _face(7)  # 7 frames of 55 markers: the count must be the frames'
    xyz[:, RLID] = NAN
    with pytest.raises(ValueError) as err:
        clean(xyz)
    assert str(err.value) == (
        "cannot fill marker RLID axis x: it is NaN in every frame (7 frames), "
        "so there is no value to interpolate from"
    )
    xyz = _face(7)
    xyz[:, LLID, 2] = xyz[:, LC8, 2] - 5.0
    xyz[0, LLID] = NAN
    with pytest.raises(ValueError) as err:
        clean(xyz)
    assert str(err.value) == (
        "cannot fill marker LLID axis x: it is NaN or below its cheek marker (eyelid rule) "
        "in every frame (7 frames), so there is no value to interpolate from"
    )


@pytest.mark.parametrize("layout", ["fortran", "float32", "strided"])
def test_a_mocap_of_any_memory_layout_is_cleaned_like_a_plain_array(layout):
    xyz = _face(40)
    xyz[10:14, 5] = NAN
    xyz[20, 7, 1] += 9.0
    xyz = np.round(xyz, 2)  # exact in float32 as far as the comparison goes
    stored = {
        "fortran": np.asfortranarray(xyz),
        "float32": xyz.astype(np.float32),
        "strided": np.repeat(xyz, 2, axis=0)[::2],
    }[layout]
    mocap = Mocap(frame=np.arange(40), time=np.arange(40) / 120, xyz=stored)
    out, report = clean(mocap)
    expected, expected_report = clean(np.asarray(stored, dtype=np.float64))
    assert out.xyz.dtype == np.float64 and out.xyz.flags.c_contiguous
    np.testing.assert_array_equal(out.xyz, expected)
    np.testing.assert_array_equal(report.jump, expected_report.jump)
    assert not np.isnan(out.xyz).any()


def test_a_run_longer_than_the_first_search_and_the_run_right_after_it():
    """A long run whose first search round passes its 64-frame horizon without an end.

    About 300 suspects make each round judge about 100 frames per suspect. The
    offset of 200 mm on frames 300 to 499 of series 3 (marker 1, x) would take
    the rule 400 frames to accept, so its run ends at frame 500, where the value
    drops back; that drop is itself a suspect, judged against a rejected value,
    and must not start a run. The spike at 501 must.
    """
    xyz = np.zeros((1000, 3, 3))
    xyz[5:755:5, 0, 0] = 9.0  # 150 spikes in series 0: 300 suspects
    xyz[300:500, 1, 0] = 200.0
    xyz[501, 1, 0] = 9.0
    fast = clean(xyz, eyelid_rule=False)
    _assert_same(fast, clean_reference(xyz, eyelid_rule=False))
    out, report = fast
    assert report.jump[300:500, 1, 0].all() and report.jump[501, 1, 0]
    assert report.jump[:, 1].sum() == 201 and report.jump.sum() == 351
    np.testing.assert_array_equal(out, np.zeros_like(xyz))


def test_a_value_whose_line_has_a_step_of_exactly_max_step_in_floating_point_is_rejected():
    """From 1.0 two frames on to the float just below 2.0: within 0.5 mm a frame overall, but
    the line's first step rounds to exactly 0.5, which the rule rejects."""
    xyz = _series_array([1.0, 100.0, np.nextafter(2.0, 0.0), 2.2, 2.2, 2.2])
    fast = clean(xyz, eyelid_rule=False)
    _assert_same(fast, clean_reference(xyz, eyelid_rule=False))
    assert fast[1].jump[:, 0, 0].tolist() == [False, True, True, False, False, False]
