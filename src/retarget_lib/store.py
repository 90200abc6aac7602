"""What the library keeps on disk: the results store, the local cache, and their fingerprints.

Two places hold files, with the same layout:

* **the results store** (``results/`` of a checkout, or ``RETARGET_RESULTS``):
  the cross-validation records and the records of trained networks that the
  book's chapters read, kept in the repository as data (JSON records and
  ``.npz`` arrays, nothing that unpickles code). The chapters read it and train only on a
  miss. It is written only when ``RETARGET_RECORD=1`` (``bash
  scripts/execute.sh --record`` sets it).
* **the local cache** (``RETARGET_CACHE``, default ``~/.cache/retarget_lib``):
  what a miss trained, the synthetic session, the cleaned and solved corpus
  and the compiled LSTM kernels, each in a folder of its own (:func:`cache_dir`).

**Records.** A record is one JSON file ``records/<id>.json`` of fields
``schema``, ``kind``, ``key``, ``result`` and ``provenance``. Its ``id`` is a
hash of its ``key``, which holds what determines the result and nothing else
(for the runner: configuration, profile, seeds, data fingerprint and the
runner's results version; never the source text of a module), so moving or
commenting code keeps every record. A record's arrays (a network's outputs)
lie beside it in ``arrays/<id>.npz``. :func:`find` validates what it reads and treats a
corrupt, truncated or foreign record as a miss, with a warning naming the
file and the field; :func:`put` writes atomically and notes the provenance
(:func:`provenance`: commit, date, wall time, the machine and the versions of
numpy, scipy, torch and trimesh).

**Fingerprints.** :func:`digest` hashes bytes, text and arrays;
:func:`source_fingerprint` hashes the sources of some of the package's
modules together with every package module they import, found by reading
their ``import`` statements (:func:`module_closure`), so what a fingerprint
covers is derived from the code, not listed by hand. Cached derived data
(the synthetic session, the corpus) are keyed by :func:`derived_fingerprint`:
the source fingerprint, the versions of the packages that compute them and
the BLAS kernel;
results are keyed by explicit versions, because a result must survive a
refactor.

**Pruning.** :func:`prune` deletes cache entries that no current code reads
and that nobody used for ``keep_days`` days; reading an entry marks its use
(:func:`touch`), so two checkouts of different commits sharing one cache do
not delete each other's files.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
import warnings
import zipfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

ENV_CACHE = "RETARGET_CACHE"
ENV_RESULTS = "RETARGET_RESULTS"
ENV_RECORD = "RETARGET_RECORD"
SCHEMA = 1
"""The layout of a record file; a record of another schema is not read."""
KINDS = ("cross-validation", "network")
PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = PACKAGE.parent.parent  # src/retarget_lib -> the checkout, in an editable install


class RecordError(ValueError):
    """A record that cannot be used: the message names its file and the field."""


class StoreMissWarning(UserWarning):
    """A result the chapters asked for was not in the results store and was trained here."""


# ------------------------------------------------------------------ places


def cache_dir(*parts: str) -> Path:
    """A folder of the local cache: ``RETARGET_CACHE`` (default ``~/.cache/retarget_lib``) / parts."""
    given = os.environ.get(ENV_CACHE)
    root = Path(given).expanduser() if given else Path.home() / ".cache" / "retarget_lib"
    return root.joinpath(*parts)


def results_dir() -> Path | None:
    """The results store: ``RETARGET_RESULTS``, else ``results/`` of this checkout; None if neither."""
    given = os.environ.get(ENV_RESULTS)
    if given:
        return Path(given).expanduser()
    here = _CHECKOUT / "results"
    return here if (_CHECKOUT / "pyproject.toml").is_file() else None


def recording() -> bool:
    """Whether new records go into the results store (``RETARGET_RECORD=1``) rather than the cache."""
    return os.environ.get(ENV_RECORD, "") not in ("", "0")


# ------------------------------------------------------------ fingerprints


def digest(*parts: bytes | str | np.ndarray) -> str:
    """A 16-hex-digit SHA-256 of ``parts`` (arrays by dtype, shape and bytes)."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(f"{part.dtype.str}{part.shape}".encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            h.update(part.encode() if isinstance(part, str) else part)
        h.update(b"\0")
    return h.hexdigest()[:16]


