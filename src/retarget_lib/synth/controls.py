"""Performances of the scanned actor: dialogs with IEMOCAP's statistics, and 53 control curves.

Two parts:

1. **Dialog plans with IEMOCAP's statistics** (:func:`plan_iemocap_dialog`).
   Turn lengths are log-normal with IEMOCAP's mean and spread (4.5 s, sd
   3.0 s; at most 34 s). Each turn's consensus label is drawn so that, over
   many dialogs, the label shares are IEMOCAP's (:data:`IEMOCAP_LABEL_SHARES`,
   a quarter ``xxx``); within a dialog, labels cluster around the dialog's
   theme as in IEMOCAP's improvisations, and a turn repeats the previous
   turn's label half the time (neither changes the long-run shares).
2. **Control curves** (:func:`performance_controls`). The plan drives the 53
   ARKit-style controls of :mod:`retarget_lib.facekit`:

   * speech (the actor's own turns): syllables at 4-6 per second, each a
     consonant viseme then a vowel viseme (jaw, funnel, pucker, close, roll,
     stretch, press, ...), keyframed and smoothed so neighbours blend
     (coarticulation), in phrases separated by pauses;
   * emotions: episodes of the combinations of controls that express each
     label (a Duchenne smile is lip corners up with cheeks and lids
     squinting; anger is lowered brows, tightened lids, a wrinkled nose and
     pressed lips; ...); ``xxx`` turns mix two labels;
   * blinks (both eyes, the second a frame or two late, some incomplete),
     brow flashes on stressed words, gaze shifts, and a slow restless drift
     of the lips and jaw;
   * listening during the partner's turns: the actor's own mood at half
     strength, with short back-channel murmurs;
   * a style of each actor (:class:`ActorStyle`): gains per control,
     left/right asymmetry, how much they articulate, blink and move their brows.

Nothing here is tuned to a thesis result: the numbers are judgement about
faces, and IEMOCAP's published statistics where they exist.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..facekit import ARKIT_NAMES, CONTROL
from .episodes import FPS, EpisodeTiming, blinks, episode, ramp_envelope, stamp_max
from .performance import DialogPlan, PlannedTurn

IEMOCAP_LABEL_SHARES: dict[str, float] = {
    "xxx": 0.250, "fru": 0.184, "neu": 0.170, "ang": 0.110, "sad": 0.108,
    "exc": 0.104, "hap": 0.059, "sur": 0.011, "oth": 0.004,
}  # fmt: skip
"""Shares of IEMOCAP's utterances per consensus label (``oth`` collects fea, dis and oth)."""

TURN_MEAN_S, TURN_SD_S, TURN_MAX_S = 4.5, 3.0, 34.0
"""IEMOCAP's turn lengths: mean, standard deviation and about the longest (seconds)."""
_TURN_MIN_S = 0.6
_THEME_PULL = 0.4  # chance that a fresh label is the dialog's theme
_P_REPEAT = 0.5  # chance that a turn repeats the previous turn's label

N = len(ARKIT_NAMES)


def _label_draw() -> tuple[list[str], np.ndarray, list[str], np.ndarray]:
    """Labels, the shares of a non-theme draw, themes and their chances (mixing back to the shares)."""
    labels = list(IEMOCAP_LABEL_SHARES)
    p = np.array(list(IEMOCAP_LABEL_SHARES.values()))
    p = p / p.sum()
    themes = [lab for lab in labels if lab != "xxx"]
    q = np.array([p[labels.index(t)] for t in themes])
    q = q / q.sum()
    rest = p.copy()
    for t, qt in zip(themes, q, strict=True):
        rest[labels.index(t)] -= _THEME_PULL * qt
    return labels, rest / (1.0 - _THEME_PULL), themes, q


