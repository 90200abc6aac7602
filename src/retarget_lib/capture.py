"""Reading someone's own facial capture: C3D, TRC, CSV or IEMOCAP text, into IEMOCAP's 55 markers.

:func:`read_capture` opens a file by its extension and returns a
:class:`~retarget_lib.iemocap.Mocap` in the library's conventions: the 55
markers of :data:`retarget_lib.markers.MARKERS` in millimetres, in the order
of a ``MOCAP_rotated`` file.

* ``.txt``: IEMOCAP's ``MOCAP_rotated`` text (:func:`retarget_lib.iemocap.read_mocap`);
* ``.c3d``: the standard binary file of optical capture, read with ``ezc3d``
  (units from ``POINT:UNITS``, rate from ``POINT:RATE``), or with the ``c3d``
  package where ezc3d cannot (the MIPS processor type); the labels of
  ``POINT:LABELS``, ``LABELS2``, ... up to the points the data holds;
  several subjects' markers (``Subject:Label``), of which ``subject=`` picks one;
* ``.trc``: Motion Analysis's tab-separated text (units and rate from its header;
  PathFileType 3 and 4, rows that leave out their empty cells, frame numbers
  from any start, blank-separated fields; see :func:`_read_trc`);
* ``.csv``: a header ``frame,time,<name>_x,<name>_y,<name>_z,...`` (or
  ``<name>:X`` style), one row per frame; units must be given.

:func:`read_markers` reads any of them as the file has it, face or not.
Other marker sets come in through a mapping (:func:`read_mapping`, JSON or
TOML: their names to IEMOCAP's), and names are matched with IEMOCAP's
spelling variants. Units (mm, cm, m) come from the file or ``units=``; a face
whose size is not a face's in millimetres (a unit mismatch) is an error.
Every error is a :class:`CaptureError` naming the file and, where it can, the
line, the frame or the marker.

A capture stands in its room's frame. :func:`remove_head_motion` holds the
skull still (every frame aligned to the first by the head markers), and
:func:`clean_upright` cleans the take as the thesis does with its face turned
:func:`upright`, into IEMOCAP's head frame whose axes the cleaning's rules
read, and then turns it back: what comes out stays in the capture's own frame.
"""

from __future__ import annotations

import csv
import json
import struct
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import align
from .iemocap import Mocap, read_mocap
from .markers import (
    FACE_MARKERS,
    HEAD_MARKERS,
    MARKERS,
    UnknownMarkerError,
    canonical_name,
    neutral_layout,
)

UNITS_MM: dict[str, float] = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
"""Millimetres per unit, for the units a capture may use."""

FORMATS = (".txt", ".c3d", ".trc", ".csv")
"""The extensions :func:`read_capture` reads."""

FACE_SIZE_MM = (25.0, 200.0)
"""Range of a face's size (root-mean-square distance of the 53 face markers from their centroid, mm)
within which a capture counts as being in millimetres; an adult face measures about 50 to 70."""


class CaptureError(ValueError):
    """A capture file that cannot be read as a face: names the file, and the line, frame or marker."""


def _read_table(path: Path, what: str) -> object:
    """The contents of a TOML (by its extension) or JSON file; a CaptureError names the file."""
    try:
        text = path.read_text()
    except OSError as e:
        raise CaptureError(f"{path}: cannot read the {what} ({e.strerror})") from None
    try:
        return tomllib.loads(text) if path.suffix.lower() == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise CaptureError(f"{path}: not a valid {path.suffix[1:].upper()} {what}: {e}") from None


def read_mapping(path: str | Path) -> dict[str, str]:
    """A marker mapping from a JSON or TOML file: ``{their name: IEMOCAP name}``.

    In TOML the pairs may sit at the top level or under a ``[markers]`` table.
    Every IEMOCAP name must be one of the 55 (in any spelling variant) and
    name at most one of theirs.
    """
    path = Path(path)
    raw = _read_table(path, "marker mapping")
    if isinstance(raw, dict) and isinstance(raw.get("markers"), dict):
        raw = raw["markers"]
    if not isinstance(raw, dict) or not all(isinstance(v, str) for v in raw.values()):
        raise CaptureError(f"{path}: a mapping is a table of 'their name' = 'IEMOCAP name' strings")
    out: dict[str, str] = {}
    used: dict[str, str] = {}
    for theirs, ours in raw.items():
        try:
            name = canonical_name(ours)
        except UnknownMarkerError:
            raise CaptureError(
                f"{path}: {theirs!r} maps to {ours!r}, which is not an IEMOCAP marker "
                f"(expected one of {', '.join(MARKERS)})"
            ) from None
        if name in used:
            raise CaptureError(f"{path}: {used[name]!r} and {theirs!r} both map to {name}")
        used[name] = theirs
        out[str(theirs).strip()] = name
    return out


