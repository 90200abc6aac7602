"""The book's learned retargeters applied to a capture of another face (``retarget rbfn|rnn``).

The RBFN and the final RNN learn a map from one actor's markers to weights:
they are trained on the book's session (:func:`retarget_lib.corpus.book_data`)
and know nothing of another face. A capture of someone else is therefore
first moved onto the training actor's face (:func:`onto_actor`): each frame's
displacement from the capture's own neutral frame, turned into the training
actor's frame and scaled by the ratio of the two faces' sizes
(:func:`retarget_lib.align.fit`), is added to the training actor's neutral
(the rig's). The
RBFN chapter's cross-actor exercise measures why this matters: trained on
one actor and shown another's frames as they are, the RBFN's cost is five
times what it is once the rest faces are aligned.

:func:`learned_weights` then runs either method:

* ``rbfn``: the RBFN of section 6 (:func:`retarget_lib.results.thesis_rbfn`),
  fitted in about a second;
* ``rnn``: the final RNN of section 5.3.9 (:data:`retarget_lib.thesis.BEST_SETUP`),
  read from the local cache or trained again (about a minute on two cores),
  its raw output post-processed as section 4.2 prescribes. The first and last
  frames, which lack the neighbours the network reads, hold the nearest
  predicted frame's weights.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .align import Alignment, fit
from .markers import BLENDSHAPES

if TYPE_CHECKING:
    from .rnn import RNNConfig

LEARNED = ("rbfn", "rnn")
"""The methods :func:`learned_weights` runs."""

_CHUNK = 4096  # frames per step of the progress bar


def onto_actor(
    frames: np.ndarray,
    neutral: np.ndarray,
    actor_neutral: np.ndarray,
    alignment: Alignment | None = None,
) -> np.ndarray:
    """``frames (T, 53, 3)`` of one face, moved onto another whose rest face is ``actor_neutral``.

    ``actor_neutral + scale * (frames - neutral) @ rotation.T``: each frame's
    displacement from the capture's own rest frame ``neutral`` ``(53, 3)``,
    turned into the actor's frame and sized to the actor's face by the
    :func:`~retarget_lib.align.fit` of ``neutral`` onto ``actor_neutral``
    (or by ``alignment``, a fit already made).
    """
    frames = np.asarray(frames, dtype=np.float64)
    neutral = np.asarray(neutral, dtype=np.float64)
    actor_neutral = np.asarray(actor_neutral, dtype=np.float64)
    if neutral.shape != actor_neutral.shape or frames.shape[1:] != neutral.shape:
        raise ValueError(
            f"onto_actor: frames (T, 53, 3) and two neutrals (53, 3) expected, got "
            f"{frames.shape}, {neutral.shape} and {actor_neutral.shape}"
        )
    frame = (
        fit(neutral, actor_neutral, onto="the actor's rest face")
        if alignment is None
        else alignment
    )
    return actor_neutral + frame.moves(frames - neutral)


def _hold_edges(weights: np.ndarray) -> np.ndarray:
    """``weights`` with NaN rows before the first and after the last answered row set to those rows."""
    answered = np.flatnonzero(~np.isnan(weights).any(axis=1))
    if len(answered) == 0:
        raise ValueError("the capture is shorter than the frames the network reads around each one")
    out = weights.copy()
    out[: answered[0]] = out[answered[0]]
    out[answered[-1] + 1 :] = out[answered[-1]]
    return out


def actor_alignment(neutral: np.ndarray) -> Alignment:
    """The fit of a capture's rest frame ``neutral (53, 3)`` onto the rest face of the book's actor.

    The actor is the one the learned methods train on (the rig of
    :func:`retarget_lib.corpus.book_data`, built on first use).
    """
    from .corpus import book_data

    return fit(neutral, book_data().rig.neutral, onto="the training actor's rest face")


def learned_weights(
    method: str,
    frames: np.ndarray,
    neutral: np.ndarray,
    *,
    progress: bool = False,
    note: Callable[[str], None] | None = None,
    config: RNNConfig | None = None,
    alignment: Alignment | None = None,
) -> np.ndarray:
    """Weights ``(T, 14)`` in [0, 1] of ``method`` (``rbfn`` or ``rnn``) for a capture's cleaned frames.

    ``neutral`` is the capture's rest frame ``(53, 3)``; the frames are moved
    onto the training actor's face first (:func:`onto_actor`, by
    ``alignment``, by default the fit of ``neutral`` onto that face). ``progress``
    shows a tqdm bar over the frames; ``note`` receives a line per stage.
    ``config`` replaces the RNN's setup (default :data:`retarget_lib.thesis.BEST_SETUP`).
    """
    from tqdm.auto import tqdm

    from . import protocol, results, thesis
    from .corpus import book_data
    from .experiments import final_retargeter
    from .rnn import RNNConfig as Config
    from .rnn import postprocess

    if method not in LEARNED:
        raise ValueError(f"method must be one of {LEARNED}, got {method!r}")
    say = note or (lambda _: None)
    say("reading the book's session (built on first use, about 30 s)")
    run = book_data()
    moved = onto_actor(frames, neutral, run.rig.neutral, alignment)
    if method == "rbfn":
        rbfn, rows, fit_s = results.thesis_rbfn(run, protocol.split(run.corpus, seed=0))
        say(f"RBFN fitted to {len(rows)} frames of the book's session in {fit_s:.1f} s")
        out = np.empty((len(moved), len(BLENDSHAPES)))
        with tqdm(total=len(moved), unit="frame", disable=not progress, desc="rbfn") as bar:
            for lo in range(0, len(moved), _CHUNK):
                out[lo : lo + _CHUNK] = rbfn.predict(moved[lo : lo + _CHUNK])  # clipped to [0, 1]
                bar.update(min(_CHUNK, len(moved) - lo))
        return out
    setup = Config(**thesis.BEST_SETUP) if config is None else config
    final = final_retargeter(setup, run_data=run, progress=progress)
    network = final.retargeter
    before, after = network.config.margins
    raw = np.full((len(moved), len(BLENDSHAPES)), np.nan)
    middles = np.arange(before, len(moved) - after)
    with tqdm(total=len(middles), unit="frame", disable=not progress, desc="rnn") as bar:
        for lo in range(0, len(middles), _CHUNK):
            part = middles[lo : lo + _CHUNK]
            raw[part] = network.predict_windows(moved, part)
            bar.update(len(part))
    return _hold_edges(postprocess(raw))
