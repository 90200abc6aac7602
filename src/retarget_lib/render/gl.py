"""The OpenGL set-up: which platform pyrender renders offscreen through, and a check.

Which OpenGL platform PyOpenGL uses is fixed by ``PYOPENGL_PLATFORM`` at the
moment OpenGL is first imported, so :func:`select_platform` must run before
anything imports ``OpenGL`` or ``pyrender``; :func:`import_pyrender` does both
in the right order. The order of preference:

1. ``osmesa``: Mesa's software rasteriser (Debian package ``libosmesa6``).
   Works everywhere, needs nothing but the library.
2. ``egl``: EGL on Mesa (llvmpipe when there is no GPU; packages ``libegl1``,
   ``libegl-mesa0``, ``libgl1-mesa-dri``). Mesa 25.1 dropped OSMesa upstream,
   so on newer systems this is what keeps rendering working.

An explicit ``PYOPENGL_PLATFORM`` in the environment is respected.

Two incompatibilities of pyrender 0.1.45 are handled here and in the set-up:
it pins PyOpenGL 3.1.0, whose OSMesa binding lacks
``OSMesaCreateContextAttribs`` (the set-up installs pyrender without its
dependencies, next to PyOpenGL 3.1.10), and it uses ``np.infty``, which numpy 2
removed (restored below as an alias of ``np.inf`` before pyrender loads).
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    pass

PLATFORMS = ("osmesa", "egl")
_LIBRARY = {"osmesa": "OSMesa", "egl": "EGL"}
# libgl1 and libglu1-mesa are for pyglet, which pyrender imports (for its viewer) in any case.
_PACKAGES = {
    "osmesa": "libosmesa6 libgl1 libglu1-mesa",
    "egl": "libegl1 libegl-mesa0 libgl1-mesa-dri libglu1-mesa",
}


class RenderUnavailableError(RuntimeError):
    """No offscreen OpenGL platform can be used on this machine."""


def available_platforms() -> list[str]:
    """The offscreen platforms whose system library can be found, in order of preference."""
    return [p for p in PLATFORMS if ctypes.util.find_library(_LIBRARY[p])]


def select_platform(preferred: str | None = None) -> str:
    """Choose the OpenGL platform and set ``PYOPENGL_PLATFORM`` accordingly.

    Args:
        preferred: ``"osmesa"`` or ``"egl"`` to insist on one; ``None`` takes
            ``PYOPENGL_PLATFORM`` if set, else the first available of ``PLATFORMS``.

    Raises:
        RenderUnavailableError: when the platform's library is missing (the
            message names the Debian packages), or OpenGL was already imported
            with another platform.
    """
    chosen = preferred or os.environ.get("PYOPENGL_PLATFORM")
    if chosen is None:
        found = available_platforms()
        if not found:
            raise RenderUnavailableError(
                "no offscreen OpenGL library found: install Debian's libosmesa6 "
                f"({_PACKAGES['osmesa']}) or, for EGL, {_PACKAGES['egl']}"
            )
        chosen = found[0]
    if chosen not in PLATFORMS:
        raise RenderUnavailableError(f"platform must be one of {PLATFORMS}, got {chosen!r}")
    if not ctypes.util.find_library(_LIBRARY[chosen]):
        raise RenderUnavailableError(
            f"{chosen} was asked for but lib{_LIBRARY[chosen]} is missing: "
            f"install the Debian package(s) {_PACKAGES[chosen]}"
        )
    if "OpenGL" in sys.modules and os.environ.get("PYOPENGL_PLATFORM") != chosen:
        raise RenderUnavailableError(
            f"OpenGL was imported before the platform was chosen (it uses "
            f"{os.environ.get('PYOPENGL_PLATFORM')!r}, {chosen!r} asked for): call "
            "select_platform() before importing OpenGL or pyrender"
        )
    os.environ["PYOPENGL_PLATFORM"] = chosen
    return chosen


def import_pyrender(preferred: str | None = None) -> ModuleType:
    """Select the platform, make numpy 2 acceptable to pyrender, and import it."""
    select_platform(preferred)
    if not hasattr(np, "infty"):
        np.infty = np.inf  # type: ignore[attr-defined]  # noqa: NPY201 (pyrender needs it)
    try:
        import pyrender
    except (ImportError, OSError) as exc:
        platform = os.environ["PYOPENGL_PLATFORM"]
        raise RenderUnavailableError(
            f"pyrender could not be imported ({type(exc).__name__}: {exc}); with {platform} it "
            f"needs the Debian package(s) {_PACKAGES[platform]}"
        ) from exc
    return pyrender


def _delete_offscreen(renderer) -> None:
    """Free a pyrender ``OffscreenRenderer`` without breaking the others.

    With EGL, pyrender 0.1.45's ``delete()`` (and its objects' ``__del__``)
    also call ``eglTerminate`` on the display, which every renderer in the
    process shares, so any renderer still alive fails on its next frame
    (``EGL_BAD_DISPLAY``). There only this renderer's context is destroyed;
    other platforms use ``delete()``.
    """
    platform = getattr(renderer, "_platform", None)
    if platform is None:
        return
    if type(platform).__name__ != "EGLPlatform":
        renderer.delete()
        return
    from OpenGL import EGL

    platform.make_current()
    renderer._renderer.delete()
    display, context = platform._egl_display, platform._egl_context
    EGL.eglMakeCurrent(display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, EGL.EGL_NO_CONTEXT)
    if context is not None:
        EGL.eglDestroyContext(display, context)
    # Forget the display too, or the platform's __del__ would still terminate it.
    platform._egl_context = None
    platform._egl_display = None
    renderer._renderer = None
    renderer._platform = None


def check(size: tuple[int, int] = (64, 48)) -> tuple[str, np.ndarray]:
    """Render a lit box offscreen and return the platform used and the image.

    Raises ``RenderUnavailableError`` (with the packages to install) when
    pyrender cannot load, no context can be made or the image comes back empty.
    """
    pyrender = import_pyrender()
    import trimesh

    scene = pyrender.Scene(bg_color=[0, 0, 0, 1], ambient_light=[0.3, 0.3, 0.3])
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    scene.add(pyrender.Mesh.from_trimesh(box, smooth=False))
    pose = np.eye(4)
    pose[2, 3] = 3.0
    scene.add(pyrender.PerspectiveCamera(yfov=np.pi / 3), pose=pose)
    scene.add(pyrender.DirectionalLight(intensity=3.0), pose=pose)
    platform = os.environ["PYOPENGL_PLATFORM"]
    try:
        renderer = pyrender.OffscreenRenderer(*size)
        colour, _ = renderer.render(scene)
        _delete_offscreen(renderer)
    except Exception as exc:
        raise RenderUnavailableError(
            f"offscreen rendering with {platform} failed ({type(exc).__name__}: {exc}); "
            f"check the Debian package(s) {_PACKAGES[platform]}"
        ) from exc
    if colour.shape != (size[1], size[0], 3) or int(colour.max()) == 0:
        raise RenderUnavailableError(f"offscreen rendering with {platform} gave an empty image")
    return platform, colour
