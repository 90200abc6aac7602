"""The post-processing of thesis section 4.2: smoothing the RNN's jumpy output.

The RNN's weights hold still for a few frames and then jump. Section 4.2
smooths them by looking ten frames ahead: the new value of a frame is "the
old value plus the difference of the previous frame and the tenth frame
ahead divided by 11", capped at 0.05. Two readings of that sentence:

* ``"rate_limited"`` (the default): each frame moves from the *smoothed*
  previous frame towards the value ten frames ahead by a tenth-and-a-bit of
  the gap, never more than 0.05 per frame::

      y[t] = y[t-1] + clip((x[t+10] - y[t-1]) / 11, -0.05, 0.05),   y[0] = x[0]

  A jump becomes a ramp of at most 0.05 per frame that starts before the
  jump, which is what the thesis says the videos show.
* ``"literal"``: each raw frame is corrected by the capped slope of the raw
  data around it::

      y[t] = x[t] + clip((x[t+10] - x[t-1]) / 11, -0.05, 0.05)

  This shifts a plateau before a jump by up to 0.05 but keeps the jump.

Near the end, frames past the last are taken as the last frame. NaN rows
(frames the RNN could not predict) are left as they are and split the
sequence into parts that are smoothed separately.
"""

from __future__ import annotations

import numpy as np

READINGS: tuple[str, ...] = ("rate_limited", "literal")
"""The two readings of section 4.2 that :func:`postprocess` implements."""


def _smooth(x: np.ndarray, reading: str, ahead: int, cap: float) -> np.ndarray:
    n = len(x)
    future = x[np.minimum(np.arange(n) + ahead, n - 1)]
    if reading == "literal":
        before = x[np.maximum(np.arange(n) - 1, 0)]
        return x + np.clip((future - before) / (ahead + 1), -cap, cap)
    y = np.empty_like(x)
    y[0] = x[0]
    for t in range(1, n):
        y[t] = y[t - 1] + np.clip((future[t] - y[t - 1]) / (ahead + 1), -cap, cap)
    return y


def postprocess(
    weights: np.ndarray, reading: str = "rate_limited", *, ahead: int = 10, cap: float = 0.05
) -> np.ndarray:
    """Smooth weights ``(T, K)`` over time as section 4.2 describes (see the module docstring).

    Results are clipped to [0, 1].
    """
    if reading not in READINGS:
        raise ValueError(f"postprocess: reading must be one of {READINGS}, got {reading!r}")
    if ahead < 1 or cap <= 0:
        raise ValueError(f"postprocess: need ahead >= 1 and cap > 0, got {ahead} and {cap}")
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2:
        raise ValueError(f"postprocess: weights must be (T, K), got shape {w.shape}")
    out = w.copy()
    known = ~np.isnan(w).any(axis=1)
    edges = np.flatnonzero(np.diff(np.r_[0, known.astype(np.int8), 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out[a:b] = _smooth(w[a:b], reading, ahead, cap)
    return np.clip(out, 0.0, 1.0, out=out, where=~np.isnan(out))
