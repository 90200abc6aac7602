"""A C3D writer for the tests, byte by byte, so that files of every kind can be made here.

The C3D format (c3d.org's specification): a 512-byte header block, parameter
blocks from block 2 (groups and their parameters), then the points, frame by
frame, four values a point (x, y, z and a residual word, negative where the
point is invalid). ``ezc3d`` writes only one kind of file (Intel, floats, the
labels it holds, consistent counts); real capture systems write others, and
these tests need each of them without committing a capture file: the three
processor types (Intel, DEC, MIPS), points stored as integers, more labels
than points, labels past 255 in ``POINT:LABELS2``, header frame counts that
disagree with ``POINT:FRAMES``, and a ``SUBJECTS`` group.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np

PROCESSORS = {"intel": 84, "dec": 85, "mips": 86}


def _float_bytes(values: np.ndarray, processor: str) -> bytes:
    """Float32 values as the processor stores them (DEC's F-float: IEEE times 4, halves swapped)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if processor == "mips":
        return v.astype(">f4").tobytes()
    if processor == "intel":
        return v.astype("<f4").tobytes()
    raw = (v * 4.0).astype("<f4").view(np.uint8).reshape(-1, 4)
    return raw[:, [2, 3, 0, 1]].tobytes()


def _int_format(processor: str) -> str:
    return ">" if processor == "mips" else "<"


def _record(
    name: str, group: int, kind: int, dims: tuple[int, ...], data: bytes, processor: str, last: bool
) -> bytes:
    """One parameter record (``group`` > 0) or group record (``group`` < 0, ``kind`` unused)."""
    e = _int_format(processor)
    head = struct.pack("bb", len(name), group) + name.encode()
    if group < 0:
        body = struct.pack("B", 0)  # no description
    else:
        body = struct.pack("bB", kind, len(dims)) + bytes(dims) + data + struct.pack("B", 0)
    offset = 0 if last else 2 + len(body)
    return head + struct.pack(e + "h", offset) + body


def _value(value: object, processor: str) -> tuple[int, tuple[int, ...], bytes]:
    """(type, dims, bytes) of a parameter's value: str, list of str, list of int or of float."""
    e = _int_format(processor)
    if isinstance(value, str):
        return -1, (len(value),), value.encode()
    items = list(value)  # type: ignore[call-overload]
    if items and isinstance(items[0], str):
        width = max(len(s) for s in items)
        return -1, (width, len(items)), b"".join(s.ljust(width).encode() for s in items)
    if items and isinstance(items[0], float):
        return 4, (len(items),), _float_bytes(np.array(items), processor)
    return 2, (len(items),), b"".join(struct.pack(e + "h", int(i)) for i in items)


def write_raw_c3d(
    path: Path,
    xyz: np.ndarray,
    labels: Sequence[str],
    rate: float,
    *,
    processor: str = "intel",
    scale: float = -1.0,
    units: str = "mm",
    header_frames: tuple[int, int] | None = None,
    labels2_from: int | None = None,
    subjects: Sequence[str] = (),
    invalid: np.ndarray | None = None,
    scalars: bool = False,
) -> Path:
    """Write ``xyz (T, M, 3)`` as a C3D file of ``labels`` (as many as M or more), and return ``path``.

    ``scale`` < 0 stores floats (``POINT:SCALE``), > 0 integers of that size
    in ``units``. ``header_frames`` (first, last) replaces the header's true
    frame fields; ``labels2_from`` puts the labels from that one on in
    ``POINT:LABELS2``; ``subjects`` writes a ``SUBJECTS`` group whose label
    prefixes are ``<name>:``; ``invalid (T, M)`` marks points invalid
    (residual -1; NaN in ``xyz`` does too). ``scalars`` writes ``POINT:USED``,
    ``FRAMES``, ``SCALE``, ``RATE`` and ``DATA_START`` without dimensions, as
    most writers do, instead of as one-element arrays.
    """
    t, m, _ = xyz.shape
    lost = np.isnan(xyz).any(axis=2) if invalid is None else invalid | np.isnan(xyz).any(axis=2)
    e = _int_format(processor)
    names = list(labels)
    point: list[tuple[str, object]] = [
        ("USED", [m]), ("FRAMES", [t]), ("SCALE", [float(scale)]), ("RATE", [float(rate)]),
        ("DATA_START", [0]), ("UNITS", units),
        ("LABELS", names[:labels2_from] if labels2_from is not None else names),
    ]  # fmt: skip
    if labels2_from is not None:
        point.append(("LABELS2", names[labels2_from:]))
    groups: list[tuple[str, list[tuple[str, object]]]] = [("POINT", point)]
    if subjects:
        groups.append(("SUBJECTS", [("NAMES", list(subjects)),
                                    ("LABEL_PREFIXES", [f"{s}:" for s in subjects]),
                                    ("USED", [len(subjects)])]))  # fmt: skip

    def parameters(data_start: int) -> bytes:
        out = b""
        records = [(g, gid, None) for gid, (g, _) in enumerate(groups, start=1)]
        records += [(g, gid, p) for gid, (g, ps) in enumerate(groups, start=1) for p in ps]
        for k, (group, gid, param) in enumerate(records):
            last = k == len(records) - 1
            if param is None:
                out += _record(group, -gid, 0, (), b"", processor, last)
            else:
                name, value = param
                value = [data_start] if name == "DATA_START" else value
                kind, dims, data = _value(value, processor)
                if scalars and name in ("USED", "FRAMES", "SCALE", "RATE", "DATA_START"):
                    dims = ()
                out += _record(name, gid, kind, dims, data, processor, last)
        return out

    blocks = -(-(4 + len(parameters(0))) // 512)
    start = 2 + blocks
    body = parameters(start)
    section = struct.pack("BBBB", 1, 0x50, blocks, PROCESSORS[processor]) + body
    section += b"\0" * (blocks * 512 - len(section))
    first, last = header_frames if header_frames is not None else (1, t)
    header = struct.pack("BB", 2, 0x50) + struct.pack(e + "HHHHH", m, 0, first, last, 10)
    header += _float_bytes(np.array([scale]), processor) + struct.pack(e + "HH", start, 0)
    header += _float_bytes(np.array([rate]), processor)
    header += b"\0" * (512 - len(header))
    values = np.zeros((t, m, 4))
    values[..., :3] = np.nan_to_num(xyz)
    values[..., 3] = np.where(lost, -1.0, 0.0)
    if scale < 0:
        data = _float_bytes(values, processor)
    else:
        ints = np.round(values[..., :3] / scale)
        words = np.concatenate([ints, np.where(lost, -1, 0)[..., None]], axis=2).astype(np.int64)
        data = words.astype(e + "i2").tobytes()
    path.write_bytes(header + section + data)
    return path
