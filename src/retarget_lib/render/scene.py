"""The scene: the book's characters rendered from the front with soft light.

:func:`render_character` and :func:`render_sequence` draw a character
(:mod:`retarget_lib.characters`); one offscreen renderer and scene is kept per
(character, image size), so sequences do not rebuild anything per frame.
:func:`render_naive` builds everything anew for each frame (the benchmark's
baseline).

Lighting is computed per vertex in numpy (smooth normals, a soft key light,
fill, rim and a sky/ground ambient, in linear light, then gamma-encoded) and
pyrender draws the lit vertex colours with its flat (unlit) shader. With a
software rasteriser (OSMesa or EGL on llvmpipe) this is several times faster
than pyrender's per-pixel PBR shader and looks the same on meshes this dense.
"""

from __future__ import annotations

import atexit
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from ..markers import BLENDSHAPES
from .gl import _delete_offscreen, import_pyrender

if TYPE_CHECKING:
    from ..characters import Character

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
    from ..characters import Character, load_character

    if isinstance(character, str):
        return load_character(character)
    if not isinstance(character, Character):
        raise TypeError(f"expected a Character or a character name, got {type(character).__name__}")
    return character


def _weights(
    weights: object, *, clip: bool, frames: bool, n: int = len(BLENDSHAPES)
) -> np.ndarray | None:
    """Checked blendshape weights, (n,) for one frame or (T, n) for a sequence."""
    from ..characters import check_weights

    if weights is None:
        return None
    w = np.asarray(weights, dtype=float)
    if clip:
        w = np.clip(w, 0.0, 1.0)
    w = check_weights(w, n)
    if frames and w.ndim != 2:
        raise ValueError(f"weights must be (T, {n}) for a sequence, got {w.shape}")
    if not frames and w.ndim != 1:
        raise ValueError(
            f"weights must be ({n},) for one frame, got {w.shape}; see render_sequence"
        )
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
        from ..characters._mesh import normals_operator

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

        from ..characters._mesh import vertex_normals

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
    w = _weights(weights, clip=clip, frames=False, n=len(ch.names))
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
    w = cast(np.ndarray, _weights(weights, clip=clip, frames=True, n=len(ch.names)))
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
    w = _weights(weights, clip=False, frames=False, n=len(ch.names))
    stage = _Stage(ch, wh)
    try:
        stage.set_view(Camera(), _check_background(None))
        return stage.draw(ch.vertices if w is None else ch.pose(w))
    finally:
        stage.delete()
