"""Offscreen rendering through pyrender, without a display, split along its seams.

* :mod:`~retarget_lib.render.gl`: the OpenGL set-up. Which platform PyOpenGL
  uses (OSMesa first, then EGL) must be fixed before anything imports
  ``OpenGL`` or ``pyrender``; :func:`import_pyrender` does both in the right
  order, and :func:`check` renders one frame to prove it works.
* :mod:`~retarget_lib.render.scene`: the book's characters
  (:mod:`retarget_lib.characters`) drawn from the front with soft light,
  :func:`render_character` and :func:`render_sequence`, one renderer and scene
  kept per (character, image size); :func:`render_naive`, the baseline that
  builds everything per frame.
* :mod:`~retarget_lib.render.markers`: :func:`render_markers` draws a frame of
  motion capture coloured by the thesis's Figure 1 regions.
* :mod:`~retarget_lib.render.figure`: :func:`figure1` and
  :func:`figure1_sequence` lay out the thesis's comparison (method A |
  markers | method B, one row per character).
* :mod:`~retarget_lib.render.video`: :func:`write_mp4` and :func:`write_frames`.

pyrender is only ever imported through :func:`import_pyrender`, after the
platform is chosen. ``python -m retarget_lib.render --check`` reports whether
rendering works.
"""

from __future__ import annotations

from .figure import figure1, figure1_sequence
from .gl import (
    PLATFORMS,
    RenderUnavailableError,
    available_platforms,
    check,
    import_pyrender,
    select_platform,
)
from .markers import marker_bounds, render_markers
from .scene import (
    DEFAULT_BACKGROUND,
    DEFAULT_SIZE,
    Camera,
    camera_pose,
    clear_render_cache,
    project_points,
    render_character,
    render_naive,
    render_sequence,
)
from .video import write_frames, write_mp4

__all__ = [
    "DEFAULT_BACKGROUND", "DEFAULT_SIZE", "PLATFORMS", "Camera", "RenderUnavailableError",
    "available_platforms", "camera_pose", "check", "clear_render_cache", "figure1",
    "figure1_sequence", "import_pyrender", "marker_bounds", "project_points", "render_character",
    "render_markers", "render_naive", "render_sequence", "select_platform", "write_frames",
    "write_mp4",
]  # fmt: skip
