"""Measures of retargeted weights that the thesis's cost cannot see.

The thesis noticed two faults by eye: solved weights *shake* (section 5.1,
eyelids, mouth and brows tremble from frame to frame) and the eyes close *out
of step* (one eye half closed while the other is open). Both are measured
here so that the solve, the RBFN and the RNN can be compared on them:

* :func:`jitter`: the mean absolute second difference of each weight,
  ``|w[t+1] - 2 w[t] + w[t-1]|``. Smooth motion has small second differences
  whatever its speed; frame-to-frame trembling has large ones.
* :func:`eye_asymmetry`: left minus right eye-closed weight, per frame.

On synthetic data the true weights are known, so :func:`weight_error` compares
any estimate with them directly.
"""

from __future__ import annotations

import numpy as np

from .markers import BLENDSHAPES

_LEFT_EYE = BLENDSHAPES.index("left_eye_closed")
_RIGHT_EYE = BLENDSHAPES.index("right_eye_closed")


def _weights(weights: np.ndarray, name: str = "weights") -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != len(BLENDSHAPES):
        raise ValueError(f"{name} must have shape (T, {len(BLENDSHAPES)}), got {w.shape}")
    return w


def jitter(weights: np.ndarray) -> np.ndarray:
    """``(14,)``: the mean absolute second difference of each blendshape weight over time."""
    w = _weights(weights)
    if len(w) < 3:
        raise ValueError(f"jitter needs at least 3 frames, got {len(w)}")
    return np.abs(np.diff(w, n=2, axis=0)).mean(axis=0)


def eye_asymmetry(weights: np.ndarray) -> np.ndarray:
    """``(T,)``: left minus right eye-closed weight (0 when both eyes move together)."""
    w = _weights(weights)
    return w[:, _LEFT_EYE] - w[:, _RIGHT_EYE]


def weight_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``(14,)``: the mean absolute difference between estimated and true weights, per blendshape."""
    e, t = _weights(estimate, "estimate"), _weights(truth, "truth")
    if e.shape != t.shape:
        raise ValueError(
            f"estimate and truth must have the same shape, got {e.shape} and {t.shape}"
        )
    return np.abs(e - t).mean(axis=0)