def plan_iemocap_dialog(
    name: str, rng: np.random.Generator, duration_s: float, speaker: str = "F"
) -> DialogPlan:
    """Plan a dialog of about ``duration_s`` seconds with IEMOCAP's turn and label statistics.

    ``speaker`` is the marker-wearing actor's letter; the partner is the other one.
    """
    labels, rest, themes, q = _label_draw()
    theme = themes[rng.choice(len(themes), p=q)]
    sigma = np.sqrt(np.log1p((TURN_SD_S / TURN_MEAN_S) ** 2))
    mu = np.log(TURN_MEAN_S) - sigma**2 / 2
    partner = "M" if speaker == "F" else "F"
    who = speaker if rng.random() < 0.5 else partner
    t = round(float(rng.uniform(0.5, 2.0)), 4)
    counters = {speaker: 0, partner: 0}
    label = ""
    turns: list[PlannedTurn] = []
    while True:
        if not turns or rng.random() >= _P_REPEAT:
            label = theme if rng.random() < _THEME_PULL else labels[rng.choice(len(labels), p=rest)]
        dur = float(np.clip(rng.lognormal(mu, sigma), _TURN_MIN_S, TURN_MAX_S))
        end = round(t + dur, 4)
        if end > duration_s - 0.5:
            break
        turns.append(
            PlannedTurn(t, end, who, label, float(rng.uniform(0.5, 1.0)),
                        f"{name}_{who}{counters[who]:03d}")
        )  # fmt: skip
        counters[who] += 1
        gap = rng.uniform(1.5, 4.0) if rng.random() < 0.08 else rng.uniform(0.05, 0.8)
        t = round(end + float(gap), 4)
        if rng.random() < 0.9:
            who = partner if who == speaker else speaker
    end = turns[-1].end + float(rng.uniform(1.0, 2.5)) if turns else duration_s
    return DialogPlan(name, theme, min(end, duration_s), tuple(turns))


# ---------------------------------------------------------------------------
# Actors' styles
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ActorStyle:
    """How one actor moves: per-control gains (asymmetry included) and a few habits."""

    gain: np.ndarray  # (53,) multiplies every control
    articulation: float  # scales the speech visemes
    expressivity: float  # scales the emotion episodes
    blink_gap_s: float  # mean time between blinks
    brow_flash_rate: float  # brow flashes per second of speech
    gaze_shift_s: float  # mean time between gaze shifts

    @classmethod
    def draw(cls, rng: np.random.Generator) -> ActorStyle:
        """A random style: gains log-normal (sd 0.2), each left/right pair 0-15 % apart."""
        gain = np.exp(rng.normal(0.0, 0.2, N))
        lateral = rng.normal(0.0, 0.06)  # a side the actor favours overall
        for i, name in enumerate(ARKIT_NAMES):
            if name.endswith("_L"):
                j = CONTROL[name[:-2] + "_R"]
                gain[j] = gain[i]
                tilt = np.exp(lateral + rng.normal(0.0, 0.05))
                gain[i] *= np.sqrt(tilt)
                gain[j] /= np.sqrt(tilt)
        return cls(
            gain=gain,
            articulation=float(rng.uniform(0.75, 1.25)),
            expressivity=float(rng.uniform(0.75, 1.2)),
            blink_gap_s=float(rng.uniform(2.8, 4.5)),
            brow_flash_rate=float(rng.uniform(0.08, 0.3)),
            gaze_shift_s=float(rng.uniform(1.0, 2.5)),
        )


# ---------------------------------------------------------------------------
# Speech: visemes
# ---------------------------------------------------------------------------


def _c(**controls: float) -> np.ndarray:
    """A (53,) control vector; ``_L``/``_R`` pairs are given once by their stem with ``2`` appended."""
    v = np.zeros(N)
    for name, w in controls.items():
        if name.endswith("2"):
            v[CONTROL[name[:-1] + "_L"]] = w
            v[CONTROL[name[:-1] + "_R"]] = w
        else:
            v[CONTROL[name]] = w
    return v


VOWELS: dict[str, np.ndarray] = {
    "aa": _c(jawOpen=0.5, mouthLowerDown2=0.3, mouthUpperUp2=0.1),
    "eh": _c(jawOpen=0.3, mouthStretch2=0.3, mouthLowerDown2=0.2),
    "iy": _c(jawOpen=0.12, mouthStretch2=0.4, mouthSmile2=0.12),
    "ow": _c(jawOpen=0.3, mouthFunnel=0.55, mouthPucker=0.25),
    "uw": _c(jawOpen=0.1, mouthPucker=0.65, mouthFunnel=0.3),
    "ah": _c(jawOpen=0.25, mouthLowerDown2=0.1),
}
"""Vowel visemes (about the mouth's shape at the vowel's middle)."""

CONSONANTS: dict[str, np.ndarray] = {
    "pbm": _c(jawOpen=0.06, mouthClose=0.06, mouthPress2=0.45, mouthRollUpper=0.1),
    "fv": _c(jawOpen=0.08, mouthRollLower=0.5, mouthUpperUp2=0.2),
    "sh": _c(jawOpen=0.1, mouthFunnel=0.4, mouthShrugUpper=0.25),
    "tdn": _c(jawOpen=0.14, mouthStretch2=0.1),
    "kg": _c(jawOpen=0.2),
    "wr": _c(jawOpen=0.08, mouthPucker=0.5, mouthFunnel=0.2),
    "s": _c(jawOpen=0.05, mouthStretch2=0.25, mouthSmile2=0.05),
}
"""Consonant visemes."""

