"""A disk cache of computed arrays (the track's modal reduction and the like).

Every vehicle-track study on the same track repeats the same modal analysis
and reduction; sweeps and constraint comparisons run many. This module keeps
such results on disk so that a second run (in any worker process) reads them
instead of computing them again.

API
---
``cached_arrays(namespace, key, compute, *, cache_dir=None)`` returns
``compute()`` (a ``dict[str, numpy.ndarray]``), computing it only when no
entry for ``(namespace, key)`` exists yet; ``clear(namespace=None)`` removes
entries.

Key
---
``key`` is a JSON-able dict (numbers, strings, bools, None, lists, dicts;
numpy scalars and arrays are converted). It is canonicalised as sorted,
compact JSON together with ``namespace`` and :data:`railcorr.__version__`
(the solver version: a new solver never reads an old solver's arrays) and
hashed with SHA-256; the entry is ``<cache dir>/<namespace>/<sha256>.npz``.
The canonical key is also stored inside the entry and compared on read, so a
hash collision, however unlikely, reads as a miss. Floats are written with
Python's shortest round-trip repr, so any change of a model field, however
small, gives another key.

Where
-----
``cache_dir`` if given, else the environment variable ``RAILCORR_CACHE_DIR``,
else ``$RAILCORR_DATA_DIR/modal-cache`` (the service's data folder; the
worker sets ``RAILCORR_CACHE_DIR`` from its settings), else
``~/.cache/railcorr/modal-cache``.

Files and concurrency
---------------------
* Entries are ``.npz`` files written with ``numpy.savez`` and read with
  ``allow_pickle=False`` (no code runs on load). Arrays come back
  bit-identical (same dtype, shape and bytes).
* Writes are atomic: the arrays go to a temporary file in the same folder,
  which is flushed, fsync'ed and moved into place with ``os.replace``; a
  reader sees either no entry or a whole one, never a partial file.
* Several worker processes may ask for the same key at once: a miss takes an
  exclusive ``fcntl.flock`` on a per-key lock file ``<sha256>.lock``, checks
  again and only then computes, so the others wait and then read the first
  one's entry (one computation per key). Hits take no lock.
* A read that fails (a file truncated by a crash of the machine, an entry of
  a foreign format) is a miss; the entry is recomputed and replaced.

Size limit
----------
After every write the cache is trimmed to ``RAILCORR_CACHE_MAX_BYTES``
(default 2 GiB; ``0`` turns the cache off: ``compute()`` is called and
nothing is written) by deleting the least recently used entries. A hit
touches its file's modification time, so the mtime is the last use. The trim
runs under a cache-wide lock file (``.trim.lock``); deleting a file that
another process is reading is safe on POSIX (the reader keeps its open
file). An entry larger than the limit on its own is still returned but not
kept.

Only POSIX systems (``fcntl``) are supported, as the worker is.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

#: Default size limit, bytes (2 GiB).
DEFAULT_MAX_BYTES = 2 * 1024**3
#: Name of the canonical key stored inside each entry (reserved).
_KEY_FIELD = "__railcorr_cache_key__"


def default_cache_dir() -> Path:
    """The cache folder used when ``cache_dir`` is not given (see the module docstring)."""
    env = os.environ.get("RAILCORR_CACHE_DIR")
    if env:
        return Path(env)
    data = os.environ.get("RAILCORR_DATA_DIR")
    if data:
        return Path(data) / "modal-cache"
    return Path.home() / ".cache" / "railcorr" / "modal-cache"


def max_bytes() -> int:
    """The size limit from ``RAILCORR_CACHE_MAX_BYTES`` (bytes; 0 = cache off)."""
    raw = os.environ.get("RAILCORR_CACHE_MAX_BYTES")
    if raw is None or raw.strip() == "":
        return DEFAULT_MAX_BYTES
    try:
        value = int(float(raw))
    except ValueError as exc:
        raise ValueError(f"RAILCORR_CACHE_MAX_BYTES: must be a whole number of bytes >= 0 (got {raw!r})") from exc
    if value < 0:
        raise ValueError(f"RAILCORR_CACHE_MAX_BYTES: must be >= 0 (got {raw!r})")
    return value


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return {"__ndarray__": str(value.dtype), "shape": list(value.shape), "data": _jsonable(value.tolist())}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        if isinstance(value, float) and not np.isfinite(value):
            return repr(value)  # JSON has no inf/nan; keep them distinct
        return value
    raise TypeError(f"cache key: {type(value).__name__} values cannot be part of a key")


def canonical_key(namespace: str, key: dict) -> str:
    """The canonical JSON text of ``(namespace, key, solver version)``."""
    from . import __version__

    doc = {"namespace": namespace, "solver_version": __version__, "key": _jsonable(key)}
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def _check_namespace(namespace: str) -> None:
    if not namespace or not all(c.isalnum() or c in "-_." for c in namespace) or namespace.startswith("."):
        raise ValueError(f"namespace: letters, digits, '-', '_' and '.' only, not starting with '.' (got {namespace!r})")


@contextmanager
def _flock(path: Path) -> Iterator[None]:
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def _read(path: Path, canonical: str) -> dict[str, np.ndarray] | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            if _KEY_FIELD not in data.files or str(data[_KEY_FIELD][()]) != canonical:
                return None
            out = {name: data[name] for name in data.files if name != _KEY_FIELD}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
        return None
    try:
        os.utime(path)  # last use, for the LRU trim
    except OSError:
        pass
    return out


def _write(path: Path, arrays: dict[str, np.ndarray], canonical: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=path.parent)
    try:
        # mkstemp makes the file private (0600); an entry is readable like any
        # file the process writes (umask applies)
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o644 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **{_KEY_FIELD: np.array(canonical)}, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _entries(root: Path) -> list[tuple[float, int, Path]]:
    out = []
    for p in root.glob("*/*.npz"):
        try:
            st = p.stat()
        except OSError:
            continue
        out.append((st.st_mtime, st.st_size, p))
    return out


def _trim(root: Path, limit: int, keep: Path | None) -> None:
    """Delete least recently used entries until the total size is within ``limit``."""
    with _flock(root / ".trim.lock"):
        entries = sorted(_entries(root))
        total = sum(size for _, size, _ in entries)
        for _, size, p in entries:
            if total <= limit:
                break
            if keep is not None and p == keep and size <= limit:
                continue
            try:
                p.unlink()
            except OSError:
                continue
            total -= size


def cached_arrays(
    namespace: str,
    key: dict,
    compute: Callable[[], dict[str, np.ndarray]],
    *,
    cache_dir: Path | None = None,
) -> dict[str, np.ndarray]:
    """``compute()``'s arrays for ``(namespace, key)``, from the disk cache when present.

    See the module docstring for the key, the location, atomicity, locking and
    the size limit. ``compute`` must return a dict of numpy arrays (names not
    starting with ``__railcorr``); object arrays are refused (no pickle).
    """
    _check_namespace(namespace)
    canonical = canonical_key(namespace, key)
    limit = max_bytes()
    if limit == 0:
        return _validated(compute())
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    folder = root / namespace
    digest = hashlib.sha256(canonical.encode("ascii")).hexdigest()
    path = folder / f"{digest}.npz"
    hit = _read(path, canonical) if path.exists() else None
    if hit is not None:
        return hit
    folder.mkdir(parents=True, exist_ok=True)
    with _flock(folder / f"{digest}.lock"):
        # another process may have written it while we waited for the lock
        hit = _read(path, canonical) if path.exists() else None
        if hit is not None:
            return hit
        arrays = _validated(compute())
        _write(path, arrays, canonical)
    _trim(root, limit, path)
    return arrays


def _validated(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    if not isinstance(arrays, dict):
        raise TypeError("compute() must return a dict of numpy arrays")
    out = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or not name or name.startswith("__railcorr"):
            raise ValueError(f"cache entry names must be non-empty strings not starting with '__railcorr' (got {name!r})")
        arr = np.asarray(value)
        if arr.dtype.hasobject:
            raise TypeError(f"cache entry {name!r}: object arrays cannot be stored without pickle")
        out[name] = arr
    return out


def clear(namespace: str | None = None, *, cache_dir: Path | None = None) -> int:
    """Remove the entries of ``namespace`` (all namespaces when None); returns how many entries went."""
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    if not root.exists():
        return 0
    if namespace is not None:
        _check_namespace(namespace)
        folders = [root / namespace]
    else:
        folders = [p for p in root.iterdir() if p.is_dir()]
    count = 0
    with _flock(root / ".trim.lock"):
        for folder in folders:
            # entries only: the lock files stay, another process may hold one
            for p in folder.glob("*.npz"):
                try:
                    p.unlink()
                    count += 1
                except OSError:
                    pass
    return count
