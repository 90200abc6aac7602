"""Benchmark: the RBFN of thesis section 5.2 on the protocol's data.

Targets (issue 4): fitting 100 centres in at most 10 ms; predicting the
12 000 frames of the five 20-second test sequences in at most 20 ms and at
least 5 times faster than ``scipy.interpolate.RBFInterpolator`` on the same
centres. The thesis's own times (Table 17) are printed beside ours.

Two baselines:

* **the same network in plain numpy and scipy**, as a user would write it
  from section 5.2: ``scipy.spatial.distance.cdist``, the Hardy kernel with
  each centre's width (its distance to the nearest other centre),
  ``numpy.linalg.solve``. Its weights and predictions are compared with
  ours (to 1e-9) before any time is reported;
* **``RBFInterpolator``**, the library interpolator a user might reach for
  first, on the same frames and weights (kernel ``"multiquadric"``, no
  polynomial term). It has one width for all centres, so it is another
  network: its predictions differ from ours, and the difference is printed
  rather than checked.

Every side is warmed up once and timed ``--repeats`` times, in turn (best of
each). Run: ``python benchmarks/bench_rbf.py``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.spatial.distance import cdist

from retarget_lib import data, protocol, thesis
from retarget_lib.rbf import RBFN
from retarget_lib.report import timed_in_turn


def _plain_fit(x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Section 5.2 with numpy and scipy alone: the widths and the weights of the network."""
    d2 = cdist(x, x, "sqeuclidean")
    np.fill_diagonal(d2, np.inf)
    s2 = d2.min(axis=1)
    np.fill_diagonal(d2, 0.0)
    return np.sqrt(s2), np.linalg.solve(np.sqrt(d2 + s2[None, :]), t)


def _plain_predict(
    q: np.ndarray, x: np.ndarray, widths: np.ndarray, coef: np.ndarray
) -> np.ndarray:
    return np.clip(np.sqrt(cdist(q, x, "sqeuclidean") + widths[None, :] ** 2) @ coef, 0.0, 1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    session = data.book_session()
    corpus = protocol.Corpus.from_session(session, data.book_rig(session))
    split = protocol.split(corpus, seed=args.seed)
    train = protocol.rbfn_frames(corpus, split, seed=args.seed)
    test = np.concatenate([t.index for t in split.tests.values()])
    x, t, q = corpus.frames[train], corpus.weights[train], corpus.frames[test]
    flat_x, flat_q = x.reshape(len(x), -1), q.reshape(len(q), -1)

    net = RBFN().fit(x, t)
    widths, coef = _plain_fit(flat_x, t)
    ours, plain = net.predict(q), _plain_predict(flat_q, flat_x, widths, coef)
    np.testing.assert_allclose(net.widths, widths, rtol=1e-9)
    np.testing.assert_allclose(
        ours, plain, atol=1e-9, err_msg="the plain network predicts otherwise"
    )
    epsilon = 1.0 / float(np.mean(net.widths))

    def interpolator() -> RBFInterpolator:
        return RBFInterpolator(flat_x, t, kernel="multiquadric", epsilon=epsilon, degree=-1)

    reference = interpolator()
    other = float(np.abs(np.clip(reference(flat_q), 0, 1) - ours).mean())
    fit = timed_in_turn({"ours": lambda: RBFN().fit(x, t), "plain": lambda: _plain_fit(flat_x, t),
                         "RBFInterpolator": interpolator}, args.repeats)  # fmt: skip
    predict = timed_in_turn({"ours": lambda: net.predict(q),
                             "plain": lambda: _plain_predict(flat_q, flat_x, widths, coef),
                             "RBFInterpolator": lambda: reference(flat_q)}, args.repeats)  # fmt: skip

    train_s, test_s = thesis.TABLE_17_S["RBFN"]
    source = "synthetic session" if data.is_synthetic() else "real session"
    print(f"centres: {len(x)}; test frames: {len(q)} ({source}, seed {args.seed})")
    print("the plain numpy/scipy network gives our widths and predictions to 1e-9; "
          f"RBFInterpolator (one width) differs from ours by {other:.3f} on average (another network)")  # fmt: skip
    print(f"best of {args.repeats}, in turn:   fit (ms)   predict (ms)")
    for name in ("ours", "plain", "RBFInterpolator"):
        print(f"  {name:<16} {1e3 * fit[name]:9.2f} {1e3 * predict[name]:13.2f}")
    print(f"targets: fit <= 10 ms, predict <= 20 ms; predict speed-up over RBFInterpolator "
          f"{predict['RBFInterpolator'] / predict['ours']:.1f}x (target >= 5x), "
          f"over the plain network {predict['plain'] / predict['ours']:.1f}x")  # fmt: skip
    print(
        f"thesis, Table 17: training {train_s:.3f} s, testing {test_s:.1f} s; "
        f"ratio to ours: training {train_s / fit['ours']:.0f}x, testing {test_s / predict['ours']:.0f}x"
    )


if __name__ == "__main__":
    main()