def _module_file(name: str) -> Path | None:
    """The source of package module ``name`` (``"rnn.model"``), or None if there is none."""
    base = PACKAGE.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imports(name: str, path: Path) -> set[str]:
    """The package modules that module ``name`` (file ``path``) imports, anywhere in it."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom):
            module = node.module.split(".") if node.module else []
            if node.level:
                stem = package[: len(package) - node.level + 1] + module
            elif module and module[0] == PACKAGE.name:
                stem = module[1:]
            else:
                continue
            if stem:
                found.add(".".join(stem))
            found.update(".".join([*stem, alias.name]) for alias in node.names)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == PACKAGE.name and len(parts) > 1:
                    found.add(".".join(parts[1:]))
    return {m for m in found if _module_file(m) is not None}


@cache
def module_closure(*modules: str) -> tuple[str, ...]:
    """``modules`` and every package module they import, directly or not, sorted.

    Names are relative to the package (``"synth"``, ``"rnn.model"``); imports
    inside functions count too, so a module loaded lazily is covered.
    A package's ``__init__`` is included with any of its modules.
    """
    missing = [m for m in modules if _module_file(m) is None]
    if missing:
        raise ValueError(f"module_closure: no module {PACKAGE.name}.{missing[0]}")
    todo, seen = list(modules), set()
    while todo:
        name = todo.pop()
        path = _module_file(name)
        if name in seen or path is None:  # imports and parents are filtered to files already
            continue
        seen.add(name)
        todo.extend(_imports(name, path))
        parts = name.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))  # parent packages
    return tuple(sorted(seen))


@cache
def source_fingerprint(*modules: str) -> str:
    """A hash of the sources of :func:`module_closure` of ``modules`` (and C files beside them)."""
    parts: list[str | bytes] = []
    for name in module_closure(*modules):
        path = _module_file(name)
        assert path is not None  # module_closure keeps only modules with a file
        parts += [name, path.read_bytes()]
        if path.name == "__init__.py":
            for c_file in sorted(path.parent.glob("*.c")):
                parts += [c_file.name, c_file.read_bytes()]
    return digest(*parts)


COMPUTING_PACKAGES = ("numpy", "scipy", "torch", "trimesh")
"""The packages whose arithmetic the cached data and the records depend on."""


@cache
def package_versions() -> dict[str, str]:
    """The installed versions of :data:`COMPUTING_PACKAGES` (``{"numpy": "2.4.6", ...}``)."""
    from importlib.metadata import version

    return {name: version(name) for name in COMPUTING_PACKAGES}


def package_changes(recorded: Mapping[str, Any]) -> str:
    """How this machine's :func:`package_versions` differ from ``recorded`` (a record's provenance).

    ``""`` when they agree, ``"numpy 2.3.5 -> 2.4.6"`` and so on when not, and
    a sentence when the record names no versions (it predates that field).
    """
    then = recorded.get("packages")
    if not isinstance(then, Mapping):
        return "recorded without package versions"
    now = package_versions()
    return ", ".join(
        f"{name} {then.get(name, '?')} -> {now[name]}"
        for name in COMPUTING_PACKAGES
        if then.get(name) != now[name]
    )


@cache
def derived_fingerprint(*modules: str) -> str:
    """What names derived data in the cache: every input of its computation but the data.

    That is the code (:func:`source_fingerprint` of ``modules``), the versions
    of the packages that compute it (:func:`package_versions`) and the BLAS
    kernel that OpenBLAS was told to use (``OPENBLAS_CORETYPE``; the same
    machine computes in another order under another one).
    """
    blas = os.environ.get("OPENBLAS_CORETYPE", "")
    return digest(source_fingerprint(*modules), json.dumps(package_versions()), blas)


def files_key(root: Path) -> str:
    """A hash of the names, sizes and modification times of every file under ``root``."""
    parts: list[str | bytes] = [str(root.resolve())]
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        stat = path.stat()
        parts.append(f"{path.relative_to(root).as_posix()}:{stat.st_size}:{stat.st_mtime_ns}")
    return digest(*parts)


def content_fingerprint(root: Path, paths: list[Path]) -> str:
    """A hash of the bytes of ``paths`` (named relative to ``root``), in sorted order."""
    h = hashlib.sha256()
    for path in sorted(paths):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        with path.open("rb") as f:
            while chunk := f.read(1 << 22):
                h.update(chunk)
    return h.hexdigest()[:16]


# ------------------------------------------------------------------ writes


@contextmanager
def written_atomically(path: Path) -> Iterator[Path]:
    """A temporary file beside ``path`` for the block to write; then renamed onto ``path``.

    The rename is atomic, so a reader never sees half a file; a run killed
    mid-write leaves only a ``.tmp`` file, which :func:`prune` removes.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(name, 0o666 & ~umask)  # what open() would have given the file, not mkstemp's 0600
    try:
        yield Path(name)
        os.replace(name, path)
    finally:
        Path(name).unlink(missing_ok=True)


def touch(path: Path) -> None:
    """Mark ``path`` as used now (its modification time), so :func:`prune` keeps it."""
    try:
        os.utime(path)
    except OSError:  # a read-only store or cache: nothing to mark
        pass


# ----------------------------------------------------------------- machine


@cache
def machine() -> dict[str, Any]:
    """What decides the rounding of float32 training here: CPU, vector instructions, threads, libraries."""
    import torch

    from .rnn import kernel

    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        cpu = next(ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor() or platform.machine()
    config = torch.__config__.show()
    mkl = next(
        (ln.split("Version", 1)[1].split()[0].removesuffix("-Product")
         for ln in config.splitlines() if "Math Kernel Library" in ln and "Version" in ln),
        "none",
    )  # fmt: skip
    return {
        "cpu": cpu,
        "vector": torch.backends.cpu.get_cpu_capability(),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "mkl": mkl,
        "kernel": kernel.name(),
    }


def machine_line(m: Mapping[str, Any] | None = None) -> str:
    """``m`` (default: this machine) in one line: CPU, vector level, threads, kernel."""
    m = machine() if m is None else m
    return f"{m['cpu']}, {m['vector']}, {m['threads']} threads, kernel {m['kernel']}"


def _commit() -> str:
    """The checkout's commit (with ``+changes`` when its tracked files differ), or ``unknown``."""
    try:
        head = subprocess.run(
            ["git", "-C", str(_CHECKOUT), "rev-parse", "HEAD"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(_CHECKOUT), "diff", "--quiet", "HEAD", "--", "src"],
            capture_output=True, timeout=10,
        ).returncode  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


def provenance(wall_s: float) -> dict[str, Any]:
    """Where and when a record was made: commit, date, wall time, machine, packages, chapter."""
    return {
        "commit": _commit(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "wall_s": wall_s,
        "machine": machine(),
        "packages": package_versions(),
        "chapter": os.environ.get("RETARGET_CHAPTER", ""),
    }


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
