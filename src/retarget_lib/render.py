"""Offscreen OpenGL rendering through pyrender, without a display.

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

The second half renders the book's characters (:mod:`retarget_lib.characters`):
:func:`render_character` and :func:`render_sequence` draw a character from the
front with soft light; :func:`render_markers` draws a frame of motion capture
coloured by the thesis's Figure 1 regions; :func:`figure1` and
:func:`figure1_sequence` lay out the thesis's comparison (method A | markers |
method B, one row per character); :func:`write_mp4` and :func:`write_frames`
save the results. One offscreen renderer and scene is kept per (character,
image size), so sequences do not rebuild anything per frame. pyrender is only
ever imported through :func:`import_pyrender`, after the platform is chosen.

Two incompatibilities of pyrender 0.1.45 are handled here and in the set-up:
it pins PyOpenGL 3.1.0, whose OSMesa binding lacks
``OSMesaCreateContextAttribs`` (the set-up installs pyrender without its
dependencies, next to PyOpenGL 3.1.10), and it uses ``np.infty``, which numpy 2
removed (restored below as an alias of ``np.inf`` before pyrender loads).
"""

from __future__ import annotations

import argparse
import atexit
import ctypes.util
import os
import sys
from collections import OrderedDict
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, cast

import numpy as np

if TYPE_CHECKING:
    from .characters import Character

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


# ---------------------------------------------------------------------------
# Rendering the characters
# ---------------------------------------------------------------------------
#
# Lighting is computed per vertex in numpy (smooth normals, a soft key light,
# fill, rim and a sky/ground ambient, in linear light, then gamma-encoded) and
# pyrender draws the lit vertex colours with its flat (unlit) shader. With a
# software rasteriser (OSMesa or EGL on llvmpipe) this is several times faster
# than pyrender's per-pixel PBR shader and looks the same on meshes this dense.

DEFAULT_SIZE = (512, 512)
DEFAULT_BACKGROUND = (206, 212, 220)
"""RGB background of character renders (a light blue-grey)."""

_MAX_SIDE = 4096
_STAGE_CACHE_SIZE = 6
_PROGRESS_MIN_FRAMES = 50

_KEY = np.array([-0.5, -0.75, 0.62]) / np.linalg.norm([-0.5, -0.75, 0.62])
_FILL = np.array([0.7, -0.7, 0.05]) / np.linalg.norm([0.7, -0.7, 0.05])
_RIM = np.array([0.15, 0.8, 0.55]) / np.linalg.norm([0.15, 0.8, 0.55])
_VIEW = np.array([0.0, -1.0, 0.0])
_HALF = (_KEY + _VIEW) / np.linalg.norm(_KEY + _VIEW)
# Per part: (specular strength, shininess).
_GLOSS = {
    "eyeball": (0.55, 60.0),
    "teeth_upper": (0.15, 20.0),
    "teeth_lower": (0.15, 20.0),
    "hair": (0.08, 16.0),
    "horn": (0.2, 24.0),
}
_SKIN_GLOSS = (0.05, 10.0)


@dataclass(frozen=True)
class Camera:
    """Where the front camera looks from.

    Attributes:
        yfov_deg: vertical field of view.
        zoom: > 1 moves closer (the framed box fills more of the image).
        azimuth_deg: turns the camera about the vertical axis through the
            target; positive swings it towards the character's left.
        elevation_deg: raises the camera (positive looks down on the face).
        target: the point looked at (mocap axes, mm); ``None`` is the middle
            of the character's ``frame`` box.
    """

    yfov_deg: float = 22.0
    zoom: float = 1.0
    azimuth_deg: float = 0.0
    elevation_deg: float = 0.0
    target: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not 1.0 <= self.yfov_deg <= 120.0:
            raise ValueError(f"yfov_deg must be in [1, 120], got {self.yfov_deg}")
        if not self.zoom > 0:
            raise ValueError(f"zoom must be positive, got {self.zoom}")


