"""Benchmark: the chapters' static HTML players (``widgets.image_player`` and ``static_player``).

Ours: the players as the library builds them, frames encoded once cheaply by
matplotlib and then re-encoded with a 64-colour fast-octree palette. Baseline:
the same players built as they were before, through matplotlib's
``Animation.to_jshtml`` (frames at its usual PNG compression) and re-encoded
with a median-cut palette and ``optimize=True``. Both are built from the same
frames, and before any time is shown the benchmark checks that both pages
hold the same number of frames and how far their decoded pictures differ.
The work: a 48-frame Figure 1 clip of the three characters at 160 x 160 (what
the chapters show above their live players) and an 80-frame marker player with
the 14 blendshape bars.
Run: ``python benchmarks/bench_player.py`` (``--frames`` for the clip's length,
``--repeats``).
"""

from __future__ import annotations

import argparse
import base64
import io
import re
import time
from collections.abc import Callable
from unittest import mock

import numpy as np
from bench_render import animation
from PIL import Image

from retarget_lib import render, widgets
from retarget_lib.characters import load_character
from retarget_lib.markers import BLENDSHAPES

_DATA = re.compile(r'frames\[\d+\] = "data:image/png;base64,([^"]*)"')


def _old_shrink(page: str, colours: int) -> str:
    """The former re-encoding: median-cut palette, optimised PNG."""

    def recode(match: re.Match[str]) -> str:
        data = base64.b64decode(match.group(2).replace("\\\n", ""))
        small = Image.open(io.BytesIO(data)).convert("RGB")
        small = small.quantize(colours, dither=Image.Dither.NONE)
        buffer = io.BytesIO()
        small.save(buffer, format="png", optimize=True)
        return match.group(1) + base64.b64encode(buffer.getvalue()).decode("ascii") + match.group(3)

    return page if colours <= 0 else widgets._FRAME.sub(recode, page)


def _old_page(fig, draw, n_frames, fps_display, default_mode, colours):
    """The former ``_animation_page``: ``to_jshtml`` with matplotlib's own first encoding."""
    draw(0)
    animation_ = widgets.FuncAnimation(
        fig, draw, frames=n_frames, interval=1000 / fps_display, blit=False, repeat=False
    )
    page = animation_.to_jshtml(fps=fps_display, default_mode=default_mode)
    fig.clear()
    return widgets.HTML(widgets._stable_ids(widgets._offline_icons(_old_shrink(page, colours))))


def _pictures(page: str) -> np.ndarray:
    frames = [f.replace("\\\n", "") for f in _DATA.findall(page)]
    return np.stack(
        [np.asarray(Image.open(io.BytesIO(base64.b64decode(f))).convert("RGB")) for f in frames]
    )


def _best(build: Callable[[], str], repeats: int) -> tuple[float, str]:
    times, page = [], ""
    for _ in range(repeats):
        t0 = time.perf_counter()
        page = build()
        times.append(time.perf_counter() - t0)
    return min(times), page


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=48, help="frames of the Figure 1 clip")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each (best kept)")
    args = parser.parse_args()

    chars = [load_character(n) for n in ("human", "cartoon", "beast")]
    weights = animation(args.frames)
    rng = np.random.default_rng(0)
    neutral = chars[0].marker_positions()[:53]
    xyz = neutral[None] + rng.normal(0.0, 1.0, (args.frames, 53, 3))
    clip = render.figure1_sequence(
        chars, weights, xyz, weights[::-1], size=(160, 160), progress=False
    )
    t = np.arange(960) / 120.0
    face = neutral[None] + np.sin(t)[:, None, None] * rng.normal(0.0, 2.0, (1, 53, 3))
    bars = {b: np.linspace(0, 1, 960) ** (k + 1) for k, b in enumerate(BLENDSHAPES)}
    players = {
        f"image_player, {args.frames} frames of Figure 1": lambda: (
            widgets.image_player(clip, title="Figure 1", fps_display=6).data
        ),
        "static_player, 80 frames of markers and 14 bars": lambda: (
            widgets.static_player(face, values=bars, time=t).data
        ),
    }
    for name, build in players.items():
        build()  # warm-up: fonts and caches
        ours, page = _best(build, args.repeats)
        with mock.patch.object(widgets, "_animation_page", _old_page):
            base, old = _best(build, args.repeats)
        a, b = _pictures(page), _pictures(old)
        if a.shape != b.shape:
            raise SystemExit(f"{name}: the pages differ in frames: {a.shape} and {b.shape}")
        diff = np.abs(a.astype(int) - b).mean()
        print(
            f"{name}: ours {ours:.2f} s ({len(page) / 1e6:.2f} MB), baseline {base:.2f} s "
            f"({len(old) / 1e6:.2f} MB): {base / ours:.2f}x faster; pictures differ by "
            f"{diff:.2f} of 255 on average (palettes)"
        )


if __name__ == "__main__":
    main()
