"""The results store: the records of what the chapters show, and pruning of the local cache.

**The results store** (``results/`` of a checkout, or ``RETARGET_RESULTS``)
holds the cross-validation records and the records of trained networks that
the book's chapters read, kept in the repository as data (JSON records and
``.npz`` arrays, nothing that unpickles code). The chapters read it and train
only on a miss; what a miss trains is kept in the local cache
(:mod:`retarget_lib.cache`), in the same layout. The store is written only
when ``RETARGET_RECORD=1`` (``bash scripts/execute.sh --record`` sets it).

**Records.** A record is one JSON file ``records/<id>.json`` of fields
``schema``, ``kind``, ``key``, ``result`` and ``provenance``. Its ``id`` is a
hash of its ``key``, which holds what determines the result and nothing else
(for the runner: configuration, profile, seeds, data fingerprint and the
runner's results version; never the source text of a module), so moving or
commenting code keeps every record. A record's arrays (a network's outputs)
lie beside it in ``arrays/<id>.npz``. :func:`find` validates what it reads and treats a
corrupt, truncated or foreign record as a miss, with a warning naming the
file and the field; :func:`put` writes atomically and notes the provenance
(:func:`retarget_lib.provenance.provenance`: commit, date, wall time, the
machine and the versions of numpy, scipy, torch and trimesh).

**Pruning.** :func:`prune` deletes cache entries that no current code reads
and that nobody used for ``keep_days`` days; reading an entry marks its use
(:func:`retarget_lib.cache.touch`), so two checkouts of different commits
sharing one cache do not delete each other's files.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
import warnings
import zipfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .cache import CHECKOUT, cache_dir, touch, written_atomically
from .provenance import provenance

ENV_RESULTS = "RETARGET_RESULTS"
ENV_RECORD = "RETARGET_RECORD"
SCHEMA = 1
"""The layout of a record file; a record of another schema is not read."""
KINDS = ("cross-validation", "network")


class RecordError(ValueError):
    """A record that cannot be used: the message names its file and the field."""


class StoreMissWarning(UserWarning):
    """A result the chapters asked for was not in the results store and was trained here."""


# ------------------------------------------------------------------ places


def results_dir() -> Path | None:
    """The results store: ``RETARGET_RESULTS``, else ``results/`` of this checkout; None if neither."""
    given = os.environ.get(ENV_RESULTS)
    if given:
        return Path(given).expanduser()
    here = CHECKOUT / "results"
    return here if (CHECKOUT / "pyproject.toml").is_file() else None


def recording() -> bool:
    """Whether new records go into the results store (``RETARGET_RECORD=1``) rather than the cache."""
    return os.environ.get(ENV_RECORD, "") not in ("", "0")


# ----------------------------------------------------------------- records


def record_id(kind: str, key: Mapping[str, Any]) -> str:
    """The file name (without ``.json``) of the record of ``kind`` under ``key``."""
    blob = json.dumps({"kind": kind, "key": key}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


_PROVENANCE_FIELDS: dict[str, type | tuple[type, ...]] = {
    "commit": str, "date": str, "wall_s": (int, float), "machine": dict,
}  # fmt: skip
_MACHINE_FIELDS = ("cpu", "vector", "threads", "torch", "mkl", "kernel")


def field(record: Mapping[str, Any], name: str, kind: type | tuple[type, ...], path: Path) -> Any:
    """``record``'s field ``name`` (dotted: ``"result.folds"``); :class:`RecordError` unless ``kind``."""
    value: Any = record
    for part in name.split("."):
        if not isinstance(value, Mapping) or part not in value:
            raise RecordError(f"{path}: field {name!r} is missing")
        value = value[part]
    if not isinstance(value, kind) or (isinstance(value, bool) and kind in (int, (int, float))):
        expected = (
            kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        )
        raise RecordError(
            f"{path}: field {name!r} should be {expected}, got {type(value).__name__}"
        )
    return value


def read_record(path: Path) -> dict[str, Any]:
    """The record at ``path``, checked against the schema; :class:`RecordError` naming the problem."""
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as err:
        raise RecordError(f"{path}: cannot be read ({err})") from None
    except ValueError as err:
        raise RecordError(f"{path}: not JSON, perhaps cut short ({err})") from None
    if not isinstance(record, dict):
        raise RecordError(f"{path}: a record is a JSON object, got {type(record).__name__}")
    schema = field(record, "schema", int, path)
    if schema != SCHEMA:
        raise RecordError(f"{path}: field 'schema' is {schema}; this code reads schema {SCHEMA}")
    kind = field(record, "kind", str, path)
    if kind not in KINDS:
        raise RecordError(f"{path}: field 'kind' is {kind!r}; expected one of {KINDS}")
    for name in ("key", "result", "provenance"):
        field(record, name, dict, path)
    for name, kinds in _PROVENANCE_FIELDS.items():
        field(record, f"provenance.{name}", kinds, path)
    for name in _MACHINE_FIELDS:
        field(record, f"provenance.machine.{name}", (str, int), path)
    if path.stem != record_id(kind, record["key"]):
        raise RecordError(f"{path}: field 'key' does not hash to the file's name (edited by hand?)")
    return record


def _roots() -> list[Path]:
    """Where records are looked for: the results store first, then the local cache."""
    store = results_dir()
    return [p for p in (store, cache_dir()) if p is not None]