def _check_size(size: object) -> tuple[int, int]:
    try:
        w, h = (int(s) for s in size)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height), got {size!r}") from None
    if not (8 <= w <= _MAX_SIDE and 8 <= h <= _MAX_SIDE):
        raise ValueError(f"size must be between 8 and {_MAX_SIDE} pixels a side, got {size!r}")
    return w, h


def _check_background(background: object) -> np.ndarray:
    """RGB 0..1 from a 0..255 triple (ints) or a 0..1 triple (floats)."""
    if background is None:
        background = DEFAULT_BACKGROUND
    bg = np.asarray(background, dtype=float)
    if bg.shape != (3,) or not np.all(np.isfinite(bg)):
        raise ValueError(f"background must be an RGB triple, got {background!r}")
    if np.all(bg <= 1.0) and not np.issubdtype(np.asarray(background).dtype, np.integer):
        out = bg
    else:
        out = bg / 255.0
    if out.min() < 0 or out.max() > 1:
        raise ValueError(f"background values must be in 0..255 (or 0..1), got {background!r}")
    return out


def _as_character(character: Character | str) -> Character:
    from .characters import Character, load_character

    if isinstance(character, str):
        return load_character(character)
    if not isinstance(character, Character):
        raise TypeError(f"expected a Character or a character name, got {type(character).__name__}")
    return character


