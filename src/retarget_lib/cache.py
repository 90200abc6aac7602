"""The local cache, and the fingerprints that name what it holds.

The local cache (``RETARGET_CACHE``, default ``~/.cache/retarget_lib``) holds
what a miss of the results store trained, the synthetic sessions, the cleaned
and solved corpus and the compiled LSTM kernels, each in a folder of its own
(:func:`cache_dir`). ``bash scripts/test.sh`` points it at a folder of its own
that starts empty.

**Fingerprints.** :func:`digest` hashes bytes, text and arrays;
:func:`source_fingerprint` hashes the sources of some of the package's
modules together with every package module they import, found by reading
their ``import`` statements (:func:`module_closure`, imports inside functions
included), so what a fingerprint covers is derived from the code, not listed
by hand. Derived data in the cache (the synthetic sessions, the corpus) are
named by :func:`derived_fingerprint`: the source fingerprint, the versions of
the packages that compute them and the BLAS kernel. Results are keyed by
explicit versions instead (:mod:`retarget_lib.store`), because a result must
survive a refactor.

**Writes** are atomic (:func:`written_atomically`); reading an entry marks
its use (:func:`touch`), which :func:`retarget_lib.store.prune` respects.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import numpy as np

ENV_CACHE = "RETARGET_CACHE"
PACKAGE = Path(__file__).resolve().parent
CHECKOUT = PACKAGE.parent.parent
"""src/retarget_lib -> the checkout, in an editable install."""


def cache_dir(*parts: str) -> Path:
    """A folder of the local cache: ``RETARGET_CACHE`` (default ``~/.cache/retarget_lib``) / parts."""
    given = os.environ.get(ENV_CACHE)
    root = Path(given).expanduser() if given else Path.home() / ".cache" / "retarget_lib"
    return root.joinpath(*parts)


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