_VOWEL_P = np.array([0.24, 0.22, 0.2, 0.12, 0.08, 0.14])
_CONSONANT_P = np.array([0.18, 0.1, 0.08, 0.26, 0.12, 0.1, 0.16])


def _gauss_smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Smooth the columns of ``x`` with a Gaussian kernel (reflecting ends)."""
    r = int(3 * sigma_frames) + 1
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_frames) ** 2)
    k /= k.sum()
    pad = np.pad(x, ((r, r), (0, 0)), mode="edge")
    out = np.empty_like(x)
    for j in np.flatnonzero(np.abs(x).max(axis=0) > 0):
        out[:, j] = np.convolve(pad[:, j], k, mode="valid")
    out[:, np.abs(x).max(axis=0) == 0] = 0.0
    return out


def _speech(out: np.ndarray, i0: int, i1: int, loudness: float, rng: np.random.Generator) -> None:
    """Add visemes of speech between frames ``i0`` and ``i1`` to ``out`` (T, 53)."""
    seconds = (i1 - i0) / FPS
    if seconds < 0.3:
        return
    keys_t, keys_v = [0.0], [np.zeros(N)]
    t = 0.05
    vowels, consonants = list(VOWELS.values()), list(CONSONANTS.values())
    while t < seconds - 0.25:
        for _ in range(int(rng.integers(3, 12))):  # a phrase
            dur = 1.0 / rng.uniform(4.0, 6.0)
            if t + dur > seconds - 0.1:
                break
            stress = rng.uniform(0.6, 1.3) * loudness
            keys_t.append(t + 0.15 * dur)
            keys_v.append(
                consonants[rng.choice(len(consonants), p=_CONSONANT_P)] * min(stress, 1.2)
            )
            keys_t.append(t + 0.6 * dur)
            keys_v.append(vowels[rng.choice(len(vowels), p=_VOWEL_P)] * stress)
            t += dur
        keys_t.append(t + 0.08)  # a pause: the mouth rests
        keys_v.append(np.zeros(N))
        t += rng.uniform(0.15, 0.6)
    keys_t.append(seconds)
    keys_v.append(np.zeros(N))
    frames = np.arange(i1 - i0) / FPS
    kt, kv = np.array(keys_t), np.array(keys_v)
    used = np.flatnonzero(kv.max(axis=0) > 0)
    curve = np.zeros((i1 - i0, N))
    for j in used:
        curve[:, j] = np.interp(frames, kt, kv[:, j])
    out[i0:i1] += _gauss_smooth(curve, 0.025 * FPS)


# ---------------------------------------------------------------------------
# Emotions
# ---------------------------------------------------------------------------

_DUCHENNE = _c(mouthSmile2=1.0, cheekSquint2=0.6, eyeSquint2=0.3)
_BROWS_UP = _c(browInnerUp2=0.6, browOuterUp2=0.6)
_ANGER = _c(browDown2=1.0, eyeSquint2=0.4, noseSneer2=0.5, mouthPress2=0.6)
_SAD_BROWS = _c(browInnerUp2=0.9, browDown2=0.2)
_SAD_MOUTH = _c(mouthFrown2=0.8, mouthShrugLower=0.5, mouthPress2=0.15)
_SURPRISE = _c(browInnerUp2=1.0, browOuterUp2=1.0, eyeWide2=0.8, jawOpen=0.3)

EMOTIONS: dict[str, tuple[tuple[np.ndarray, float, float, float], ...]] = {
    "hap": ((_DUCHENNE, 0.85, 0.35, 0.9), (_c(jawOpen=0.25, mouthSmile2=0.7, mouthUpperUp2=0.2), 0.25, 0.3, 0.8),
            (_c(mouthDimple2=0.5), 0.3, 0.2, 0.7), (_BROWS_UP, 0.2, 0.1, 0.4)),
    "exc": ((_DUCHENNE, 0.85, 0.45, 1.0), (_SURPRISE, 0.3, 0.2, 0.6),
            (_c(jawOpen=0.3, mouthStretch2=0.3), 0.3, 0.2, 0.7), (_BROWS_UP, 0.4, 0.2, 0.7)),
    "ang": ((_ANGER, 0.85, 0.4, 1.0), (_c(eyeWide2=0.6, browDown2=0.5), 0.3, 0.3, 0.8),
            (_c(jawForward=0.3, mouthRollLower=0.4, mouthPress2=0.3), 0.3, 0.2, 0.7),
            (_c(mouthUpperUp2=0.5, noseSneer2=0.5), 0.3, 0.2, 0.7), (_c(mouthFrown2=0.5), 0.3, 0.2, 0.6)),
    "fru": ((_c(browDown2=0.6, browInnerUp2=0.3), 0.7, 0.3, 0.8),
            (_c(mouthPress2=0.6, mouthRollLower=0.25), 0.5, 0.2, 0.7),
            (_c(mouthLeft=0.4, mouthDimple_L=0.3), 0.15, 0.2, 0.7),
            (_c(mouthRight=0.4, mouthDimple_R=0.3), 0.15, 0.2, 0.7),
            (_c(mouthFrown2=0.6, mouthShrugLower=0.4), 0.5, 0.2, 0.7), (_c(noseSneer2=0.4), 0.2, 0.2, 0.6)),
    "sad": ((_SAD_BROWS, 0.8, 0.3, 0.9), (_SAD_MOUTH, 0.75, 0.3, 0.9),
            (_c(eyeBlink2=0.3, eyeLookDown2=0.5), 0.5, 0.3, 0.9), (_c(mouthRollLower=0.3, mouthPress2=0.3), 0.3, 0.2, 0.6)),
    "neu": ((_c(mouthSmile2=0.2), 0.15, 0.05, 0.4), (_BROWS_UP, 0.15, 0.05, 0.3),
            (_c(mouthPress2=0.3), 0.15, 0.05, 0.4), (_c(browDown2=0.3), 0.1, 0.05, 0.3)),
    "sur": ((_SURPRISE, 0.9, 0.4, 1.0), (_BROWS_UP, 0.4, 0.2, 0.6), (_c(mouthFunnel=0.3, jawOpen=0.2), 0.3, 0.2, 0.6)),
}  # fmt: skip
"""Per label: (controls moved together, chance per episode, lowest and highest amplitude)."""
EMOTIONS["oth"] = EMOTIONS["neu"]
_EPISODE_RATE = {"neu": 0.12, "oth": 0.15}
# Shorter episodes than the procedural actor's (synth.performance): 1.2-5 s, starting up to
# 0.6 s before the turn's end and holding up to 0.4 s past it, for IEMOCAP's shorter turns.
_TIMING = EpisodeTiming(length_s=(1.2, 5.0), latest_s=0.6, overrun_s=0.4)
_LOUDNESS = {"ang": 1.25, "exc": 1.3, "hap": 1.1, "sur": 1.15, "fru": 1.1, "sad": 0.75}
_MIXED = ("neu", "fru", "ang", "sad", "exc", "hap")


def _episodes(
    out: np.ndarray, i0: int, i1: int, label: str, strength: float, rng: np.random.Generator
) -> None:
    """Episodes of ``label``'s combinations between frames i0 and i1 (maximum over overlaps)."""
    if label == "xxx":  # no agreement among the evaluators: two moods at once, both weaker
        for other in rng.choice(_MIXED, 2, replace=False):
            _episodes(out, i0, i1, str(other), 0.6 * strength, rng)
        return
    combos = EMOTIONS[label]
    seconds = (i1 - i0) / FPS
    rate = _EPISODE_RATE.get(label, 0.5) * strength
    for _ in range(1 + rng.poisson(rate * seconds)):
        start, env = episode(rng, i0, i1, _TIMING)
        for combo, chance, lo, hi in combos:
            if rng.random() >= chance:
                continue
            amp = rng.uniform(lo, hi) * strength
            for j in np.flatnonzero(combo):
                stamp_max(out, int(j), start, amp * combo[j] * rng.uniform(0.85, 1.0) * env)