def _weights(weights: object, *, clip: bool, frames: bool) -> np.ndarray | None:
    """Checked blendshape weights, (14,) for one frame or (T, 14) for a sequence."""
    from .characters import check_weights

    if weights is None:
        return None
    w = np.asarray(weights, dtype=float)
    if clip:
        w = np.clip(w, 0.0, 1.0)
    w = check_weights(w)
    if frames and w.ndim != 2:
        raise ValueError(f"weights must be (T, 14) for a sequence, got {w.shape}")
    if not frames and w.ndim != 1:
        raise ValueError(f"weights must be (14,) for one frame, got {w.shape}; see render_sequence")
    return w


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera-to-world pose (OpenGL: the camera looks along its -z, +y up) with z up."""
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, up, -forward, eye
    return pose


_TARGET_DEPTH = 60.0  # the default target sits this far behind the front of the frame box


def camera_pose(
    character: Character | str, camera: Camera | None = None, size: tuple[int, int] = DEFAULT_SIZE
) -> tuple[np.ndarray, float]:
    """The 4x4 camera-to-world pose (OpenGL convention) and the distance to the target.

    The distance is chosen so the character's ``frame`` box (its x and z
    extent, with a small margin) fills the image at ``zoom = 1``. The camera
    sits on the -y side (in front of the face) unless turned by azimuth or
    elevation.
    """
    camera = camera or Camera()
    w, h = _check_size(size)
    box = np.asarray(_as_character(character).frame, dtype=float)
    mid = box.mean(axis=0)
    if camera.target is None:
        target = np.array([mid[0], box[0, 1] + _TARGET_DEPTH, mid[2]])
    else:
        target = np.asarray(camera.target, dtype=float)
    half_h = 0.5 * (box[1, 2] - box[0, 2])
    half_w = 0.5 * (box[1, 0] - box[0, 0])
    tan = np.tan(np.radians(camera.yfov_deg) / 2.0)
    fit = max(half_h, half_w * h / w) * 1.06
    dist = fit / tan / camera.zoom + _TARGET_DEPTH
    az, el = np.radians(camera.azimuth_deg), np.radians(camera.elevation_deg)
    direction = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
    return _look_at(target + dist * direction, target), float(dist)


def project_points(
    character: Character | str,
    xyz: np.ndarray,
    size: tuple[int, int] = DEFAULT_SIZE,
    *,
    camera: Camera | None = None,
) -> np.ndarray:
    """Pixel coordinates (N, 2) as (column, row) of points (N, 3) in a character render."""
    ch = _as_character(character)
    w, h = _check_size(size)
    camera = camera or Camera()
    pose, _ = camera_pose(ch, camera, (w, h))
    pts = np.asarray(xyz, dtype=float).reshape(-1, 3)
    cam = (np.linalg.inv(pose) @ np.c_[pts, np.ones(len(pts))].T).T[:, :3]
    f = 0.5 * h / np.tan(np.radians(camera.yfov_deg) / 2.0)
    col = w / 2.0 + f * cam[:, 0] / -cam[:, 2]
    row = h / 2.0 - f * cam[:, 1] / -cam[:, 2]
    return np.stack([col, row], axis=1)


def _shade(normals: np.ndarray, albedo: np.ndarray, gloss: np.ndarray, style: str) -> np.ndarray:
    """Lit RGBA float32 vertex colours from unit normals and linear albedo."""
    n = normals
    key = n @ _KEY
    if style == "toon":
        irr = 0.58 + 0.34 * _smoothstep(-0.15, 0.1, key) + 0.12 * _smoothstep(0.0, 0.4, n @ _FILL)
        irr = irr + 0.08 * n[:, 2]
    else:

        def wrap(d: np.ndarray, w: float) -> np.ndarray:
            return np.clip((d + w) / (1.0 + w), 0.0, None)

        irr = 0.24 + 0.08 * n[:, 2]
        irr = irr + 0.9 * wrap(key, 0.3) + 0.32 * wrap(n @ _FILL, 0.4) + 0.22 * wrap(n @ _RIM, 0.0)
    col = albedo * irr[:, None]
    spec = gloss[:, 0] * np.clip(n @ _HALF, 0.0, None) ** gloss[:, 1]
    col += spec[:, None]
    out = np.empty((len(n), 4), dtype=np.float32)
    out[:, :3] = np.clip(col, 0.0, 1.0) ** (1.0 / 2.2)
    out[:, 3] = 1.0
    return out


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    """0 below ``e0``, 1 above ``e1``, a cubic ease between."""
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class _Stage:
    """One renderer, scene and camera for one (character, size); the mesh is swapped per frame."""

    def __init__(self, character: Character, size: tuple[int, int]) -> None:
        from .characters._mesh import normals_operator

        pyrender = import_pyrender()
        self.pyrender = pyrender
        self.character = character
        self.size = size
        self.renderer = pyrender.OffscreenRenderer(*size)
        self.scene = pyrender.Scene(bg_color=[0, 0, 0, 1], ambient_light=[0, 0, 0])
        self.cam = pyrender.PerspectiveCamera(yfov=0.5, aspectRatio=size[0] / size[1], znear=10.0)
        self.cam_node = self.scene.add(self.cam, pose=np.eye(4))
        self.camera: Camera | None = None
        self.mesh_node = None
        self.material = pyrender.MetallicRoughnessMaterial(
            baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0, roughnessFactor=1.0
        )
        self.faces = np.ascontiguousarray(character.faces, dtype=np.uint32)
        self.normals_op = normals_operator(character.faces, character.n_vertices)
        self.albedo = (character.colours[:, :3].astype(np.float64) / 255.0) ** 2.2
        gloss = np.tile(np.array(_SKIN_GLOSS), (character.n_vertices, 1))
        for part, value in _GLOSS.items():
            idx = character.parts.get(part)
            if idx is not None and len(idx):
                gloss[idx] = value
        if character.shading == "toon":
            gloss[:, 0] *= 0.3
        self.gloss = gloss

    def set_view(self, camera: Camera, background: np.ndarray) -> None:
        if camera != self.camera:
            pose, dist = camera_pose(self.character, camera, self.size)
            self.cam.yfov = np.radians(camera.yfov_deg)
            self.cam.znear = max(1.0, dist - 400.0)
            self.cam.zfar = dist + 600.0
            self.scene.set_pose(self.cam_node, pose)
            self.camera = camera
        self.scene.bg_color = np.array([*background, 1.0])

    def draw(self, verts: np.ndarray) -> np.ndarray:
        from pyrender.constants import RenderFlags

        from .characters._mesh import vertex_normals

        normals = vertex_normals(verts, self.character.faces, self.normals_op)
        colours = _shade(normals, self.albedo, self.gloss, self.character.shading)
        prim = self.pyrender.Primitive(
            positions=verts.astype(np.float32),
            color_0=colours,
            indices=self.faces,
            material=self.material,
        )
        if self.mesh_node is not None:
            self.scene.remove_node(self.mesh_node)
        self.mesh_node = self.scene.add(self.pyrender.Mesh([prim]))
        colour, _ = self.renderer.render(self.scene, flags=RenderFlags.FLAT)
        return np.ascontiguousarray(colour[:, :, :3])

    def delete(self) -> None:
        try:
            _delete_offscreen(self.renderer)
        except Exception:  # pragma: no cover - the context may already be gone at exit
            pass


_STAGES: OrderedDict[tuple[int, int, int], _Stage] = OrderedDict()


def _stage(character: Character, size: tuple[int, int]) -> _Stage:
    key = (id(character), *size)
    stage = _STAGES.get(key)
    if stage is not None and stage.character is character:
        _STAGES.move_to_end(key)
        return stage
    stage = _Stage(character, size)
    _STAGES[key] = stage
    while len(_STAGES) > _STAGE_CACHE_SIZE:
        _STAGES.popitem(last=False)[1].delete()
    return stage


def clear_render_cache() -> None:
    """Free the cached offscreen renderers (one per character and image size)."""
    while _STAGES:
        _STAGES.popitem()[1].delete()


atexit.register(clear_render_cache)


def render_character(
    character: Character | str,
    weights: object = None,
    size: tuple[int, int] = DEFAULT_SIZE,
    *,
    camera: Camera | None = None,
    background: object = None,
    clip: bool = False,
) -> np.ndarray:
    """Render a character from the front, posed by ``weights`` (14,) or neutral.

    Args:
        character: a :class:`~retarget_lib.characters.Character` or its name.
        weights: the 14 blendshape weights in [0, 1], or ``None`` for neutral.
        size: (width, height) in pixels.
        camera: a :class:`Camera`; the default frames the head from the front.
        background: RGB, 0..255 ints or 0..1 floats.
        clip: clip weights into [0, 1] first (for raw model predictions);
            otherwise values outside raise ``ValueError``.

    Returns:
        (height, width, 3) uint8 image. Renderer and scene are cached per
        (character, size), so repeated calls are fast; the same inputs on the
        same backend give the same pixels.
    """
    ch = _as_character(character)
    wh = _check_size(size)
    w = _weights(weights, clip=clip, frames=False)
    bg = _check_background(background)
    stage = _stage(ch, wh)
    stage.set_view(camera or Camera(), bg)
    return stage.draw(ch.vertices if w is None else ch.pose(w))


def _progress(total: int, progress: bool | None, desc: str):
    from tqdm.auto import tqdm

    show = total >= _PROGRESS_MIN_FRAMES if progress is None else bool(progress)
    return tqdm(total=total, desc=desc, unit="frame", disable=not show, leave=False)


def render_sequence(
    character: Character | str,
    weights: object,
    size: tuple[int, int] = DEFAULT_SIZE,
    *,
    camera: Camera | None = None,
    background: object = None,
    clip: bool = False,
    progress: bool | None = None,
) -> np.ndarray:
    """Render one frame per row of ``weights`` (T, 14): (T, height, width, 3) uint8.

    ``progress`` shows a tqdm bar (``None``: only for 50 frames or more).
    Other arguments as in :func:`render_character`.
    """
    ch = _as_character(character)
    wh = _check_size(size)
    # No None check here: weights=None fails in len() below, as it always has.
    w = cast(np.ndarray, _weights(weights, clip=clip, frames=True))
    bg = _check_background(background)
    stage = _stage(ch, wh)
    stage.set_view(camera or Camera(), bg)
    out = np.empty((len(w), wh[1], wh[0], 3), dtype=np.uint8)
    flat = ch.deltas.reshape(len(ch.deltas), -1)
    base = ch.vertices.reshape(-1)
    with _progress(len(w), progress, f"render {ch.name}") as bar:
        for t in range(len(w)):
            out[t] = stage.draw((base + w[t] @ flat).reshape(-1, 3))
            bar.update()
    return out


def render_naive(
    character: Character | str, weights: object = None, size: tuple[int, int] = DEFAULT_SIZE
) -> np.ndarray:
    """The slow reference: a new pyrender Scene and OffscreenRenderer for one frame.

    Same picture as :func:`render_character`; kept as the benchmark's baseline.
    """
    ch = _as_character(character)
    wh = _check_size(size)
    w = _weights(weights, clip=False, frames=False)
    stage = _Stage(ch, wh)
    try:
        stage.set_view(Camera(), _check_background(None))
        return stage.draw(ch.vertices if w is None else ch.pose(w))
    finally:
        stage.delete()


# --------------------------------------------------------------------------- markers


def marker_bounds(xyz: np.ndarray, pad: float = 0.12) -> tuple[float, float, float, float]:
    """Front-view box (xmin, xmax, zmin, zmax) around all finite markers, padded."""
    pts = np.asarray(xyz, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        raise ValueError("no finite marker positions to frame")
    (x0, z0), (x1, z1) = pts[:, [0, 2]].min(axis=0), pts[:, [0, 2]].max(axis=0)
    span = max(x1 - x0, z1 - z0, 1.0) * (1.0 + 2.0 * pad)
    cx, cz = 0.5 * (x0 + x1), 0.5 * (z0 + z1)
    return (cx - span / 2, cx + span / 2, cz - span / 2, cz + span / 2)


def _marker_names(n: int) -> tuple[str, ...]:
    from .markers import FACE_MARKERS, MARKERS

    if n == len(MARKERS):
        return MARKERS
    if n == len(FACE_MARKERS):
        return FACE_MARKERS
    raise ValueError(f"xyz must hold 53 or 55 markers, got {n}")


def render_markers(
    xyz: np.ndarray,
    size: tuple[int, int] = (256, 256),
    *,
    bounds: tuple[float, float, float, float] | None = None,
    background: object = (24, 26, 30),
    radius: float | None = None,
) -> np.ndarray:
    """Draw the markers seen from the front as dots coloured by Figure 1's groups.

    ``xyz`` is (53, 3) or (55, 3) in mocap axes (x to the subject's left, which
    is the viewer's right from the front, so no mirroring). Eyes are red, the
    lower face green, the upper face blue, head markers grey. Markers with NaN
    (gaps) are left out. ``bounds`` fixes the front-view box (see
    :func:`marker_bounds`) so a sequence keeps one scale. Returns (h, w, 3) uint8.
    """
    from matplotlib.colors import to_rgb

    from .plotting import marker_colours

    pts = np.asarray(xyz, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"xyz must be (53, 3) or (55, 3), got {pts.shape}")
    names = _marker_names(len(pts))
    w, h = _check_size(size)
    bg = _check_background(background)
    x0, x1, z0, z1 = bounds if bounds is not None else marker_bounds(pts)
    scale = min(w / (x1 - x0), h / (z1 - z0))
    cx, cz = 0.5 * (x0 + x1), 0.5 * (z0 + z1)
    r = radius if radius is not None else max(1.5, 0.011 * min(w, h))
    img = np.empty((h, w, 3))
    img[:] = bg
    colours = np.array([to_rgb(c) for c in marker_colours(names)])
    order = np.argsort(-pts[:, 1])  # far markers first, near ones on top
    yy, xx = np.mgrid[0:h, 0:w]
    for i in order:
        if not np.all(np.isfinite(pts[i])):
            continue
        px = w / 2 + (pts[i, 0] - cx) * scale
        pz = h / 2 - (pts[i, 2] - cz) * scale
        a0, a1 = int(max(0, np.floor(pz - r - 2))), int(min(h, np.ceil(pz + r + 2)))
        b0, b1 = int(max(0, np.floor(px - r - 2))), int(min(w, np.ceil(px + r + 2)))
        if a0 >= a1 or b0 >= b1:
            continue
        d = np.hypot(xx[a0:a1, b0:b1] + 0.5 - px, yy[a0:a1, b0:b1] + 0.5 - pz)
        alpha = np.clip(r + 0.5 - d, 0.0, 1.0)[..., None]
        img[a0:a1, b0:b1] = img[a0:a1, b0:b1] * (1 - alpha) + colours[i] * alpha
    return np.round(img * 255).astype(np.uint8)


# --------------------------------------------------------------------------- figure 1


@lru_cache(maxsize=256)
def _text(text: str, width: int, height: int, size: float, rotate: bool = False) -> np.ndarray:
    """Dark text centred on white, (height, width) float 0..1 coverage of ink."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width / 100.0, height / 100.0), dpi=100)
    FigureCanvasAgg(fig)
    fig.text(
        0.5,
        0.5,
        text,
        ha="center",
        va="center",
        fontsize=size,
        rotation=90 if rotate else 0,
        color="black",
    )
    fig.canvas.draw()
    # fig.canvas is the FigureCanvasAgg made above; the stub types it as the base canvas.
    rgba = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float) / 255.0  # type: ignore[attr-defined]
    ink = 1.0 - rgba.mean(axis=2)
    ink.setflags(write=False)
    return ink


