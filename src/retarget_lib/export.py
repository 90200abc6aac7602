"""Retargeted weights in the formats engines and DCC tools import: CSV, glTF 2.0 binary, C3D.

* :func:`write_weights_csv`: one row per frame, the time then the 14
  weights, on Unity's 0-100 scale (the thesis's Appendix A.2) or 0-1;
* :func:`write_live_link_csv`: the face model's 53 controls as ARKit's 52
  shapes, in the CSV layout of Epic's Live Link Face app;
* :func:`write_glb`: a character as a glTF 2.0 binary file (``.glb``): its
  mesh with vertex colours, its blendshapes as morph targets (named in
  the mesh's ``extras.targetNames``, the convention Blender and three.js
  read) and the weights as a linear animation of the morph weights;
* :func:`write_c3d`: a :class:`~retarget_lib.iemocap.Mocap` as a C3D file
  (through ``ezc3d``), for trying the command on the synthetic session.

Every writer writes a temporary file beside the target and renames it into
place, so an error leaves no partial file behind.
"""

from __future__ import annotations

import json
import struct
import warnings
from pathlib import Path

import numpy as np

from .cache import written_atomically
from .characters import Character, check_weights, unity_weights
from .iemocap import Mocap
from .markers import BLENDSHAPES

SCALES = ("unity", "unit")
"""CSV weight scales: ``unity`` is 0-100, ``unit`` is 0-1."""

_FLOAT, _UINT, _UBYTE = 5126, 5125, 5121  # glTF component types
_ARRAY, _ELEMENTS = 34962, 34963  # glTF buffer view targets


def write_weights_csv(
    path: str | Path, time: np.ndarray, weights: np.ndarray, scale: str = "unity"
) -> Path:
    """Write ``weights (T, 14)`` with their ``time (T,)`` in seconds as CSV; returns the path.

    The header is ``time`` and the 14 blendshape names; weights have four
    decimals (on 0-100: within 5e-7 of the value), times six.
    """
    if scale not in SCALES:
        raise ValueError(f"scale must be one of {SCALES}, not {scale!r}")
    w = unity_weights(weights) if scale == "unity" else check_weights(weights)
    t = np.asarray(time, dtype=np.float64)
    if w.ndim != 2 or t.shape != (len(w),):
        raise ValueError(f"time must be (T,) and weights (T, 14), got {t.shape} and {w.shape}")
    return _write_csv(Path(path), ("time", *BLENDSHAPES), [np.char.mod("%.6f", t)], w, "%.4f")


class WeightsFileError(ValueError):
    """A weights CSV that cannot be read; the message names the file and the line."""