def read_poses(path: str | Path, n_frames: int, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The frames of a calibration take where the actor holds each pose, from JSON or TOML.

    Each of ``"neutral"`` and ``names`` maps to a ``[first, last]`` pair of
    1-based frame numbers (inclusive) or a list of such pairs, for example
    ``{"neutral": [1, 240], "smile": [[300, 360], [900, 950]], ...}``.
    Returns 0-based row indices per pose (as
    :meth:`~retarget_lib.rig.Rig.from_calibration` takes them).
    """
    path = Path(path)
    raw = _read_table(path, "poses")
    if not isinstance(raw, dict):
        raise CaptureError(f"{path}: poses are a table of 'pose name' = [first, last] frames")
    expected = ("neutral", *names)
    unknown = sorted(set(raw) - set(expected))
    missing = [n for n in expected if n not in raw]
    if unknown or missing:
        raise CaptureError(
            f"{path}: "
            + "; ".join(
                ([f"unknown pose {', '.join(map(repr, unknown))}"] if unknown else [])
                + ([f"no frames for {', '.join(missing)}"] if missing else [])
            )
            + f" (expected {', '.join(expected)})"
        )
    out: dict[str, np.ndarray] = {}
    for pose, spans in raw.items():
        pairs = (
            spans if isinstance(spans, list) and spans and isinstance(spans[0], list) else [spans]
        )
        rows = []
        for pair in pairs:
            ok = isinstance(pair, list) and len(pair) == 2 and all(type(f) is int for f in pair)
            if not ok or not 1 <= pair[0] <= pair[1] <= n_frames:
                raise CaptureError(
                    f"{path}: pose {pose!r}: {pair!r} is not a [first, last] pair of frames "
                    f"between 1 and {n_frames}"
                )
            rows.append(np.arange(pair[0] - 1, pair[1]))
        out[pose] = np.concatenate(rows)
    return out


def subjects(names: Sequence[str]) -> list[str]:
    """The subjects of a capture's marker ``names``: the prefixes before a colon, in order of appearance."""
    found: dict[str, None] = {}
    for name in names:
        if ":" in name:
            found.setdefault(name.strip().rsplit(":", 1)[0], None)
    return list(found)


def _one_subject(
    path: Path, names: list[str], xyz: np.ndarray, subject: str | None
) -> tuple[list[str], np.ndarray]:
    """The markers of one subject of a capture that may hold several (``Subject:Label``)."""
    every = subjects(names)
    if subject is None:
        if len(every) > 1:
            raise CaptureError(
                f"{path}: {len(every)} subjects ({', '.join(every)}); pick one with --subject NAME"
            )
        return names, xyz
    if subject not in every:
        held = f"its subjects are {', '.join(every)}" if every else "its labels name no subject"
        raise CaptureError(f"{path}: --subject {subject}: {held}")
    keep = [k for k, n in enumerate(names) if n.strip().rsplit(":", 1)[0] == subject and ":" in n]
    return [names[k] for k in keep], xyz[:, keep]


def _bare(name: str) -> str:
    """A marker label without blanks or a subject prefix (C3D and TRC often write ``Actor:LBRO1``)."""
    return name.strip().rsplit(":", 1)[-1]


def _to_iemocap(
    path: Path, names: list[str], xyz: np.ndarray, mapping: Mapping[str, str] | None
) -> np.ndarray:
    """Reorder ``xyz (T, M, 3)`` of markers ``names`` into the 55 of ``MARKERS`` (NaN where absent)."""
    index: dict[str, int] = {}
    for k, raw in enumerate(names):
        name = _bare(raw)
        if mapping is not None:
            if name not in mapping:
                continue
            ours = mapping[name]
        else:
            try:
                ours = canonical_name(name)
            except UnknownMarkerError:
                continue
        if ours in index:
            raise CaptureError(
                f"{path}: marker {ours} appears twice ({names[index[ours]]!r} and {raw!r})"
            )
        index[ours] = k
    missing = [m for m in FACE_MARKERS if m not in index]
    if len(missing) == len(FACE_MARKERS) and mapping is None:
        shown = ", ".join(n.strip() for n in names[:8]) + (", ..." if len(names) > 8 else "")
        raise CaptureError(
            f"{path}: none of its {len(names)} markers ({shown or 'none'}) is one of IEMOCAP's "
            "53 face markers: not a facial capture in IEMOCAP's layout (`retarget info` shows "
            "what it holds; --mapping renames the markers of a face in that layout)"
        )
    if missing:
        hint = "; give a mapping of your names to IEMOCAP's (--mapping)" if mapping is None else ""
        raise CaptureError(
            f"{path}: {len(missing)} of the 53 IEMOCAP face markers are missing: "
            f"{', '.join(missing)} (the file has {', '.join(n.strip() for n in names) or 'no markers'}){hint}"
        )
    if mapping is not None:
        unknown = sorted(set(mapping) - {_bare(n) for n in names})
        if unknown:
            raise CaptureError(
                f"{path}: the mapping names markers the file does not have: {', '.join(unknown)}"
            )
    out = np.full((len(xyz), len(MARKERS), 3), np.nan)
    for name, k in index.items():
        out[:, MARKERS.index(name)] = xyz[:, k]
    return out


def _c3d_labels(path: Path, groups: Sequence[Sequence[str]], points: int) -> list[str]:
    """The labels of a C3D's ``points`` from ``POINT:LABELS``, ``LABELS2``, ... in turn.

    Capture systems often list more labels than ``POINT:USED`` (the points
    the data holds): those past it are left out.
    """
    names = [str(n).strip() for group in groups for n in group]
    if len(names) < points:
        raise CaptureError(
            f"{path}: POINT:LABELS (with LABELS2 ...) names {len(names)} markers, "
            f"the data holds {points}"
        )
    return names[:points]


def _ezc3d_points(path: Path) -> tuple[dict, np.ndarray]:
    """The parameters of a C3D and its points ``(4, M, T)`` as ``ezc3d`` reads them."""
    import ezc3d

    c = ezc3d.c3d(str(path))
    data = np.asarray(c["data"]["points"], dtype=np.float64)  # (4, M, T), NaN where invalid
    if data.ndim != 3:
        raise CaptureError(f"{path}: the points are not (4, markers, frames) but {data.shape}")
    with path.open("rb") as f:
        head = f.read(12)
    last = struct.unpack("<H", head[8:10])[0] if len(head) == 12 else 0
    if last == 0xFFFF:  # more frames than the header's 16 bits count: ezc3d stops there
        return c["parameters"], _long_points(path, c, data)
    return c["parameters"], data


def _declared_frames(path: Path) -> int | None:
    """``POINT:FRAMES`` as the file writes it (ezc3d gives the frames it could read instead).

    Read with the ``c3d`` package, which parses only the header and the
    parameters here. Where the header's frame fields disagree with it, the
    parameter counts, as both packages read the points by it.
    """
    import c3d

    try:
        with path.open("rb") as f, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            param = c3d.Reader(f).get("POINT:FRAMES")
    except Exception:  # a header the c3d package cannot parse: ezc3d's reading stands
        return None
    if param is None:
        return None
    return int(param.float_value if param.bytes_per_element == 4 else param.uint16_value)


def _package_points(path: Path) -> tuple[dict, np.ndarray]:
    """What :func:`_ezc3d_points` gives, read with the pure-Python ``c3d`` package instead.

    It reads the processor types ezc3d does not (MIPS, the big-endian SGI
    format). The parameters are given in ezc3d's layout, as far as they
    are read here: ``POINT`` (``LABELS``, ``LABELS2``, ..., ``RATE``,
    ``UNITS``) and ``SUBJECTS``.
    """
    import c3d

    params: dict[str, dict[str, dict[str, list]]] = {"POINT": {}, "SUBJECTS": {}}
    with path.open("rb") as f, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found in file."
        reader = c3d.Reader(f)
        for group, names in params.items():
            found = reader.get(group)
            for key in list(found.param_keys()) if found is not None else []:
                names[key] = {"value": _package_values(found.get(key))}
        frames = [points for _, points, _ in reader.read_frames()]
    points = np.array(frames, dtype=np.float64).reshape(
        len(frames), -1, 5
    )  # x, y, z, residual, cameras
    xyz = points[..., :3]
    xyz[points[..., 3] < 0] = np.nan  # a residual of -1 marks the point invalid
    data = np.concatenate([xyz, points[..., 3:4]], axis=2).transpose(2, 1, 0)
    params["POINT"].setdefault("RATE", {"value": [reader.point_rate]})
    return params, data


def _package_values(param: Any) -> list:
    """A parameter of the ``c3d`` package as a list: strings, floats or integers.

    A parameter without dimensions is a single value (writers store
    ``POINT:USED``, ``RATE``, ``SCALE`` so); one string has one dimension.
    """
    kind, dims = param.bytes_per_element, param.dimensions
    if kind == -1:
        if len(dims) < 2:
            return [param.string_value.strip()]
        return [s.strip() for s in param.string_array.ravel()]
    if kind not in (1, 2, 4):
        return []
    name = {4: "float", 2: "int16", 1: "int8"}[kind]  # the package reads each kind by its name
    if not dims:
        return [getattr(param, f"{name}_value")]
    return getattr(param, f"{name}_array").ravel().tolist()


def _read_c3d(path: Path) -> tuple[list[str], np.ndarray, float, str | None]:
    try:
        params, data = _ezc3d_points(path)
    except CaptureError:
        raise
    except Exception as first:  # ezc3d raises RuntimeErrors (or IOError) for what it cannot read
        try:
            params, data = _package_points(path)
        except Exception as second:
            raise CaptureError(
                f"{path}: not a readable C3D file (ezc3d: {first}; the c3d package: {second})"
            ) from None
    declared = _declared_frames(path)  # both packages read a file cut short without a word
    if declared is not None and data.shape[2] < declared:
        raise CaptureError(
            f"{path}: truncated: POINT:FRAMES declares {declared} frames, the file holds {data.shape[2]}"
        )
    point = params["POINT"]
    groups = [point[key]["value"] for key in _label_keys(point)]
    names = _c3d_labels(path, groups, data.shape[1])
    units = point.get("UNITS", {}).get("value") or [None]
    rate = float(np.asarray(point["RATE"]["value"]).ravel()[0])
    group = params.get("SUBJECTS", {})
    prefixes = [str(p).strip() for p in group.get("LABEL_PREFIXES", {}).get("value", [])]
    uses = group.get("USES_PREFIXES", {}).get("value", [1])
    if uses and int(np.asarray(uses).ravel()[0]) != 0:  # 0: the labels carry no prefix
        names = [_prefixed(name, prefixes) for name in names]
    return names, data[:3].transpose(2, 1, 0), rate, units[0]


def _label_keys(point: Mapping) -> list[str]:
    """``LABELS``, ``LABELS2``, ``LABELS3`` ... as far as the group has them."""
    keys = ["LABELS"]
    while f"LABELS{len(keys) + 1}" in point:
        keys.append(f"LABELS{len(keys) + 1}")
    return keys


def _prefixed(name: str, prefixes: Sequence[str]) -> str:
    """``name`` with its subject's prefix (from ``SUBJECTS:LABEL_PREFIXES``) ended by a colon.

    The longest prefix that starts ``name`` counts; a name that already has
    the colon is kept as it is.
    """
    for prefix in sorted((p for p in prefixes if p), key=len, reverse=True):
        if name.startswith(prefix):
            rest = name[len(prefix) :]
            return name if prefix.endswith(":") or rest.startswith(":") else f"{prefix}:{rest}"
    return name


def _long_points(path: Path, c: dict, data: np.ndarray) -> np.ndarray:
    """All frames of a C3D longer than 65,535 frames, read from its data block (float points only).

    The frame count is ``POINT:LONG_FRAMES`` where the file has it, else what
    the data block's size holds; a file whose points are stored as integers
    or that has analog channels is refused rather than cut short.
    """
    point = c["parameters"]["POINT"]
    n_points = data.shape[1]
    scale = float(np.asarray(point["SCALE"]["value"]).ravel()[0])
    analog = c["header"]["analogs"]["size"] if "analogs" in c["header"] else 0
    start = (int(np.asarray(point["DATA_START"]["value"]).ravel()[0]) - 1) * 512
    stored = (path.stat().st_size - start) // (16 * n_points) if n_points else 0
    long = point.get("LONG_FRAMES", {}).get("value")
    frames = int(np.asarray(long).ravel()[0]) if long is not None and len(long) else stored
    if frames <= data.shape[2]:
        return data
    if scale >= 0 or analog:
        raise CaptureError(
            f"{path}: {frames} frames, more than a C3D header counts, stored as integers or with "
            "analog channels: not supported; export it in parts or with float points"
        )
    if stored < frames:
        raise CaptureError(
            f"{path}: truncated: POINT:LONG_FRAMES declares {frames} frames, the file holds {stored}"
        )
    block = np.fromfile(path, dtype="<f4", count=frames * n_points * 4, offset=start).reshape(
        frames, n_points, 4
    )
    out = block.astype(np.float64).transpose(2, 1, 0)  # (4, M, T), as ezc3d gives it
    out[:3, block[:, :, 3].T < 0] = np.nan  # a negative residual marks a point invalid
    return out


TRC_PATH_TYPES = ("3", "4")
"""The ``PathFileType`` values of the TRC files :func:`read_capture` reads (same layout)."""


def _trc_cells(line: str) -> list[str]:
    """A TRC line's fields: split at tabs, or at runs of blanks where the line has no tab."""
    return line.split("\t") if "\t" in line else line.split()


def _read_trc(path: Path) -> tuple[list[str], np.ndarray, float, str | None]:
    """A TRC file's marker names, points ``(T, M, 3)``, rate and units.

    Its layout is five header lines (``PathFileType`` 3 or 4; the names of
    the header values; their values; ``Frame#``, ``Time`` and the marker
    names; the coordinate names), then a row per frame: its number, its time
    and three coordinates per marker, empty where the marker was lost. Fields
    are tab-separated, or separated by blanks in a file with no tab. A row
    may leave out the empty cells at its end (Motion Analysis writes a frame
    where every marker was lost as its number and time only), and blank
    lines may come before and after the rows, not among them. Frames may be
    numbered from any start; a frame number left out is a frame where every
    marker is lost, so the rows keep their times.
    """
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise CaptureError(f"{path}: not a text file, so not a TRC file") from None
    if len(lines) < 5:
        raise CaptureError(
            f"{path}: a TRC file has 5 header lines, this one has {len(lines)} lines"
        )
    kind = _trc_cells(lines[0])
    if not kind or kind[0].strip() != "PathFileType":
        raise CaptureError(
            f"{path}, line 1: a TRC file starts with PathFileType, not {lines[0][:40]!r}"
        )
    if len(kind) > 1 and kind[1].strip() not in TRC_PATH_TYPES:
        raise CaptureError(
            f"{path}, line 1: PathFileType {kind[1].strip()}; the types read are {', '.join(TRC_PATH_TYPES)}"
        )
    keys, values = _trc_cells(lines[1]), _trc_cells(lines[2])
    header = dict(zip((k.strip() for k in keys), (v.strip() for v in values), strict=False))
    try:
        rate = float(header.get("DataRate") or header["CameraRate"])
    except (KeyError, ValueError):
        raise CaptureError(f"{path}, line 3: no DataRate in the header") from None
    names = [n.strip() for n in _trc_cells(lines[3])[2:] if n.strip()]
    if not names:
        raise CaptureError(f"{path}, line 4: no marker names after Frame# and Time")
    width = 2 + 3 * len(names)
    numbered = [(k, line) for k, line in enumerate(lines[5:], start=6)]
    while numbered and not numbered[0][1].strip():  # blank lines before the first frame
        numbered.pop(0)
    while numbered and not numbered[-1][1].strip():  # and after the last
        numbered.pop()
    frames: list[int] = []
    rows: list[list[float]] = []
    blank = 0  # the number of a blank line after the last frame read, if any
    for number, line in numbered:
        if not line.strip():
            blank = blank or number
            continue
        cells = [c.strip() for c in _trc_cells(line)]
        while len(cells) > width and not cells[-1]:  # empty cells after the last marker's
            cells.pop()
        # A row may stop after a whole marker (the empty cells of the lost markers after it
        # left out); with blanks between the fields, lost markers cannot be told apart at all,
        # so such a row holds every marker or none.
        try:
            float(cells[0])
        except ValueError:
            raise CaptureError(
                f"{path}, line {number}: not a frame ({line.strip()[:40]!r}): a frame's row "
                "starts with its number"
            ) from None
        whole = (len(cells) - 2) % 3 == 0 and ("\t" in line or len(cells) in (2, width))
        if len(cells) < 2 or len(cells) > width or not whole:
            raise CaptureError(
                f"{path}, line {number}: {len(cells)} fields, expected the frame number, the "
                f"time and three coordinates for each of up to {len(names)} markers"
                + ("" if "\t" in line else " (all of them, in a file without tabs)")
            )
        try:
            frame = float(cells[0])
            coords = [float(v) if v else np.nan for v in cells[2:width]]
            if not np.isfinite(frame):
                raise ValueError(f"frame number {cells[0]!r} is not a number")
        except ValueError as e:
            raise CaptureError(f"{path}, line {number}: {e}") from None
        if frame != int(frame) or (frames and frame <= frames[-1]):
            after = f" after frame {frames[-1]}" if frames else ""
            raise CaptureError(
                f"{path}, line {number}: frame number {cells[0]}{after}; frames are whole "
                "numbers, each above the one before"
            )
        if blank:  # what follows a blank line reads as a frame: the blank line is misplaced
            raise CaptureError(f"{path}, line {blank}: a blank line among the frames")
        frames.append(int(frame))
        rows.append(coords + [np.nan] * (width - 2 - len(coords)))
    if not rows:
        return names, np.zeros((0, len(names), 3)), rate, header.get("Units")
    span = frames[-1] - frames[0] + 1
    if span > 4 * len(rows):
        raise CaptureError(
            f"{path}: frames {frames[0]} to {frames[-1]} in only {len(rows)} rows: more frames "
            "left out than written, so the frame numbers cannot be trusted"
        )
    declared = header.get("NumFrames", "")
    if declared.isdigit() and span < int(declared):
        raise CaptureError(
            f"{path}: truncated: the header declares {declared} frames, the file holds {span}"
        )
    xyz = np.full((span, len(names), 3), np.nan)
    xyz[np.array(frames) - frames[0]] = np.array(rows, dtype=np.float64).reshape(
        len(rows), len(names), 3
    )
    xyz[np.isnan(xyz).any(axis=2)] = np.nan  # a marker with a coordinate missing is lost
    return names, xyz, rate, header.get("Units")


def _read_csv(path: Path, fps: float | None) -> tuple[list[str], np.ndarray, float, str | None]:
    with path.open(newline="") as f:
        table = list(csv.reader(f))
    if not table:
        raise CaptureError(f"{path}: the file is empty")
    head = [h.strip() for h in table[0]]
    coords = [h for h in head if h.lower() not in ("frame", "time")]
    if len(coords) % 3:
        raise CaptureError(
            f"{path}, line 1: {len(coords)} coordinate columns, not three per marker"
        )
    names = []
    for k in range(0, len(coords), 3):
        stems = {c.rstrip("xyzXYZ").rstrip("_:.") for c in coords[k : k + 3]}
        if len(stems) != 1:
            raise CaptureError(
                f"{path}, line 1: columns {coords[k : k + 3]} are not one marker's x, y, z"
            )
        names.append(stems.pop())
    cols = [head.index(c) for c in coords]
    rows = []
    for number, row in enumerate(table[1:], start=2):
        if not row:
            continue
        try:
            rows.append([float(row[c]) if row[c].strip() else np.nan for c in cols])
        except (ValueError, IndexError):
            raise CaptureError(f"{path}, line {number}: expected {len(head)} numbers") from None
    time = None
    if "time" in (h.lower() for h in head):
        t = head.index(next(h for h in head if h.lower() == "time"))
        time = np.array([float(r[t]) for r in table[1:] if r])
    rate = (
        fps
        if fps is not None
        else (1.0 / np.median(np.diff(time)) if time is not None and len(time) > 1 else None)
    )
    if rate is None:
        raise CaptureError(f"{path}: no time column to take the frame rate from; give it (--fps)")
    return (
        names,
        np.array(rows, dtype=np.float64).reshape(len(rows), len(names), 3),
        float(rate),
        None,
    )


def face_size(xyz: np.ndarray) -> float:
    """:func:`retarget_lib.align.face_size` of the take's median face (in the capture's units)."""
    face = np.nanmedian(xyz[:, : len(FACE_MARKERS)], axis=0)
    face = face[np.isfinite(face).all(axis=1)]
    return align.face_size(face) if len(face) else 0.0


@dataclass(frozen=True)
class Markers:
    """What a capture file holds, in its own names and units (:func:`read_markers`).

    Attributes:
        names: the markers' labels as the file writes them (``Subject:Label`` kept).
        xyz: ``(T, M, 3)`` in the file's units, NaN where a marker was lost.
        fps: frames per second.
        units: the file's own units (``None`` where it says none).
    """

    names: tuple[str, ...]
    xyz: np.ndarray
    fps: float
    units: str | None


def read_markers(path: str | Path, *, fps: float | None = None) -> Markers:
    """Read any capture :func:`read_capture` reads, whatever its markers: face or not, any layout.

    ``fps`` gives the frame rate where the file has none (CSV without a time
    column) and overrides the file's. Raises :class:`CaptureError` naming the
    file and, where it can, the line.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise CaptureError(f"{path}: unknown capture format {suffix!r}; expected one of {FORMATS}")
    if not path.is_file():
        raise CaptureError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise CaptureError(f"{path}: the file is empty")
    file_units: str | None
    if suffix == ".txt":
        try:
            mocap = read_mocap(path)
        except ValueError as e:
            raise CaptureError(str(e)) from None
        names, xyz, rate, file_units = list(mocap.names), mocap.xyz, mocap.fps, "mm"
    elif suffix == ".c3d":
        names, xyz, rate, file_units = _read_c3d(path)
    elif suffix == ".trc":
        names, xyz, rate, file_units = _read_trc(path)
    else:
        names, xyz, rate, file_units = _read_csv(path, fps)
    if fps is not None:
        rate = float(fps)
    if len(xyz) == 0:
        raise CaptureError(f"{path}: the file holds no frames")
    if not rate > 0:
        raise CaptureError(f"{path}: the frame rate must be positive, got {rate}")
    units = file_units.strip().lower() if file_units and file_units.strip() else None
    return Markers(tuple(names), xyz, float(rate), units)


def read_capture(
    path: str | Path,
    *,
    mapping: Mapping[str, str] | str | Path | None = None,
    units: str | None = None,
    fps: float | None = None,
    subject: str | None = None,
) -> Mocap:
    """Read a capture into IEMOCAP's 55 markers, in millimetres (see the module).

    Args:
        path: a ``.txt`` (IEMOCAP), ``.c3d``, ``.trc`` or ``.csv`` file.
        mapping: their marker names to IEMOCAP's (a dict or a JSON/TOML file).
        units: ``"mm"``, ``"cm"`` or ``"m"``; overrides the file's (needed for CSV).
        fps: the frame rate, where the file gives none.
        subject: which subject's markers (labels ``Subject:Label``), where the
            file holds several (:func:`subjects`).

    Raises:
        CaptureError: naming the file and what is wrong with it.
    """
    path = Path(path)
    if units is not None and units not in UNITS_MM:
        raise CaptureError(f"units must be one of {tuple(UNITS_MM)}, not {units!r}")
    table = read_mapping(mapping) if isinstance(mapping, str | Path) else mapping
    held = read_markers(path, fps=fps)
    chosen = units or held.units
    if chosen not in UNITS_MM:
        raise CaptureError(
            f"{path}: units {chosen!r} unknown; give them (--units mm, cm or m)"
            if chosen
            else f"{path}: the file does not say its units; give them (--units mm, cm or m)"
        )
    names, xyz = _one_subject(path, list(held.names), held.xyz, subject)
    out = _to_iemocap(path, names, xyz, table) * UNITS_MM[chosen]
    lost = [m for i, m in enumerate(FACE_MARKERS) if np.isnan(out[:, i]).all()]
    if lost:
        raise CaptureError(f"{path}: marker {', '.join(lost)} is missing (NaN) in every frame")
    size = face_size(out)
    lo, hi = FACE_SIZE_MM
    if not lo <= size <= hi:
        raise CaptureError(
            f"{path}: in {chosen} the face measures {size:.4g} mm across its markers (root-mean-square "
            f"distance from their centre), where a face measures {lo:g} to {hi:g} mm; wrong units? "
            f"(the file says {held.units!r}; --units overrides it)"
        )
    frame = np.arange(1, len(out) + 1, dtype=np.int64)
    return Mocap(frame=frame, time=(frame - 1) / held.fps, xyz=out, names=MARKERS, fps=held.fps)


def remove_head_motion(mocap: Mocap, reference: int = 0) -> Mocap:
    """Undo head motion with the head markers: align every frame rigidly to frame ``reference``.

    The rigid fit (rotation and translation, least squares) uses the markers
    that move with the skull, not with the face: the two head markers, the
    forehead and the nose bridge. Frames are then translated so that TNOSE
    sits at the origin, as in IEMOCAP's ``MOCAP_rotated`` files.
    """
    rigid = [MARKERS.index(n) for n in (*HEAD_MARKERS, "FH1", "FH2", "FH3", "MH")]
    xyz = mocap.xyz.copy()
    ref = xyz[reference, rigid]  # (R, 3)
    pts = xyz[:, rigid]  # (T, R, 3)
    ok = np.isfinite(pts).all(axis=2) & np.isfinite(ref).all(axis=1)  # (T, R)
    fit = ok.sum(axis=1) >= 3  # frames with enough rigid markers; the others stay as they are
    w = ok[fit, :, None].astype(float)
    a = np.where(ok[fit, :, None], pts[fit], 0.0)
    b = np.where(ok[fit, :, None], ref[None], 0.0)
    count = w.sum(axis=1, keepdims=True)
    ma, mb = a.sum(axis=1, keepdims=True) / count, b.sum(axis=1, keepdims=True) / count
    cov = np.einsum("tri,trj->tij", (b - mb) * w, (a - ma) * w)  # (T, 3, 3), batched Kabsch
    u, _, vt = np.linalg.svd(cov)
    sign = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= sign[:, None]
    rot = u @ vt
    xyz[fit] = np.einsum("tmj,tij->tmi", xyz[fit] - ma, rot) + mb
    nose = xyz[:, MARKERS.index("TNOSE")]
    xyz -= np.where(np.isfinite(nose), nose, 0.0)[:, None]
    return Mocap(mocap.frame, mocap.time, xyz, mocap.names, mocap.fps, mocap.source)


def upright(faces: np.ndarray, what: str = "the capture's mean face") -> align.Alignment:
    """The fit of the take's mean face onto IEMOCAP's averaged layout: its head frame, upright.

    ``faces`` is ``(T, 53, 3)``, NaN where a marker was lost. The thesis's
    cleaning (an eyelid below its cheek, a jump along one axis) and the
    per-coordinate median of :func:`retarget_lib.cli.neutral_frame` read the axes of IEMOCAP's
    head frame (+x to the actor's left, +y back, +z up), so they are applied
    to the take turned into it. The mean turns with the take, so a turned
    take is turned back to the same place.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a marker lost in every frame stays NaN
        mean = np.nanmean(faces, axis=0)
    return align.fit(
        mean, neutral_layout()[: len(FACE_MARKERS)], what=what, onto="IEMOCAP's layout"
    )


def clean_upright(mocap: Mocap, what: str = "the capture's mean face") -> Mocap:
    """``mocap`` cleaned as section 4.1 does, with its face turned :func:`upright`, then turned back.

    ``what`` names the take in the message of a mirrored face
    (:class:`~retarget_lib.align.MirrorError`).
    """
    from .clean import clean

    turn = upright(mocap.face, what)
    cleaned, _ = clean(Mocap(mocap.frame, mocap.time, turn.apply(mocap.xyz), mocap.names,
                             mocap.fps, mocap.source))  # fmt: skip
    back = turn.inverse().apply(cleaned.xyz)
    return Mocap(cleaned.frame, cleaned.time, back, cleaned.names, cleaned.fps, cleaned.source)
