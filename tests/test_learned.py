"""The book's learned retargeters on another face's capture (``retarget rbfn|rnn``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget_lib import protocol, results, store
from retarget_lib.corpus import book_data
from retarget_lib.learned import learned_weights, onto_actor
from retarget_lib.rnn import RNNConfig


def test_onto_actor_moves_turns_and_scales_a_face_onto_another():
    rng = np.random.default_rng(0)
    actor = rng.normal(0.0, 40.0, size=(53, 3))
    frames = actor + rng.normal(0.0, 2.0, size=(10, 53, 3))
    np.testing.assert_allclose(onto_actor(frames, actor, actor), frames)
    bigger = 2.0 * actor + 7.0  # a face twice the size, elsewhere
    moved = onto_actor(2.0 * frames + 7.0, bigger, actor)
    np.testing.assert_allclose(moved, frames, atol=1e-9)
    turn = Rotation.from_euler("zx", [150.0, -70.0], degrees=True).as_matrix()
    turned = onto_actor(2.0 * frames @ turn.T + 7.0, 2.0 * actor @ turn.T + 7.0, actor)
    np.testing.assert_allclose(turned, frames, atol=1e-9)  # turned back onto the actor's frame
    with pytest.raises(ValueError, match=r"onto_actor: frames \(T, 53, 3\)"):
        onto_actor(frames[:, :50], actor, actor)


@pytest.mark.slow
def test_the_rbfn_gives_a_larger_face_the_weights_of_the_actor_it_learned():
    run = book_data()
    frames = run.corpus.frames[:600]
    rbfn, _, _ = results.thesis_rbfn(run, protocol.split(run.corpus, seed=0))
    expected = np.clip(rbfn.predict(frames), 0.0, 1.0)
    neutral = run.rig.neutral
    np.testing.assert_allclose(learned_weights("rbfn", frames, neutral), expected, atol=1e-9)
    larger = 1.2 * frames + 3.0  # the same expressions on a face 1.2 times the size, elsewhere
    got = learned_weights("rbfn", larger, 1.2 * neutral + 3.0)
    np.testing.assert_allclose(got, expected, atol=1e-9)
    with pytest.raises(ValueError, match="method must be one of"):
        learned_weights("svm", frames, neutral)


@pytest.mark.slow
def test_the_rnn_answers_every_frame_holding_the_edges(tmp_path, monkeypatch):
    monkeypatch.setenv("RETARGET_CACHE", str(tmp_path))
    run = book_data()
    frames = run.corpus.frames[:400]
    small = RNNConfig(blendshapes=("smile", "mouth_open"), direction="blstm", hidden=50,
                      first_iterations=200, second_iterations=50)  # fmt: skip
    lines: list[str] = []
    with pytest.warns(store.StoreMissWarning, match="trained here"):
        w = learned_weights("rnn", frames, run.rig.neutral, config=small, note=lines.append)
    assert w.shape == (400, 14) and np.isfinite(w).all() and 0 <= w.min() and w.max() <= 1
    before, after = small.margins
    np.testing.assert_array_equal(w[:before], np.repeat(w[before : before + 1], before, axis=0))
    np.testing.assert_array_equal(w[-after:], np.repeat(w[-after - 1 : -after], after, axis=0))
    assert lines and "book's session" in lines[0]
