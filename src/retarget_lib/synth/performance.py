"""Performances: dialog plans, labelled turns and the procedural actor's weights over time.

Dialogs of labelled turns (IEMOCAP consensus codes) drive the 14 weights:
expression episodes typical of each label with smooth ramps, syllable-rate
mouth motion during F's own turns only, blinks of both eyes (the second eye a
frame or two late, some incomplete), brow flashes while speaking and a damped
"listening" face during M's turns. Weights rest at exactly 0 much of the time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..iemocap import Turn
from ..markers import BLENDSHAPES
from .episodes import FPS, EpisodeTiming, blinks, episode, ramp_envelope, stamp_max

DEFAULT_SEED = 0

# IEMOCAP's codes for the five expressions, in the order of markers.EXPRESSIONS.
EXPRESSION_CODES: tuple[str, ...] = ("ang", "fru", "hap", "neu", "sad")

_B = {name: i for i, name in enumerate(BLENDSHAPES)}


# Label probabilities of each dialog theme. Consecutive turns repeat the
# previous label with probability _P_SAME, so a theme gives runs of one label.
_THEMES: dict[str, dict[str, float]] = {
    "ang": {"ang": 0.8, "fru": 0.1, "neu": 0.04, "xxx": 0.06},
    "fru": {"fru": 0.8, "ang": 0.07, "neu": 0.05, "sad": 0.02, "xxx": 0.06},
    "hap": {"hap": 0.8, "exc": 0.06, "neu": 0.05, "sur": 0.03, "xxx": 0.06},
    "neu": {"neu": 0.8, "hap": 0.04, "sad": 0.04, "fru": 0.03, "oth": 0.03, "xxx": 0.06},
    "sad": {"sad": 0.8, "neu": 0.07, "fru": 0.05, "oth": 0.02, "xxx": 0.06},
    "mixed": {"neu": 0.2, "hap": 0.14, "sad": 0.14, "ang": 0.14, "fru": 0.16, "exc": 0.06,
              "sur": 0.04, "oth": 0.03, "xxx": 0.09},
}  # fmt: skip
_P_SAME = 0.55

# Expression episodes per label: (blendshapes moved together, chance per episode,
# lowest and highest amplitude). Paired shapes get a slight left/right difference.
_SQUINT = ("left_eye_squint", "right_eye_squint")
_BROWS = ("left_brow_up", "right_brow_up")
_CLOSED = ("left_eye_closed", "right_eye_closed")
_PROFILES: dict[str, tuple[tuple[tuple[str, ...], float, float, float], ...]] = {
    "hap": ((("smile",), 0.8, 0.4, 1.0), (("mouth_smile",), 0.6, 0.3, 0.9),
            (_SQUINT, 0.5, 0.2, 0.7), (_BROWS, 0.2, 0.1, 0.4)),
    "exc": ((("smile",), 0.85, 0.5, 1.0), (("mouth_smile",), 0.5, 0.3, 0.9),
            (("surprised",), 0.3, 0.2, 0.6), (_BROWS, 0.4, 0.2, 0.6), (_SQUINT, 0.4, 0.2, 0.6)),
    "ang": ((("angry",), 0.85, 0.4, 1.0), (("frown",), 0.5, 0.3, 0.8),
            (_SQUINT, 0.5, 0.3, 0.7), (("mouth_narrow",), 0.3, 0.2, 0.5)),
    "fru": ((("frown",), 0.8, 0.3, 0.8), (("mouth_narrow",), 0.5, 0.2, 0.6),
            (("angry",), 0.4, 0.1, 0.4), (("mouth_frown",), 0.3, 0.1, 0.4)),
    "sad": ((("mouth_frown",), 0.8, 0.3, 0.9), (("frown",), 0.5, 0.2, 0.6),
            (_CLOSED, 0.4, 0.15, 0.35), (_BROWS, 0.25, 0.1, 0.3)),
    "neu": ((("mouth_smile",), 0.15, 0.05, 0.25), (_BROWS, 0.15, 0.05, 0.3),
            (("frown",), 0.1, 0.05, 0.2)),
    "sur": ((("surprised",), 0.85, 0.5, 1.0), (_BROWS, 0.4, 0.2, 0.6),
            (("mouth_open",), 0.3, 0.1, 0.3)),
    "oth": ((("frown",), 0.3, 0.1, 0.4), (("mouth_smile",), 0.3, 0.1, 0.4),
            (_BROWS, 0.3, 0.1, 0.4), (("mouth_narrow",), 0.2, 0.1, 0.3)),
    "xxx": ((("frown",), 0.35, 0.1, 0.5), (("smile",), 0.25, 0.1, 0.5),
            (("mouth_frown",), 0.25, 0.1, 0.4), (_SQUINT, 0.2, 0.1, 0.4)),
}  # fmt: skip
# Episodes per second of turn: high for the marked emotions, low for neutral.
_EPISODE_RATE = {"neu": 0.12, "oth": 0.15, "xxx": 0.2}
# Episodes last 1.5-6 s, start up to 0.8 s before the turn's end and hold up to 0.5 s past it
# (the scanned actor's are shorter: synth.controls).
_TIMING = EpisodeTiming(length_s=(1.5, 6.0), latest_s=0.8, overrun_s=0.5)
_LOUDNESS = {"ang": 1.25, "exc": 1.3, "hap": 1.1, "sur": 1.15, "fru": 1.1, "sad": 0.7}

# Evaluator vocabulary and typical (valence, arousal, dominance) on IEMOCAP's 1-5 scales.
_CATEGORY = {"neu": "Neutral", "hap": "Happiness", "sad": "Sadness", "ang": "Anger",
             "exc": "Excited", "fru": "Frustration", "fea": "Fear", "sur": "Surprise",
             "dis": "Disgust", "oth": "Other"}  # fmt: skip
_VAD = {"neu": (3.0, 2.5, 3.0), "hap": (4.0, 3.0, 3.0), "exc": (4.0, 4.0, 3.5),
        "sad": (2.0, 2.0, 2.0), "ang": (1.5, 4.0, 4.0), "fru": (2.0, 3.5, 3.5),
        "sur": (3.5, 4.0, 3.0), "oth": (3.0, 3.0, 3.0), "xxx": (2.5, 3.0, 3.0)}  # fmt: skip


@dataclass(frozen=True)
class PlannedTurn:
    """One turn of a dialog plan: who speaks when, with which label and intensity (0-1)."""

    start: float
    end: float
    speaker: str
    label: str
    intensity: float
    name: str


@dataclass(frozen=True)
class DialogPlan:
    """A dialog's name, theme, length in seconds and turns, before any frame is simulated."""

    name: str
    theme: str
    duration: float
    turns: tuple[PlannedTurn, ...]