def _paste_text(canvas: np.ndarray, y: int, x: int, ink: np.ndarray) -> None:
    h, w = ink.shape
    region = canvas[y : y + h, x : x + w].astype(float)
    region *= 1.0 - ink[..., None] * 0.85
    canvas[y : y + h, x : x + w] = np.round(region).astype(np.uint8)


@dataclass(frozen=True)
class _Layout:
    n_rows: int
    w: int
    h: int
    pad: int = 8
    header: int = 28
    label: int = 26
    title: int = 0

    @property
    def width(self) -> int:
        return self.label + 3 * self.w + 4 * self.pad

    @property
    def height(self) -> int:
        return self.title + self.header + self.n_rows * (self.h + self.pad) + self.pad

    def cell(self, row: int, col: int) -> tuple[int, int]:
        return (
            self.title + self.header + row * (self.h + self.pad),
            self.label + self.pad + col * (self.w + self.pad),
        )


def _figure_frame(
    layout: _Layout,
    tiles: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    names: list[str],
    labels: tuple[str, ...],
    title: str | None,
) -> np.ndarray:
    canvas = np.full((layout.height, layout.width, 3), 255, dtype=np.uint8)
    fs = max(7.0, min(13.0, layout.w / 22.0))
    if title:
        _paste_text(canvas, 0, 0, _text(title, layout.width, layout.title, fs + 1.5))
    heads = (labels[0], "motion capture", labels[1])
    for col, text in enumerate(heads):
        y, x = layout.cell(0, col)
        _paste_text(canvas, layout.title, x, _text(text, layout.w, layout.header, fs))
    for row, (a, mk, b) in enumerate(tiles):
        for col, img in enumerate((a, mk, b)):
            y, x = layout.cell(row, col)
            canvas[y : y + layout.h, x : x + layout.w] = img
        y, _ = layout.cell(row, 0)
        _paste_text(
            canvas, y, 0, _text(names[row], layout.label + layout.pad, layout.h, fs, rotate=True)
        )
    return canvas