# ---------------------------------------------------------------------------
# Eyes, brows and restlessness
# ---------------------------------------------------------------------------

_BLINK = [CONTROL["eyeBlink_L"], CONTROL["eyeBlink_R"]]
_FLASH = [CONTROL[n] for n in ("browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R")]
_DRIFT = [CONTROL[n] for n in ("mouthRollLower", "mouthPress_L", "mouthPress_R", "jawForward",
                               "mouthShrugUpper", "mouthLeft", "mouthRight", "jawOpen")]  # fmt: skip


def _gaze(out: np.ndarray, rng: np.random.Generator, mean_gap_s: float) -> None:
    """Saccades between fixations: both eyes turn together (one eye's ``In`` is the other's ``Out``)."""
    n = len(out)
    t, level = 0, np.zeros(2)  # (left-right, up-down) in [-1, 1]
    curve = np.zeros((n, 2))
    while t < n:
        hold = max(int(rng.exponential(mean_gap_s) * FPS), 6)
        target = np.clip(rng.normal(0.0, [0.35, 0.25]), -0.8, 0.8) if rng.random() < 0.7 else 0.0
        ramp = min(int(0.04 * FPS) + 1, n - t)
        curve[t : t + ramp] = level + (target - level) * np.linspace(0, 1, ramp + 1)[1:, None]
        curve[t + ramp : t + hold] = target
        level = np.broadcast_to(target, 2).astype(float)
        t += hold
    side, up = curve[:, 0], curve[:, 1]  # side > 0: towards the subject's left
    out[:, CONTROL["eyeLookOut_L"]] += np.maximum(side, 0)
    out[:, CONTROL["eyeLookIn_R"]] += np.maximum(side, 0)
    out[:, CONTROL["eyeLookOut_R"]] += np.maximum(-side, 0)
    out[:, CONTROL["eyeLookIn_L"]] += np.maximum(-side, 0)
    for eye in "LR":
        out[:, CONTROL[f"eyeLookUp_{eye}"]] += np.maximum(up, 0)
        out[:, CONTROL[f"eyeLookDown_{eye}"]] += np.maximum(-up, 0)