@dataclass(frozen=True)
class DialogSpec:
    """A dialog of a session configuration: its name and emotional theme."""

    name: str
    theme: str


@dataclass(frozen=True)
class SessionConfig:
    """How big a generated session is.

    Each dialog adds turns until its theme's label has ``quota_s`` seconds in
    the whole session so far (and the dialog is at least ``min_dialog_s``
    long), or until ``max_dialog_s``. With ``long_turns`` each dialog whose
    theme is one of the five expressions gets one turn of F, 25-30 s long,
    labelled with the theme: room for a 20 s test sequence inside one turn.
    """

    dialogs: tuple[DialogSpec, ...]
    quota_s: float = 185.0
    min_dialog_s: float = 120.0
    max_dialog_s: float = 420.0
    long_turns: bool = True


DEFAULT_CONFIG = SessionConfig(
    dialogs=(
        DialogSpec("Ses01F_impro01", "fru"),
        DialogSpec("Ses01F_impro02", "sad"),
        DialogSpec("Ses01F_impro03", "hap"),
        DialogSpec("Ses01F_impro04", "ang"),
        DialogSpec("Ses01F_script01_1", "neu"),
    )
)
"""The book's default session: five themed dialogs, each expression >= 185 s of labelled turns."""


def dialog_rng(seed: int, dialog: int, stream: int) -> np.random.Generator:
    """One independent stream per (seed, dialog, purpose): 0 plan, 1 performance, 2 faults."""
    return np.random.default_rng([seed, dialog, stream])