def _figure_inputs(characters, size) -> tuple[list, tuple[int, int]]:
    if isinstance(characters, str) or not hasattr(characters, "__iter__"):
        characters = [characters]
    chars = [_as_character(c) for c in characters]
    if not chars:
        raise ValueError("figure1 needs at least one character")
    return chars, _check_size(size)


def _tiles(chars, wa, markers: np.ndarray, wb, wh, camera, background) -> list[tuple]:
    """One row of Figure 1 per character: (method A, the markers, method B)."""
    return [
        (
            render_character(c, wa, wh, camera=camera, background=background),
            markers,
            render_character(c, wb, wh, camera=camera, background=background),
        )
        for c in chars
    ]


def figure1(
    characters,
    weights_a: object,
    xyz: np.ndarray,
    weights_b: object,
    labels: tuple[str, str] = ("RBFN", "RNN"),
    size: tuple[int, int] = (256, 256),
    *,
    title: str | None = None,
    camera: Camera | None = None,
    background: object = None,
    bounds: tuple[float, float, float, float] | None = None,
    clip: bool = False,
) -> np.ndarray:
    """The thesis's Figure 1 for one frame: per character, method A | markers | method B.

    Args:
        characters: Characters or names (one row each), e.g. ``("human", "cartoon", "beast")``.
        weights_a, weights_b: the two methods' 14 weights for this frame.
        xyz: the frame's motion capture, (53, 3) or (55, 3); drawn in the middle,
            coloured by region (eyes red, lower face green, upper face blue).
        labels: column titles of the two methods.
        size: (width, height) of each tile.
        title: optional line above everything.
        bounds: the marker panel's front-view box (see :func:`marker_bounds`);
            ``None`` fits this frame's markers.
        camera, background, clip: as in :func:`render_character`.

    Returns:
        (H, W, 3) uint8 image.
    """
    chars, wh = _figure_inputs(characters, size)
    if len(labels) != 2:
        raise ValueError(f"labels must be two strings, got {labels!r}")
    wa = _weights(weights_a, clip=clip, frames=False)
    wb = _weights(weights_b, clip=clip, frames=False)
    tiles = _tiles(chars, wa, render_markers(xyz, wh, bounds=bounds), wb, wh, camera, background)
    layout = _Layout(len(chars), *wh, title=34 if title else 0)
    return _figure_frame(layout, tiles, [c.name for c in chars], tuple(labels), title)


