"""Video: sequences of frames written as MP4 clips or numbered images."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    pass


def _check_frames(frames: object) -> np.ndarray:
    arr = np.asarray(frames)
    if arr.ndim == 3:
        arr = arr[None]
    if arr.ndim != 4 or arr.shape[-1] != 3 or len(arr) == 0:
        raise ValueError(f"frames must be (T, h, w, 3) (or one (h, w, 3)), got {arr.shape}")
    if arr.dtype != np.uint8:
        raise ValueError(f"frames must be uint8, got {arr.dtype}")
    return arr


def write_mp4(
    frames: object, path: str | os.PathLike, fps: float = 30.0, *, quality: int = 8
) -> Path:
    """Write (T, h, w, 3) uint8 frames as an H.264 MP4 (imageio + imageio-ffmpeg).

    Odd sizes are padded by one edge pixel (the yuv420p format needs even
    sizes). ``quality`` 0..10 (imageio's scale). Returns the path.
    """
    import imageio.v2 as imageio

    arr = _check_frames(frames)
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    out = Path(path)
    if out.suffix.lower() != ".mp4":
        raise ValueError(f"path must end in .mp4, got {out.name!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    ph, pw = arr.shape[1] % 2, arr.shape[2] % 2
    if ph or pw:
        arr = np.pad(arr, ((0, 0), (0, ph), (0, pw), (0, 0)), mode="edge")
    with imageio.get_writer(
        out, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=quality,
        pixelformat="yuv420p", macro_block_size=1, ffmpeg_log_level="error",
    ) as writer:  # fmt: skip
        for frame in arr:
            writer.append_data(frame)  # type: ignore[attr-defined]
    return out


def write_frames(frames: object, folder: str | os.PathLike, *, prefix: str = "frame") -> list[Path]:
    """Write frames as numbered PNGs ``prefix_00000.png``... in ``folder``; returns the paths."""
    import imageio.v3 as iio

    arr = _check_frames(frames)
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    digits = max(5, len(str(len(arr) - 1)))
    paths = []
    for t, frame in enumerate(arr):
        p = root / f"{prefix}_{t:0{digits}d}.png"
        iio.imwrite(p, frame)
        paths.append(p)
    return paths