def plan_dialog(
    name: str,
    theme: str,
    rng: np.random.Generator,
    max_s: float,
    long_label: str | None = None,
    done: Callable[[dict[str, float], float], bool] | None = None,
) -> DialogPlan:
    """Plan the turns of one dialog.

    Turns alternate between F and M (now and then one speaker goes on after a
    pause), 1-14 s long (median 3.5 s), with 0.1-1 s gaps and occasional
    longer pauses. Turns are added until the next would end after ``max_s``,
    or until ``done(label_seconds, t)`` is true. ``long_label`` puts one
    25-30 s turn of F with that label 20 s or more into the dialog.
    """
    probs = _THEMES[theme]
    labels, p = list(probs), np.array(list(probs.values()))
    t = round(float(rng.uniform(0.5, 2.0)), 4)
    speaker = "F" if rng.random() < 0.5 else "M"
    label = labels[rng.choice(len(labels), p=p / p.sum())]
    counters = {"F": 0, "M": 0}
    seconds: dict[str, float] = {}
    turns: list[PlannedTurn] = []
    while True:
        if turns and rng.random() >= _P_SAME:
            label = labels[rng.choice(len(labels), p=p / p.sum())]
        dur = float(np.clip(rng.lognormal(np.log(3.5), 0.55), 1.0, 14.0))
        intensity = float(rng.uniform(0.55, 1.0))
        this_label, is_long = label, False
        if long_label is not None and speaker == "F" and t >= 20.0 and t + 31.0 < max_s:
            this_label, is_long, long_label = long_label, True, None
            dur, intensity = float(rng.uniform(25.0, 30.0)), 1.0
        end = round(t + dur, 4)
        stop = done is not None and long_label is None and not is_long and done(seconds, t)
        if end > max_s - 0.5 or stop:
            break
        turn_name = f"{name}_{speaker}{counters[speaker]:03d}"
        counters[speaker] += 1
        turns.append(PlannedTurn(t, end, speaker, this_label, intensity, turn_name))
        seconds[this_label] = seconds.get(this_label, 0.0) + end - t
        gap = rng.uniform(2.0, 4.0) if rng.random() < 0.07 else rng.uniform(0.1, 1.0)
        t = round(end + float(gap), 4)
        if rng.random() < 0.9:
            speaker = "M" if speaker == "F" else "F"
    duration = turns[-1].end + float(rng.uniform(1.0, 2.5)) if turns else max_s
    return DialogPlan(name, theme, min(max(duration, 1.0), max_s), tuple(turns))


def session_plan(
    seed: int = DEFAULT_SEED, config: SessionConfig = DEFAULT_CONFIG
) -> list[DialogPlan]:
    """The dialog plans of a session (cheap: no frames are simulated)."""
    totals: dict[str, float] = {}
    plans = []
    for k, spec in enumerate(config.dialogs):

        def done(seconds: dict[str, float], t: float, theme: str = spec.theme) -> bool:
            have = totals.get(theme, 0.0) + seconds.get(theme, 0.0)
            return t >= config.min_dialog_s and have >= config.quota_s

        long_label = spec.theme if config.long_turns and spec.theme in EXPRESSION_CODES else None
        rng = dialog_rng(seed, k, 0)
        plan = plan_dialog(spec.name, spec.theme, rng, config.max_dialog_s, long_label, done)
        plans.append(plan)
        for turn in plan.turns:
            totals[turn.label] = totals.get(turn.label, 0.0) + turn.end - turn.start
    return plans