def figure1_sequence(
    characters,
    weights_a: object,
    xyz: np.ndarray,
    weights_b: object,
    labels: tuple[str, str] = ("RBFN", "RNN"),
    size: tuple[int, int] = (256, 256),
    *,
    title: str | None = None,
    camera: Camera | None = None,
    background: object = None,
    clip: bool = False,
    progress: bool | None = None,
) -> np.ndarray:
    """:func:`figure1` for every frame: weights (T, 14), xyz (T, 53|55, 3) -> (T, H, W, 3).

    The marker panel keeps one scale for the whole sequence.
    """
    chars, wh = _figure_inputs(characters, size)
    # No None check here: None weights fail in len() below, as they always have.
    wa = cast(np.ndarray, _weights(weights_a, clip=clip, frames=True))
    wb = cast(np.ndarray, _weights(weights_b, clip=clip, frames=True))
    pts = np.asarray(xyz, dtype=float)
    if pts.ndim != 3 or pts.shape[2] != 3:
        raise ValueError(f"xyz must be (T, 53 or 55, 3), got {pts.shape}")
    if not len(wa) == len(wb) == len(pts):
        raise ValueError(f"frame counts differ: {len(wa)}, {len(pts)} and {len(wb)}")
    bounds = marker_bounds(pts)
    layout = _Layout(len(chars), *wh, title=34 if title else 0)
    out = np.empty((len(pts), layout.height, layout.width, 3), dtype=np.uint8)
    names = [c.name for c in chars]
    with _progress(len(pts), progress, "figure 1") as bar:
        for t in range(len(pts)):
            markers = render_markers(pts[t], wh, bounds=bounds)
            tiles = _tiles(chars, wa[t], markers, wb[t], wh, camera, background)
            out[t] = _figure_frame(layout, tiles, names, tuple(labels), title)
            bar.update()
    return out


# --------------------------------------------------------------------------- files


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


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Offscreen rendering check.")
    parser.add_argument("--check", action="store_true", help="render one frame and report")
    args = parser.parse_args(argv)
    if not args.check:
        parser.print_help()
        return 2
    try:
        platform, image = check()
    except RenderUnavailableError as exc:
        print(f"renderer: NOT working: {exc}", file=sys.stderr)
        return 1
    print(
        f"renderer: pyrender offscreen works through {platform} ({image.shape[1]}x{image.shape[0]})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
