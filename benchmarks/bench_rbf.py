"""Benchmark: the RBFN of thesis section 5.2 on the protocol's data.

Targets (issue 4): fitting 100 centres in at most 10 ms; predicting the
12 000 frames of the five 20-second test sequences in at most 20 ms and at
least 5 times faster than ``scipy.interpolate.RBFInterpolator`` on the same
centres (kernel ``"multiquadric"``, no polynomial term, one width: the
closest thing scipy offers to the thesis's Hardy kernel with per-centre
widths). The thesis's own times (Table 17) are printed beside ours. Run:
``python benchmarks/bench_rbf.py``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.interpolate import RBFInterpolator

from retarget_lib import data, protocol, thesis
from retarget_lib.rbf import RBFN
from retarget_lib.report import best_time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    session = data.book_session()
    corpus = protocol.Corpus.from_session(session, data.book_rig(session))
    split = protocol.split(corpus, seed=args.seed)
    train = protocol.rbfn_frames(corpus, split, seed=args.seed)
    test = np.concatenate([t.index for t in split.tests.values()])
    x, t, q = corpus.frames[train], corpus.weights[train], corpus.frames[test]

    fit = best_time(lambda: RBFN().fit(x, t), args.repeats)
    net = RBFN().fit(x, t)
    predict = best_time(lambda: net.predict(q), args.repeats)

    flat_x, flat_q = x.reshape(len(x), -1), q.reshape(len(q), -1)
    epsilon = 1.0 / float(np.mean(net.widths))
    scipy_fit = best_time(
        lambda: RBFInterpolator(flat_x, t, kernel="multiquadric", epsilon=epsilon, degree=-1),
        args.repeats,
    )
    reference = RBFInterpolator(flat_x, t, kernel="multiquadric", epsilon=epsilon, degree=-1)
    scipy_predict = best_time(lambda: reference(flat_q), args.repeats)

    train_s, test_s = thesis.TABLE_17_S["RBFN"]
    source = "synthetic session" if data.is_synthetic() else "real session"
    print(f"centres: {len(x)}; test frames: {len(q)} ({source}, seed {args.seed})")
    print(f"fit: {1e3 * fit:.2f} ms (target <= 10 ms; best of {args.repeats})")
    print(f"predict: {1e3 * predict:.2f} ms (target <= 20 ms)")
    print(f"RBFInterpolator: fit {1e3 * scipy_fit:.2f} ms, predict {1e3 * scipy_predict:.2f} ms")
    print(f"predict speed-up over RBFInterpolator: {scipy_predict / predict:.1f}x (target >= 5x)")
    print(
        f"thesis, Table 17: training {train_s:.3f} s, testing {test_s:.1f} s; "
        f"ratio to ours: training {train_s / fit:.0f}x, testing {test_s / predict:.0f}x"
    )


if __name__ == "__main__":
    main()
