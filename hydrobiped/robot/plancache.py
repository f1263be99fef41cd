"""A disk cache for deterministic, expensive results (the walk's gait plan
and its whole-body IK: about 0.2 s for 20 steps since the IK is compiled,
1.1 s before, on the same loaded machine; scripts/bench_plan.py): the
result of a pure function of its inputs is stored once and loaded by later
runs.

The key is a SHA-256 of the caller's inputs (as bytes) *and* of every package
source file (the stamp that ``hydrobiped/__init__.py`` keeps for the numba
cache), so an edit of any module, or different inputs, is a different key;
stale entries are deleted with the numba cache when the sources change.  The
files live in the package's ``__pycache__/plans/`` (like numba's), written
atomically (temporary name, then rename), so concurrent runs (Ray workers)
never read a half-written entry.  A read-only install, a damaged or
unreadable entry: the function is computed as if there were no cache.

``HYDROBIPED_PLAN_CACHE=off`` (or ``0``, ``no``) switches the cache off.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Callable, Iterable, TypeVar

T = TypeVar("T")

CACHE_DIR = Path(__file__).resolve().parents[1] / "__pycache__" / "plans"   # the package root's
MAX_ENTRIES = 64          # oldest entries beyond this are deleted
ENV = "HYDROBIPED_PLAN_CACHE"


def enabled() -> bool:
    return os.environ.get(ENV, "").strip().lower() not in ("off", "0", "no", "false")


def sources_stamp() -> str:
    """SHA-256 of the package's sources (computed once per process)."""
    from hydrobiped import _sources_stamp
    return _sources_stamp()


def key_of(name: str, parts: Iterable[bytes | str]) -> str:
    h = hashlib.sha256(name.encode())
    h.update(sources_stamp().encode())
    for p in parts:
        b = p if isinstance(p, bytes) else str(p).encode()
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)
    return h.hexdigest()


def cached(name: str, parts: Iterable[bytes | str], compute: Callable[[], T]) -> T:
    """``compute()``, or the value stored for (``name``, ``parts``, package
    sources) by an earlier call.  ``compute`` must be a pure function of
    ``parts`` and the package sources, and its value picklable."""
    if not enabled():
        return compute()
    path = CACHE_DIR / f"{name}-{key_of(name, parts)[:40]}.pkl"
    try:
        with open(path, "rb") as f:
            return pickle.load(f)
    except FileNotFoundError:
        pass
    except Exception:          # damaged / foreign entry: recompute and replace it
        pass
    value = compute()
    _store(path, value)
    return value


def _store(path: Path, value) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        _prune(path.parent)
    except OSError:
        pass                   # read-only install or full disk: no cache


def _prune(d: Path) -> None:
    files = sorted(d.glob("*.pkl"), key=lambda p: p.stat().st_mtime)
    for p in files[:-MAX_ENTRIES]:
        p.unlink(missing_ok=True)


def clear() -> None:
    """Delete every cached entry."""
    for p in CACHE_DIR.glob("*.pkl"):
        p.unlink(missing_ok=True)