def _drift(out: np.ndarray, rng: np.random.Generator) -> None:
    """Slow restless motion of the lips and jaw (smoothed noise, a few percent of full range)."""
    step = int(0.5 * FPS)
    n_keys = len(out) // step + 2
    keys = np.maximum(rng.normal(0.0, 0.04, (n_keys, len(_DRIFT))), 0.0)
    t = np.arange(len(out)) / step
    for k, j in enumerate(_DRIFT):
        out[:, j] += np.interp(t, np.arange(n_keys), keys[:, k])


def performance_controls(
    plan: DialogPlan, rng: np.random.Generator, style: ActorStyle, speaker: str = "F"
) -> np.ndarray:
    """The marker-wearing actor's 53 control curves ``(T, 53)`` in [0, 1] for a dialog plan."""
    n_frames = round(plan.duration * FPS)
    emotion = np.zeros((n_frames, N))
    speech = np.zeros((n_frames, N))
    extra = np.zeros((n_frames, N))
    mood = plan.theme if plan.theme in EMOTIONS else "neu"
    for turn in plan.turns:
        i0, i1 = int(turn.start * FPS), min(int(turn.end * FPS), n_frames)
        if turn.speaker == speaker:
            mood = turn.label if turn.label != "xxx" else mood
            _episodes(emotion, i0, i1, turn.label, turn.intensity * style.expressivity, rng)
            loud = _LOUDNESS.get(turn.label, 1.0) * style.articulation
            _speech(speech, i0, i1, loud, rng)
            for t in i0 + rng.uniform(
                0, i1 - i0, rng.poisson(style.brow_flash_rate * (i1 - i0) / FPS)
            ):
                env = ramp_envelope(
                    *(int(rng.uniform(*r) * FPS) for r in ((0.1, 0.2), (0.05, 0.3), (0.15, 0.3)))
                )
                amp = rng.uniform(0.25, 0.6)
                for j in _FLASH:
                    stamp_max(extra, j, int(t), amp * rng.uniform(0.8, 1.0) * env)
        else:
            _episodes(emotion, i0, i1, mood, 0.5 * turn.intensity * style.expressivity, rng)
            if rng.random() < 0.3:  # a short back-channel murmur
                j = i0 + int(rng.uniform(0, max(i1 - i0 - 60, 1)))
                _speech(speech, j, min(j + 60, n_frames), 0.35, rng)
    eyes = np.zeros((n_frames, 2))
    blinks(eyes, rng, style.blink_gap_s)
    _gaze(extra, rng, style.gaze_shift_s)
    _drift(extra, rng)
    controls = (emotion + speech + extra) * style.gain
    controls[:, _BLINK] = np.maximum(controls[:, _BLINK], eyes)
    controls = np.clip(controls, 0.0, 1.0)
    jaw, close = CONTROL["jawOpen"], CONTROL["mouthClose"]
    controls[:, close] = np.minimum(controls[:, close], controls[:, jaw])  # a corrective of jawOpen
    return controls