def _episodes(
    layer: np.ndarray,
    i0: int,
    i1: int,
    label: str,
    strength: float,
    rng: np.random.Generator,
    strong: bool = False,
) -> None:
    """Expression of ``label`` between frames i0 and i1 (ramps may spill over the ends).

    A faint tone of the label's main shapes lasts the whole turn (not for
    neutral); episodes of the label's typical shapes ride on it.
    """
    profile = _PROFILES.get(label, _PROFILES["oth"])
    seconds = (i1 - i0) / FPS
    rate = _EPISODE_RATE.get(label, 0.6) * strength
    if label not in _EPISODE_RATE:
        n_on, n_off = int(0.4 * FPS), int(0.6 * FPS)
        env = ramp_envelope(n_on, max(i1 - i0 - n_on, 1), n_off)
        for shapes, chance, lo, hi in profile:
            if chance >= 0.5:
                for shape in shapes:
                    amp = 0.35 * strength * rng.uniform(lo, hi)
                    stamp_max(layer, _B[shape], i0 - n_on // 2, amp * env)
    n = 1 + rng.poisson(rate * seconds) if rate > 0 else 0
    for e in range(n):
        start, env = episode(rng, i0, i1, _TIMING)
        for shapes, chance, lo, hi in profile:
            # A strong turn opens with its label's main shapes at their extremes.
            full = strong and e == 0 and chance >= 0.5
            if not full and rng.random() >= chance:
                continue
            amp = hi if full else rng.uniform(lo, hi) * strength
            lean = rng.uniform(0.85, 1.0, len(shapes))
            lean[rng.integers(len(shapes))] = 1.0
            for shape, side in zip(shapes, lean, strict=True):
                stamp_max(layer, _B[shape], start, amp * side * env)


def _speech(
    weights: np.ndarray, i0: int, i1: int, loudness: float, rng: np.random.Generator
) -> None:
    """Add syllable-rate jaw and lip motion between frames i0 and i1.

    Each syllable is one jaw cycle of 1/4-1/6 s shaped sin^2, with its own
    amplitude; a quarter of them also round the lips (mouth_narrow). Phrases
    of 3-14 syllables are separated by 1-3 silent cycles where the mouth rests.
    """
    seconds = (i1 - i0) / FPS
    n = int(seconds * 6.5) + 4
    dur = 1.0 / rng.uniform(4.0, 6.0, n)
    edges = np.concatenate([[0.1], 0.1 + np.cumsum(dur)])
    m = int(np.searchsorted(edges, seconds - 0.1, side="right")) - 1  # whole cycles in the turn
    if m <= 0:
        return
    amp = np.minimum(rng.uniform(0.06, 0.28, m) * loudness, 0.5)
    narrow = np.where(rng.random(m) < 0.25, rng.uniform(0.15, 0.45, m), 0.0)
    k = int(rng.integers(0, 2))
    while k < m:
        k += int(rng.integers(3, 15))
        pause = int(rng.integers(1, 4))
        amp[k : k + pause] = 0.0
        narrow[k : k + pause] = 0.0
        k += pause
    t = np.arange(i1 - i0) / FPS
    c = np.searchsorted(edges, t, side="right") - 1
    inside = (c >= 0) & (c < m)
    c = c[inside]
    pulse = np.sin(np.pi * (t[inside] - edges[c]) / dur[c]) ** 2
    frames = np.flatnonzero(inside) + i0
    weights[frames, _B["mouth_open"]] += amp[c] * pulse
    weights[frames, _B["mouth_narrow"]] += narrow[c] * pulse


_SURPRISE_RATE = 0.03  # brief surprise reactions per second of any turn (about 2 a minute)


def _surprise(layer: np.ndarray, i0: int, i1: int, rng: np.random.Generator) -> None:
    """Brief surprise reactions between frames i0 and i1, whatever the turn's label.

    Real dialogs are full of short raised-brow, widened-eye moments that no
    turn label describes; without them the ``surprised`` shape would only move
    in the rare turns labelled ``sur``.
    """
    for t in i0 + rng.uniform(0, max(i1 - i0, 1), rng.poisson(_SURPRISE_RATE * (i1 - i0) / FPS)):
        on, hold, off = (int(rng.uniform(*r) * FPS) for r in ((0.2, 0.35), (0.2, 0.8), (0.3, 0.6)))
        env = ramp_envelope(on, hold, off)
        amp = rng.uniform(0.3, 0.9)
        stamp_max(layer, _B["surprised"], int(t), amp * env)
        for brow in _BROWS:
            stamp_max(layer, _B[brow], int(t), 0.5 * amp * rng.uniform(0.85, 1.0) * env)


def performance_weights(plan: DialogPlan, rng: np.random.Generator) -> np.ndarray:
    """The actor F's true blendshape weights ``(T, 14)`` in [0, 1] for a dialog plan.

    F shows the label of her own turns (with speech and brow flashes); while M
    speaks she listens, showing her own last mood at about half the intensity
    and with the mouth nearly still; between turns the face relaxes to exactly 0.
    """
    n_frames = round(plan.duration * FPS)
    emotion = np.zeros((n_frames, len(BLENDSHAPES)))
    speech = np.zeros((n_frames, len(BLENDSHAPES)))
    flashes = np.zeros((n_frames, 2))  # left, right brow
    mood = plan.theme if plan.theme in _PROFILES else "neu"
    for turn in plan.turns:
        i0, i1 = int(turn.start * FPS), min(int(turn.end * FPS), n_frames)
        if turn.speaker == "F":
            mood = turn.label
            strong = turn.end - turn.start >= 24.0
            _episodes(emotion, i0, i1, turn.label, turn.intensity, rng, strong)
            _surprise(emotion, i0, i1, rng)
            _speech(speech, i0, i1, _LOUDNESS.get(turn.label, 1.0), rng)
            # Brow flashes stress words: about one every 5-6 s of speech, 0.3-0.8 s long.
            for t in i0 + rng.uniform(0, i1 - i0, rng.poisson(0.18 * (i1 - i0) / FPS)):
                on, hold, off = (
                    int(rng.uniform(*r) * FPS) for r in ((0.1, 0.2), (0.05, 0.3), (0.15, 0.3))
                )
                env = ramp_envelope(on, hold, off)
                amp = rng.uniform(0.25, 0.6)
                stamp_max(flashes, 0, int(t), amp * env)
                stamp_max(flashes, 1, int(t), amp * rng.uniform(0.8, 1.0) * env)
        else:
            _episodes(emotion, i0, i1, mood, 0.6 * turn.intensity, rng)
            _surprise(emotion, i0, i1, rng)
            if rng.random() < 0.3:  # a short back-channel "mm-hm"
                j = i0 + int(rng.uniform(0, max(i1 - i0 - 60, 1)))
                _speech(speech, j, j + 60, 0.3, rng)
    eyes = emotion[:, [_B["left_eye_closed"], _B["right_eye_closed"]]]
    blinks(eyes, rng)
    w = emotion + speech
    w[:, [_B["left_eye_closed"], _B["right_eye_closed"]]] = eyes
    brows = [_B["left_brow_up"], _B["right_brow_up"]]
    w[:, brows] = np.maximum(w[:, brows], flashes)
    return np.clip(w, 0.0, 1.0)


def _evaluations(
    label: str, rng: np.random.Generator
) -> tuple[float, float, float, tuple[str, ...]]:
    """(valence, arousal, dominance) and evaluator lines for a turn with consensus ``label``."""
    cats = list(_CATEGORY.values())
    if label == "xxx":  # no majority: three different opinions
        said = [cats[i] for i in rng.choice(len(cats), 3, replace=False)]
    else:
        said = [_CATEGORY[label]] * 3
        if rng.random() < 0.5:
            said[2] = cats[int(rng.integers(len(cats)))]
    evaluators = sorted(rng.choice([1, 2, 3, 4, 5], 3, replace=False).tolist())
    votes = [f"C-E{e}:\t{c};\t()" for e, c in zip(evaluators, said, strict=True)]
    ratings = np.round(np.array(_VAD[label]) + rng.normal(0, 0.6, (2, 3)))
    ratings = np.clip(ratings, 1, 5).astype(int)
    raters = sorted(rng.choice([1, 2, 3, 4], 2, replace=False).tolist())
    for e, (v, a, d) in zip(raters, ratings, strict=True):
        votes.append(f"A-E{e}:\tval {v}; act {a}; dom  {d};\t()")
    vad = ratings.mean(axis=0)
    return float(vad[0]), float(vad[1]), float(vad[2]), tuple(votes)


def plan_turns(plan: DialogPlan, rng: np.random.Generator) -> list[Turn]:
    """The plan's turns as :class:`~retarget_lib.iemocap.Turn` records with evaluator votes."""
    out = []
    for t in plan.turns:
        v, a, d, votes = _evaluations(t.label, rng)
        out.append(Turn(t.start, t.end, t.name, t.label, v, a, d, votes))
    return out
