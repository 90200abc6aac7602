"""Retargeted weights in the formats engines and DCC tools import: CSV, glTF 2.0 binary, C3D.

* :func:`write_weights_csv`: one row per frame, the time then the 14
  weights, on Unity's 0-100 scale (the thesis's Appendix A.2) or 0-1;
* :func:`write_glb`: a character as a glTF 2.0 binary file (``.glb``): its
  mesh with vertex colours, its 14 blendshapes as morph targets (named in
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
from pathlib import Path

import numpy as np

from .characters import Character, check_weights, unity_weights
from .iemocap import Mocap
from .markers import BLENDSHAPES
from .store import written_atomically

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
    path = Path(path)
    header = ",".join(("time", *BLENDSHAPES))
    with written_atomically(path) as tmp, tmp.open("w") as f:
        f.write(header + "\n")
        body = np.char.add(np.char.mod("%.6f", t), "")
        cols = [np.char.mod("%.4f", w[:, k]) for k in range(w.shape[1])]
        rows = body
        for col in cols:
            rows = np.char.add(np.char.add(rows, ","), col)
        f.write("\n".join(rows.tolist()) + "\n")
    return path


def _gltf_axes(mm: np.ndarray) -> np.ndarray:
    """Mocap axes in mm (+x left, +y back, +z up) -> glTF's metres (+x, +y up, +z towards the front)."""
    return np.stack([mm[..., 0], mm[..., 2], -mm[..., 1]], axis=-1) / 1000.0


def glb_bytes(character: Character, weights: np.ndarray | None = None, fps: float = 120.0) -> bytes:
    """The bytes of a ``.glb`` of ``character`` with ``weights (T, 14)`` as its animation (see :func:`write_glb`)."""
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
    for k in range(len(BLENDSHAPES)):
        d = _gltf_axes(character.deltas[k]).astype(np.float32)
        targets.append({"POSITION": add(d, "VEC3", _FLOAT, _ARRAY, **bounds(d))})
    mesh = {
        "name": character.name,
        "primitives": [{"attributes": {"POSITION": position, "COLOR_0": colour}, "indices": indices,
                        "targets": targets, "mode": 4}],
        "weights": [0.0] * len(BLENDSHAPES),
        "extras": {"targetNames": list(BLENDSHAPES)},
    }  # fmt: skip
    gltf: dict = {
        "asset": {"version": "2.0", "generator": "retarget_lib"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": character.name, "mesh": 0}],
        "meshes": [mesh],
    }
    if weights is not None:
        w = check_weights(weights).astype(np.float32)
        if w.ndim != 2 or len(w) < 1:
            raise ValueError(f"weights must be (T, 14) with T >= 1, got {w.shape}")
        times = (np.arange(len(w)) / fps).astype(np.float32)
        t_acc = add(times, "SCALAR", _FLOAT, min=[float(times[0])], max=[float(times[-1])])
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
    path: str | Path, character: Character, weights: np.ndarray | None = None, fps: float = 120.0
) -> Path:
    """Write ``character`` as a glTF 2.0 binary, its weights ``(T, 14)`` animated at ``fps``; returns the path.

    Axes become glTF's (metres, +y up, the face towards +z); the morph
    targets are the 14 blendshapes in :data:`~retarget_lib.markers.BLENDSHAPES`
    order, named in ``meshes[0].extras.targetNames``.
    """
    data = glb_bytes(character, weights, fps)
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