def find(kind: str, key: Mapping[str, Any]) -> tuple[dict[str, Any], Path] | None:
    """The record of ``kind`` under ``key`` and its path, from the store or else the cache.

    A record that :func:`read_record` rejects is skipped with a warning that
    names its file and field (the caller then trains instead of showing it),
    and so is a record whose arrays (:func:`arrays_path`) are missing.
    """
    name = record_id(kind, key)
    for root in _roots():
        path = root / "records" / f"{name}.json"
        if not path.is_file():
            continue
        try:
            record = read_record(path)
            if record["key"] != json.loads(json.dumps(key)):
                raise RecordError(f"{path}: field 'key' differs from the key asked for")
            if record.get("arrays") and not arrays_path(path).is_file():
                raise RecordError(f"{path}: its arrays {arrays_path(path)} are missing")
        except RecordError as err:
            warn_unusable(err)
            continue
        if root == cache_dir():
            touch(path)  # in use: kept by prune (the store is the repository's, never pruned)
        return record, path
    return None


def warn_unusable(err: Exception) -> None:
    """Say that a record (named in ``err``) is not used and its result is trained again."""
    warnings.warn(f"{err}; not used: trained again", RuntimeWarning, stacklevel=3)


def arrays_path(record: Path) -> Path:
    """The ``.npz`` of arrays that belongs to the record at ``record``."""
    return record.parent.parent / "arrays" / f"{record.stem}.npz"


def read_arrays(record: Path) -> dict[str, np.ndarray]:
    """The arrays of the record at ``record``; :class:`RecordError` names a bad file."""
    path = arrays_path(record)
    try:
        with np.load(path, allow_pickle=False) as z:
            return {name: z[name] for name in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise RecordError(f"{path}: arrays cannot be read ({err})") from None


def put(
    kind: str,
    key: Mapping[str, Any],
    result: Mapping[str, Any],
    wall_s: float,
    arrays: Mapping[str, np.ndarray] | None = None,
) -> Path:
    """Write a record (into the store when :func:`recording`, else the cache); its path.

    ``arrays`` go into a compressed ``.npz`` beside it (:func:`arrays_path`),
    written before the record, which marks a complete entry.
    """
    results = results_dir()
    root = results if recording() and results is not None else cache_dir()
    path = root / "records" / f"{record_id(kind, key)}.json"
    if arrays:
        with written_atomically(arrays_path(path)) as tmp, tmp.open("wb") as f:
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]  # names, not options
    record = {
        "schema": SCHEMA,
        "kind": kind,
        "key": key,
        "result": result,
        "arrays": sorted(arrays or ()),
        "provenance": provenance(wall_s),
    }
    with written_atomically(path) as tmp:
        tmp.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    return path


def missed(what: str, wall_s: float, path: Path) -> None:
    """Say, in the chapter's output, that ``what`` was not in the store and was trained here."""
    where = "recorded into the results store" if recording() else "kept in the local cache"
    warnings.warn(
        f"not in the results store: {what}; trained here in {wall_s:.0f} s and {where} "
        f"({path}). `bash scripts/execute.sh --record` stores it for everyone.",
        StoreMissWarning,
        stacklevel=3,
    )


def records(root: Path | None = None) -> Iterator[tuple[Path, dict[str, Any] | RecordError]]:
    """Every record file under ``root`` (default: the store) and the record, or why it is unusable."""
    root = results_dir() if root is None else root
    if root is None:
        return
    for path in sorted((root / "records").glob("*.json")):
        try:
            yield path, read_record(path)
        except RecordError as err:
            yield path, err


# ----------------------------------------------------------------- pruning


def prune(
    current: Mapping[str, Callable[[Path], bool]],
    *,
    keep_days: float = 14.0,
    dry_run: bool = False,
    unfinished_after_s: float = 3600.0,
) -> dict[Path, int]:
    """Delete what the local cache holds that is stale and unused; returns each file's bytes.

    ``current`` maps a folder of the cache (``"records"``, ``"networks"``,
    ``"corpus"``, ``"synth"``, ``"kernels"``) to a test of whether this code
    reads an entry of it. Any other entry goes once it has been unused (not
    read or written) for ``keep_days`` days, so that a checkout of another
    commit that shares the cache keeps the files it uses. Unreadable records
    go at once, and so do ``.tmp`` files and partial folders older than
    ``unfinished_after_s`` (younger ones may still be being written).
    ``dry_run`` only lists.
    """
    now = time.time()
    doomed: list[Path] = []
    for folder, reads in current.items():
        place = cache_dir(folder)
        if not place.is_dir():
            continue
        for entry in sorted(place.iterdir()):
            age = now - entry.stat().st_mtime
            if entry.name.endswith(".tmp") or ".partial-" in entry.name:
                if age > unfinished_after_s:
                    doomed.append(entry)
            elif folder == "records" and entry.suffix == ".json" and _unreadable(entry):
                doomed.append(entry)
            elif age > keep_days * 86400 and not reads(entry):
                doomed.append(entry)
    sizes = {p: _size(p) for p in doomed}
    if not dry_run:
        for path in doomed:
            _remove(path)
    return sizes


def _unreadable(path: Path) -> bool:
    try:
        read_record(path)
    except RecordError:
        return True
    return False


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)