def read_weights_csv(
    path: str | Path, fps: float | None = None
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Read a CSV of :func:`write_weights_csv` or :func:`write_live_link_csv`.

    Returns the times ``(T,)`` in seconds, the weights on 0-1 and their
    names: the thesis's 14 (``(T, 14)``; a 0-100 file is recognised by a
    value above 1) or the face model's 53 controls (``(T, 53)``, each
    split control taking its ARKit shape's value). A Live Link Face
    timecode counts frames on the app's base of 60 a second (``FF`` from 00
    to 59, the part of a frame after the dot), whatever the take's rate; a
    file this library wrote before it followed the app counts them at the
    take's own rate (:func:`_timecode_base` tells them apart); ``fps``
    gives the base instead.

    Live Link Face files are read as the app writes them: either spelling
    of the count's column (``BlendShapeCount``, ``BlendshapeCount``); a row
    of a frame where the app lost the face (``timecode,0``) is a row of NaN
    (:func:`fill_untracked` fills them); values up to
    :data:`LIVE_LINK_SLACK` outside 0-1 are clipped with a warning that
    says how many. Raises :class:`WeightsFileError` naming the file and the line.
    """
    from .facekit import ARKIT_NAMES

    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise WeightsFileError(f"{path}: cannot read it ({e})") from None
    if len(lines) < 2:
        raise WeightsFileError(f"{path}: expected a header and at least one row of weights")
    header = lines[0].split(",")
    live_link = header[2:] == list(LIVE_LINK_FACE) and header[:2] in (
        ["Timecode", "BlendShapeCount"], ["Timecode", "BlendshapeCount"],
    )  # fmt: skip
    if not live_link and header != ["time", *BLENDSHAPES]:
        raise WeightsFileError(
            f"{path}, line 1: expected the header of `retarget solve`: time,{','.join(BLENDSHAPES)} "
            "(or Live Link Face's Timecode,BlendShapeCount,...)"
        )
    stamps, rows = [], []
    for i, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        try:
            if live_link and len(cells) == 2 and cells[1].strip() == "0":  # the face was lost
                stamps.append(_timecode(cells[0]))
                rows.append([np.nan] * len(LIVE_LINK_FACE))
                continue
            if len(cells) != len(header):
                raise ValueError(f"{len(cells)} values where the header has {len(header)}")
            stamps.append(_timecode(cells[0]) if live_link else (float(cells[0]), 0.0))
            rows.append([float(c) for c in cells[2 if live_link else 1 :]])
        except ValueError as e:
            raise WeightsFileError(f"{path}, line {i}: {e}") from None
    values, stamp = np.array(rows), np.array(stamps)
    tracked = ~np.isnan(values).all(axis=1) if live_link else np.ones(len(values), bool)
    if not tracked.any():
        raise WeightsFileError(f"{path}: the app lost the face in every frame: no weights")
    if not np.isfinite(values[tracked]).all():
        raise WeightsFileError(f"{path}: the weights must be finite numbers")
    if live_link:
        rate = fps or _timecode_base(stamp)
        time = stamp[:, 0] + stamp[:, 1] / rate
        shapes = values[:, :LIVE_LINK_SHAPES]  # the rotations after them may be negative
        kept = shapes[tracked]
        if kept.min() < -LIVE_LINK_SLACK or kept.max() > 1.0 + LIVE_LINK_SLACK:
            raise WeightsFileError(
                f"{path}: weights must lie in 0-1 (those up to {LIVE_LINK_SLACK} beyond are clipped)"
            )
        outside = (shapes < 0.0) | (shapes > 1.0)
        if outside.any():
            warnings.warn(
                f"{path}: {int(outside.sum())} values in {int(outside.any(axis=1).sum())} frames "
                "lay just outside 0-1 and were clipped",
                stacklevel=2,
            )
            values[:, :LIVE_LINK_SHAPES] = np.clip(shapes, 0.0, 1.0)
        values = live_link_controls(values)
        names = ARKIT_NAMES
    else:
        time = stamp[:, 0]
        values = values / (100.0 if values.max() > 1.0 else 1.0)
        names = BLENDSHAPES
    if np.any(np.diff(time) <= 0):
        back = int(np.argmax(np.diff(time) <= 0)) + 3  # the file's line of the row
        what = "timecode" if live_link else "time"
        raise WeightsFileError(
            f"{path}, line {back}: its {what} does not come after the one before"
        )
    if np.nanmin(values) < 0 or np.nanmax(values) > 1.0:
        raise WeightsFileError(f"{path}: weights must lie in 0-1 (or 0-100 for Unity's scale)")
    return time, values, names


def _timecode_base(stamp: np.ndarray) -> float:
    """The rate at which a Live Link Face file's timecodes count frames: the app's 60, or an old one's.

    ``stamp`` is ``(T, 2)``: whole seconds, then frames into the second.
    This library once counted frames at the take's own rate, ``00`` up to
    one below it, in whole frames. A file whose frame numbers pass 59 is
    read so; so is one whose every complete second holds its frames 0 to
    n - 1, each once, for n under 60 (the app writes a 30 fps take's frames
    as 0, 2, 4, ..., and a faster take's with fractions).
    """
    largest = float(stamp[:, 1].max() // 1)
    if largest >= LIVE_LINK_FPS:
        return largest + 1
    frames = stamp[:, 1]
    seconds = np.unique(stamp[:, 0])
    complete = seconds[1:-1]  # the first and the last second of a take may be cut
    if len(complete) and np.all(frames == np.floor(frames)):
        counts = [np.sort(frames[stamp[:, 0] == sec]) for sec in complete]
        n = len(counts[0])
        if n < LIVE_LINK_FPS and all(np.array_equal(c, np.arange(n)) for c in counts):
            return float(n)
    return LIVE_LINK_FPS


def fill_untracked(time: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, int]:
    """``weights (T, K)`` with their NaN rows (frames where tracking was lost) filled, and how many.

    A lost frame between two tracked ones takes the linear interpolation of
    their weights at its ``time``; one before the first or after the last
    tracked frame holds that frame's weights.
    """
    w = np.array(weights, dtype=np.float64)
    lost = np.isnan(w).all(axis=1)
    if lost.all():
        raise ValueError("fill_untracked: no frame was tracked")
    if lost.any():
        t = np.asarray(time, dtype=np.float64)
        for k in range(w.shape[1]):
            w[lost, k] = np.interp(t[lost], t[~lost], w[~lost, k])
    return w, int(lost.sum())


def _timecode(code: str) -> tuple[float, float]:
    """``HH:MM:SS:FF.fff`` as (whole seconds, frames into the second)."""
    parts = code.split(":")
    if len(parts) != 4:
        raise ValueError(f"timecode {code!r} is not HH:MM:SS:FF.fff")
    hours, minutes, seconds = (int(p) for p in parts[:3])
    return hours * 3600.0 + minutes * 60.0 + seconds, float(parts[3])


def _write_csv(
    path: Path, header: tuple[str, ...], first: list[np.ndarray], values: np.ndarray, fmt: str
) -> Path:
    """Write ``header``, then rows of the string columns ``first`` and the columns of ``values``.

    One ``%`` format per row (a tenth of the time of numpy's string arrays for
    Live Link Face's 61 columns), so the text is what ``fmt % value`` gives.
    """
    line = ",".join(["%s"] * len(first) + [fmt] * values.shape[1]) + "\n"
    heads = [np.asarray(col).tolist() for col in first]
    with written_atomically(path) as tmp, tmp.open("w") as f:
        f.write(",".join(header) + "\n")
        f.writelines(
            line % (*lead, *row) for *lead, row in zip(*heads, values.tolist(), strict=True)
        )
    return path


LIVE_LINK_FACE: tuple[str, ...] = (
    "EyeBlinkLeft", "EyeLookDownLeft", "EyeLookInLeft", "EyeLookOutLeft", "EyeLookUpLeft",
    "EyeSquintLeft", "EyeWideLeft", "EyeBlinkRight", "EyeLookDownRight", "EyeLookInRight",
    "EyeLookOutRight", "EyeLookUpRight", "EyeSquintRight", "EyeWideRight", "JawForward",
    "JawRight", "JawLeft", "JawOpen", "MouthClose", "MouthFunnel", "MouthPucker", "MouthRight",
    "MouthLeft", "MouthSmileLeft", "MouthSmileRight", "MouthFrownLeft", "MouthFrownRight",
    "MouthDimpleLeft", "MouthDimpleRight", "MouthStretchLeft", "MouthStretchRight",
    "MouthRollLower", "MouthRollUpper", "MouthShrugLower", "MouthShrugUpper", "MouthPressLeft",
    "MouthPressRight", "MouthLowerDownLeft", "MouthLowerDownRight", "MouthUpperUpLeft",
    "MouthUpperUpRight", "BrowDownLeft", "BrowDownRight", "BrowInnerUp", "BrowOuterUpLeft",
    "BrowOuterUpRight", "CheekPuff", "CheekSquintLeft", "CheekSquintRight", "NoseSneerLeft",
    "NoseSneerRight", "TongueOut", "HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw",
    "LeftEyePitch", "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll",
)  # fmt: skip
"""The columns of a Live Link Face CSV after ``Timecode`` and ``BlendshapeCount``: ARKit's 52
shapes in the app's order, then the head's and the eyes' rotations (61 in all)."""

LIVE_LINK_SHAPES = 52
"""Live Link Face's columns that are ARKit's shapes (the first 52; the rotations follow)."""

LIVE_LINK_FPS = 60.0
"""The base on which Live Link Face's timecodes count frames, whatever the take's rate."""

LIVE_LINK_SLACK = 0.05
"""How far outside 0-1 a Live Link Face value may lie (ARKit's tracking overshoots a little)
before the file is refused rather than clipped."""


def live_link_matrix() -> np.ndarray:
    """``(53, 61)``: the face model's controls (:data:`~retarget_lib.facekit.ARKIT_NAMES`) to
    Live Link Face's columns.

    A column ``XyzLeft`` or ``XyzRight`` is the control ``xyz_L`` or ``xyz_R``
    and ``Xyz`` the control ``xyz``; ``BrowInnerUp`` and ``CheekPuff``,
    which the model splits into a left and a right control, are their mean.
    ``TongueOut`` (the model has no tongue shape) and the rotations stay 0:
    head motion is removed before the solve, and no marker sits on an eyeball.
    """
    from .facekit import CONTROL

    m = np.zeros((len(CONTROL), len(LIVE_LINK_FACE)))
    for j, column in enumerate(LIVE_LINK_FACE):
        stem = column[0].lower() + column[1:]
        for side, suffix in (("Left", "_L"), ("Right", "_R")):
            if stem.endswith(side) and stem[: -len(side)] + suffix in CONTROL:
                m[CONTROL[stem[: -len(side)] + suffix], j] = 1.0
        if stem in CONTROL:
            m[CONTROL[stem], j] = 1.0
        elif stem + "_L" in CONTROL:
            m[[CONTROL[stem + "_L"], CONTROL[stem + "_R"]], j] = 0.5
    return m


def live_link_controls(columns: np.ndarray) -> np.ndarray:
    """``(T, 53)`` controls from Live Link Face's ``(T, 61)`` columns, each from its ARKit shape's.

    A split control (``browInnerUp_L`` and ``_R``, ``cheekPuff_L`` and ``_R``)
    takes the value of its one ARKit shape, so ``live_link_controls(c @
    live_link_matrix())`` is ``c`` with each split pair replaced by its mean:
    what a Live Link Face CSV keeps of the 53 controls.
    """
    return np.asarray(columns)[:, np.argmax(live_link_matrix() > 0, axis=1)]


def live_link_timecodes(time: np.ndarray, start: str = "00:00:00:00.000") -> list[str]:
    """Live Link Face's timecodes ``HH:MM:SS:FF.mmm`` of times ``(T,)`` in seconds after ``start``.

    The app counts frames on a 60 base whatever the take's rate: ``FF`` from
    00 to 59, then the part of a frame after the dot, in thousandths (a
    120 fps take's second frame is ``00:00:00:00.500``). ``start`` is the
    first frame's timecode in the same convention.
    """
    try:
        whole_s, frame = _timecode(start)
    except ValueError as e:
        raise ValueError(f"start timecode: {e}") from None
    if not 0 <= frame < LIVE_LINK_FPS:
        raise ValueError(f"start timecode {start!r}: its frames run from 00 to 59.999")
    base = whole_s * LIVE_LINK_FPS + frame  # in 60ths of a second
    ticks = np.rint((base + np.asarray(time, dtype=np.float64) * LIVE_LINK_FPS) * 1000)
    frames, milli = np.divmod(ticks.astype(np.int64), 1000)
    seconds, ff = np.divmod(frames, int(LIVE_LINK_FPS))
    return [
        f"{s // 3600:02d}:{s // 60 % 60:02d}:{s % 60:02d}:{f:02d}.{m:03d}"
        for s, f, m in zip(seconds.tolist(), ff.tolist(), milli.tolist(), strict=True)
    ]


def write_live_link_csv(
    path: str | Path, time: np.ndarray, controls: np.ndarray, start: str = "00:00:00:00.000"
) -> Path:
    """Write the 53 control weights ``(T, 53)`` as a Live Link Face CSV; returns the path.

    The layout of the CSV that Epic's Live Link Face app exports (and
    Unreal's importer, Blender and Maya add-ons read): ``Timecode``
    (:func:`live_link_timecodes`, the first frame at ``start``),
    ``BlendshapeCount`` (61, in the current app's spelling), then the
    :data:`LIVE_LINK_FACE` columns on 0-1 with eight decimals
    (:func:`live_link_matrix` maps the controls).
    """
    from .facekit import ARKIT_NAMES

    w = check_weights(controls, len(ARKIT_NAMES))
    t = np.asarray(time, dtype=np.float64)
    if w.ndim != 2 or t.shape != (len(w),):
        raise ValueError(f"time must be (T,) and controls (T, 53), got {t.shape} and {w.shape}")
    code = live_link_timecodes(t - t[0] if len(t) else t, start)
    count = np.full(len(w), str(len(LIVE_LINK_FACE)))
    return _write_csv(
        Path(path), ("Timecode", "BlendshapeCount", *LIVE_LINK_FACE),
        [np.array(code), count], w @ live_link_matrix(), "%.8f",
    )  # fmt: skip


def _gltf_axes(mm: np.ndarray) -> np.ndarray:
    """Mocap axes in mm (+x left, +y back, +z up) -> glTF's metres (+x, +y up, +z towards the front)."""
    return np.stack([mm[..., 0], mm[..., 2], -mm[..., 1]], axis=-1) / 1000.0


def glb_bytes(
    character: Character,
    weights: np.ndarray | None = None,
    fps: float = 120.0,
    times: np.ndarray | None = None,
) -> bytes:
    """The bytes of a ``.glb`` of ``character`` with ``weights (T, K)`` as its animation (see :func:`write_glb`)."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    chunks: list[bytes] = []
    views: list[dict] = []
    accessors: list[dict] = []

    def add(
        array: np.ndarray, kind: str, component: int, target: int | None = None, **extra: object
    ) -> int:
        data = np.ascontiguousarray(array).tobytes()
        offset = sum(len(c) for c in chunks)
        chunks.append(data + b"\0" * (-len(data) % 4))
        view: dict = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        views.append(view)
        count = len(array)
        accessors.append({"bufferView": len(views) - 1, "componentType": component, "count": count,
                          "type": kind, **extra})  # fmt: skip
        return len(accessors) - 1

    def bounds(a: np.ndarray) -> dict[str, list[float]]:
        return {"min": a.min(axis=0).tolist(), "max": a.max(axis=0).tolist()}

    verts = _gltf_axes(character.vertices).astype(np.float32)
    position = add(verts, "VEC3", _FLOAT, _ARRAY, **bounds(verts))
    colour = add(character.colours.astype(np.uint8), "VEC4", _UBYTE, _ARRAY, normalized=True)
    indices = add(
        np.asarray(character.faces, dtype=np.uint32).reshape(-1), "SCALAR", _UINT, _ELEMENTS
    )
    targets = []
    for k in range(len(character.names)):
        d = _gltf_axes(character.deltas[k]).astype(np.float32)
        targets.append({"POSITION": add(d, "VEC3", _FLOAT, _ARRAY, **bounds(d))})
    mesh = {
        "name": character.name,
        "primitives": [{"attributes": {"POSITION": position, "COLOR_0": colour}, "indices": indices,
                        "targets": targets, "mode": 4}],
        "weights": [0.0] * len(character.names),
        "extras": {"targetNames": list(character.names)},
    }  # fmt: skip
    gltf: dict = {
        "asset": {"version": "2.0", "generator": "retarget_lib"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": character.name, "mesh": 0}],
        "meshes": [mesh],
    }
    if weights is not None:
        k = len(character.names)
        w = check_weights(weights, k).astype(np.float32)
        if w.ndim != 2 or len(w) < 1:
            raise ValueError(f"weights must be (T, {k}) with T >= 1, got {w.shape}")
        if times is None:
            keys = (np.arange(len(w)) / fps).astype(np.float32)
        else:
            given = np.asarray(times, dtype=np.float64)
            if given.shape != (len(w),) or np.any(np.diff(given) <= 0):
                raise ValueError(
                    f"times must be (T,) = ({len(w)},) and increasing, got shape {given.shape}"
                )
            keys = (given - given[0]).astype(np.float32)
        t_acc = add(keys, "SCALAR", _FLOAT, min=[float(keys[0])], max=[float(keys[-1])])
        w_acc = add(w.reshape(-1), "SCALAR", _FLOAT)
        gltf["animations"] = [{
            "name": "retargeted",
            "samplers": [{"input": t_acc, "output": w_acc, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}],
        }]  # fmt: skip
    binary = b"".join(chunks)
    gltf["buffers"] = [{"byteLength": len(binary)}]
    gltf["bufferViews"] = views
    gltf["accessors"] = accessors
    text = json.dumps(gltf, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return b"".join([
        struct.pack("<III", 0x46546C67, 2, total),
        struct.pack("<II", len(text), 0x4E4F534A), text,
        struct.pack("<II", len(binary), 0x004E4942), binary,
    ])  # fmt: skip


def write_glb(
    path: str | Path,
    character: Character,
    weights: np.ndarray | None = None,
    fps: float = 120.0,
    times: np.ndarray | None = None,
) -> Path:
    """Write ``character`` as a glTF 2.0 binary, its weights ``(T, K)`` animated at ``fps``; returns the path.

    ``times (T,)`` in seconds, where given, are the key times instead (from
    the first, which is 0), so that frames a take dropped stay where they were.

    Axes become glTF's (metres, +y up, the face towards +z); the morph
    targets are the character's K blendshapes in the order of its ``names``
    (the thesis's 14, or the 53 controls of
    :func:`~retarget_lib.characters.scan_controls`), named in
    ``meshes[0].extras.targetNames``.
    """
    data = glb_bytes(character, weights, fps, times)
    path = Path(path)
    with written_atomically(path) as tmp:
        tmp.write_bytes(data)
    return path


def write_c3d(path: str | Path, mocap: Mocap, units: str = "mm") -> Path:
    """Write ``mocap`` as a C3D file (float points, its marker names as labels); returns the path.

    ``units`` (``mm``, ``cm`` or ``m``) scales the millimetres of ``mocap``
    and is written to ``POINT:UNITS``. Missing values stay NaN (ezc3d marks
    them invalid).
    """
    import ezc3d

    from .capture import UNITS_MM

    if units not in UNITS_MM:
        raise ValueError(f"units must be one of {tuple(UNITS_MM)}, not {units!r}")
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(mocap.fps)]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(mocap.names)
    c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    points = np.ones((4, len(mocap.names), len(mocap)))
    points[:3] = (mocap.xyz / UNITS_MM[units]).transpose(2, 1, 0)
    c["data"]["points"] = points
    if len(mocap) > 0xFFFF:  # past what the header's 16 bits count; readers look here instead
        c.add_parameter("POINT", "LONG_FRAMES", [float(len(mocap))])
    path = Path(path)
    with written_atomically(path) as tmp:
        named = tmp.with_name(tmp.name + ".c3d")  # ezc3d adds ".c3d" to any other name
        try:
            c.write(str(named))
            named.replace(tmp)
        finally:
            named.unlink(missing_ok=True)
    return path
