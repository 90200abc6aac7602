"""Appendix A's protocol: test sequences, training pools, windows, folds, and the corpus."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from retarget_lib import data, protocol, synth
from retarget_lib.clean import clean
from retarget_lib.iemocap import Session, open_session
from retarget_lib.markers import EXPRESSIONS
from retarget_lib.protocol import Corpus
from retarget_lib.solve import solve

FPS = 10.0  # small corpora: 20 s is 200 frames


def _corpus(run_s: dict[str, list[float]], seed: int = 0) -> Corpus:
    """A corpus whose dialog 0 holds, per expression, runs of the given lengths (s), separated
    by a second of unlabelled frames; dialog 1 repeats the first run of each expression."""
    labels, dialog = [], []
    for d in (0, 1):
        for e, lengths in run_s.items():
            for length in lengths if d == 0 else lengths[:1]:
                labels += [e] * round(length * FPS) + ["other"] * round(FPS)
                dialog += [d] * (round(length * FPS) + round(FPS))
    n = len(labels)
    rng = np.random.default_rng(seed)
    return Corpus(
        frames=rng.normal(size=(n, 53, 3)),
        weights=rng.uniform(size=(n, 14)),
        labels=np.array(labels),
        dialog=np.array(dialog),
        names=("a", "b"),
        fps=FPS,
    )


LONG = {e: [30.0, 8.0, 12.0] for e in EXPRESSIONS}
SHORT = {e: [6.0, 7.0, 5.0, 9.0] for e in EXPRESSIONS}


def test_runs_stop_at_labels_dialogs_and_masks():
    c = _corpus({"angry": [2.0], "sad": [3.0]})
    runs = c.runs()
    assert [(b - a, e) for a, b, e in runs] == [
        (20, "angry"),
        (30, "sad"),
        (20, "angry"),
        (30, "sad"),
    ]
    joined = Corpus(c.frames[:4], c.weights[:4], np.array(["angry"] * 4), np.array([0, 0, 1, 1]),
                    ("a", "b"), FPS)  # fmt: skip
    assert joined.runs() == [(0, 2, "angry"), (2, 4, "angry")]  # one label, two dialogs: two runs
    mask = np.ones(len(c), dtype=bool)
    mask[5] = False
    assert [(a, b) for a, b, _ in c.runs(mask)][:2] == [(0, 5), (6, 20)]


def test_each_expression_gets_one_test_sequence_inside_one_run():
    c = _corpus(LONG)
    s = protocol.split(c, seed=3)
    assert list(s.tests) == list(EXPRESSIONS)
    runs = c.runs()
    for e, t in s.tests.items():
        assert len(t) == 200 and len(t.segments) == 1
        a, b = t.segments[0]
        assert any(ra <= a and b <= rb and re == e for ra, rb, re in runs)
        assert not s.train[t.index].any()
    labelled = c.labels != "other"
    held = np.zeros(len(c), dtype=bool)
    for t in s.tests.values():
        held[t.index] = True
    np.testing.assert_array_equal(s.train, labelled & ~held)


def test_test_sequences_cover_the_expression_extremes():
    c = _corpus(LONG)
    s = protocol.split(c, seed=0)
    for e, t in s.tests.items():
        top = c.weights[c.labels == e].max(axis=0)
        run = next((a, b) for a, b, x in c.runs() if x == e and b - a >= 200)
        scores = [
            (c.weights[x : x + 200].max(axis=0) / top).mean()
            for x in range(run[0], run[1] - 199, 5)
        ]
        chosen = (c.weights[t.index].max(axis=0) / top).mean()
        assert chosen >= 0.9 * max(scores) - 1e-12


def test_same_seed_same_split_other_seed_may_differ():
    c = _corpus(LONG)
    a, b = protocol.split(c, seed=1), protocol.split(c, seed=1)
    assert a.tests == b.tests
    others = {protocol.split(c, seed=k).tests["angry"].segments for k in range(10)}
    assert len(others) > 1


def test_short_runs_make_a_test_sequence_of_several_segments():
    c = _corpus(SHORT)
    s = protocol.split(c)
    runs = c.runs()
    for e, t in s.tests.items():
        assert len(t) == 200 and len(t.segments) > 1
        for a, b in t.segments:
            assert any(ra <= a and b <= rb and re == e for ra, rb, re in runs)


def test_an_expression_without_enough_frames_is_named():
    c = _corpus({**LONG, "sad": [4.0]})
    with pytest.raises(ValueError, match=r"'sad' has 8.0 s"):
        protocol.split(c)


def test_rbfn_frames_are_drawn_equally_from_the_training_pool():
    c = _corpus(LONG)
    s = protocol.split(c)
    idx = protocol.rbfn_frames(c, s, seed=4)
    assert len(idx) == 100 and len(set(idx.tolist())) == 100
    assert s.train[idx].all()
    assert all((c.labels[idx] == e).sum() == 20 for e in EXPRESSIONS)
    np.testing.assert_array_equal(idx, protocol.rbfn_frames(c, s, seed=4))
    assert not np.array_equal(idx, protocol.rbfn_frames(c, s, seed=5))
    assert len(protocol.rbfn_frames(c, s, per_expression=60)) == 300
    for method in ("minmax_markers", "minmax_coordinates"):
        assert s.train[protocol.rbfn_frames(c, s, method)].all()
    with pytest.raises(ValueError, match="method must be one of"):
        protocol.rbfn_frames(c, s, "kmeans")
    with pytest.raises(ValueError, match="fewer than per_expression"):
        protocol.rbfn_frames(c, s, per_expression=10_000)


def test_rnn_windows_stay_inside_one_training_run_of_one_expression():
    c = _corpus(LONG)
    s = protocol.split(c)
    w = protocol.rnn_windows(c, s, 150, seed=2)
    assert len(w) == 750 and w.index.shape == (750, 11)
    idx = w.index
    assert s.train[idx].all()
    assert (c.labels[idx] == w.expression[:, None]).all()
    assert (c.dialog[idx] == c.dialog[idx[:, :1]]).all()
    np.testing.assert_array_equal(w.middle, idx[:, 5])
    for e in EXPRESSIONS:
        own = w.start[w.expression == e]
        assert len(set(own.tolist())) == len(own) == 150
    again = protocol.rnn_windows(c, s, 150, seed=2)
    np.testing.assert_array_equal(w.start, again.start)
    with pytest.raises(ValueError, match="odd"):
        protocol.rnn_windows(c, s, 10, steps=4)
    with pytest.raises(ValueError, match="distinct 11-frame windows"):
        protocol.rnn_windows(c, s, 5000)


def test_rnn_windows_at_most_takes_a_short_pool_whole_and_says_so():
    c = _corpus(LONG)
    s = protocol.split(c)
    pool = protocol.window_starts(c, s, 11)
    sizes = sorted(len(pool[e]) for e in EXPRESSIONS)
    ask = (sizes[0] + sizes[-1]) // 2  # more than some pools hold, fewer than others
    with pytest.warns(UserWarning, match="all of them are used") as caught:
        w = protocol.rnn_windows(c, s, ask, seed=3, at_most=True)
    for e in EXPRESSIONS:
        own = w.start[w.expression == e]
        assert len(set(own.tolist())) == len(own) == min(ask, len(pool[e]))
        assert (f"{e!r} has {len(pool[e])}" in str(caught[0].message)) == (len(pool[e]) < ask)


def test_window_starts_are_the_pool_rnn_windows_draws_from():
    c = _corpus(LONG)
    s = protocol.split(c)
    pool = protocol.window_starts(c, s, 21)
    runs = c.runs(s.train)
    for e in EXPRESSIONS:
        lengths = [b - a for a, b, x in runs if x == e]
        assert len(pool[e]) == sum(max(0, n - 20) for n in lengths)
    w = protocol.rnn_windows(c, s, 100, steps=21, seed=1)
    for e in EXPRESSIONS:
        assert set(w.start[w.expression == e].tolist()) <= set(pool[e].tolist())


@pytest.mark.parametrize("stratified", [False, True])
def test_folds_partition_the_items(stratified):
    labels = np.repeat(np.array(EXPRESSIONS), [103, 98, 120, 101, 99])
    parts = protocol.folds(labels, 5, seed=7, stratified=stratified)
    joined = np.concatenate(parts)
    assert len(parts) == 5 and len(joined) == len(labels)
    np.testing.assert_array_equal(np.sort(joined), np.arange(len(labels)))
    sizes = [len(p) for p in parts]
    assert max(sizes) - min(sizes) <= (1 if not stratified else 5)
    if stratified:
        for e in EXPRESSIONS:
            counts = [(labels[p] == e).sum() for p in parts]
            assert max(counts) - min(counts) <= 1
    again = protocol.folds(labels, 5, seed=7, stratified=stratified)
    assert all(np.array_equal(a, b) for a, b in zip(parts, again, strict=True))
    with pytest.raises(ValueError, match="2 <= k"):
        protocol.folds(labels, 1)


def test_random_folds_are_unbalanced_more_often_than_stratified_ones():
    labels = np.repeat(np.array(EXPRESSIONS), 200)

    def spread(stratified: bool) -> int:
        parts = protocol.folds(labels, 5, seed=0, stratified=stratified)
        return max(int(np.ptp([(labels[p] == e).sum() for p in parts])) for e in EXPRESSIONS)

    assert spread(True) == 0 < spread(False)


def test_corpus_checks_its_arrays():
    c = _corpus({"angry": [2.0]})
    with pytest.raises(ValueError, match="weights must have shape"):
        Corpus(c.frames, c.weights[:-1], c.labels, c.dialog, c.names, c.fps)
    with pytest.raises(ValueError, match="'excited'"):
        Corpus(c.frames, c.weights, np.full(len(c), "excited"), c.dialog, c.names, c.fps)


TINY = synth.SessionConfig(
    dialogs=(
        synth.DialogSpec("Ses01F_impro01", "hap"),
        synth.DialogSpec("Ses01F_script01_1", "neu"),
    ),
    quota_s=4.0,
    min_dialog_s=10.0,
    max_dialog_s=14.0,
    long_turns=False,
)


@pytest.fixture(scope="module")
def tiny_root(tmp_path_factory):
    return synth.generate_session(tmp_path_factory.mktemp("tiny"), seed=3, config=TINY)


def test_corpus_from_a_session_cleans_labels_and_solves(tiny_root):
    session = open_session(tiny_root)
    rig = data.book_rig(session)
    corpus = Corpus.from_session(session, rig)
    first = session.dialogs[0]
    n0 = len(first.mocap)
    assert len(corpus) == sum(len(d.mocap) for d in session)
    np.testing.assert_array_equal(corpus.frames[:n0], clean(first.mocap)[0].face)
    np.testing.assert_array_equal(corpus.labels[:n0], first.frame_labels())
    np.testing.assert_array_equal(corpus.weights, solve(corpus.frames, rig))
    assert corpus.names == ("Ses01F_impro01", "Ses01F_script01_1") and corpus.fps == 120.0
    own = Corpus.from_session(session, rig, speaker="actor")
    assert (own.labels != "other").sum() < (corpus.labels != "other").sum()
    with pytest.raises(ValueError, match="speaker must be"):
        Corpus.from_session(session, rig, speaker="F")


def test_book_rig_without_a_calibration_take_uses_neutral_frames(tiny_root, tmp_path):
    real = tmp_path / "real"
    shutil.copytree(tiny_root / "Session1", real / "Session1")
    session = open_session(real)
    assert not data.is_synthetic(real)
    rig = data.book_rig(session)
    neutral = np.concatenate(
        [clean(d.mocap)[0].face[d.frame_labels() == "neutral"] for d in session]
    )
    np.testing.assert_allclose(rig.neutral, np.median(neutral, axis=0))
    assert np.abs(rig.deltas).max() > 0
    with pytest.raises(ValueError, match="is labelled neutral"):
        data.book_rig(Session(real, ()))
