"""Benchmark: rendering the four characters offscreen at 512 x 512.

Target: ``render.render_sequence`` draws one character at 20 frames per second
or more at 512 x 512. Baseline: the naive way, a new pyrender ``Scene`` and
``OffscreenRenderer`` built for every frame (``render.render_naive``, the same
picture). The weights are a smooth made-up animation of all 14 blendshapes.
Run: ``python benchmarks/bench_render.py`` (``--frames``, ``--size``,
``--baseline-frames`` to change the work).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from retarget_lib import render
from retarget_lib.characters import CHARACTERS, load_character

TARGET_FPS = 20.0


def animation(n_frames: int, seed: int = 0) -> np.ndarray:
    """(T, 14) weights in [0, 1]: each blendshape a slow sine with its own rate and phase."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames)[:, None] / 30.0
    rate = rng.uniform(0.2, 1.2, 14)
    phase = rng.uniform(0.0, 2.0 * np.pi, 14)
    return np.clip(0.5 + 0.6 * np.sin(2.0 * np.pi * rate * t + phase), 0.0, 1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=100, help="frames per character")
    parser.add_argument("--size", type=int, default=512, help="image width and height")
    parser.add_argument("--baseline-frames", type=int, default=20, help="frames for the baseline")
    args = parser.parse_args()
    size = (args.size, args.size)
    weights = animation(args.frames)

    t0 = time.perf_counter()
    chars = {name: load_character(name) for name in CHARACTERS}
    print(f"load {len(chars)} characters: {time.perf_counter() - t0:.2f} s")
    render.check((16, 16))
    print(f"platform: {os.environ['PYOPENGL_PLATFORM']}")

    fps = {}
    for name, ch in chars.items():
        t0 = time.perf_counter()
        render.render_character(ch, weights[0], size)  # builds the cached renderer and scene
        setup = time.perf_counter() - t0
        t0 = time.perf_counter()
        render.render_sequence(ch, weights, size, progress=False)
        dt = time.perf_counter() - t0
        fps[name] = args.frames / dt
        verdict = "ok" if fps[name] >= TARGET_FPS else "BELOW TARGET"
        print(
            f"render_sequence {name} ({ch.n_vertices} vertices): {args.frames} frames "
            f"{args.size}x{args.size} in {dt:.2f} s = {fps[name]:.1f} fps "
            f"(target >= {TARGET_FPS:g} fps: {verdict}, {fps[name] / TARGET_FPS:.1f}x; "
            f"first frame with setup {setup * 1000:.0f} ms)"
        )

    ch = chars["human"]
    n = min(args.baseline_frames, args.frames)
    t0 = time.perf_counter()
    for t in range(n):
        render.render_naive(ch, weights[t], size)
    base = n / (time.perf_counter() - t0)
    print(
        f"baseline naive (new Scene + OffscreenRenderer per frame) human: {n} frames "
        f"= {base:.1f} fps"
    )
    print(f"cached render_sequence vs naive baseline (human): {fps['human'] / base:.1f}x faster")


if __name__ == "__main__":
    main()
