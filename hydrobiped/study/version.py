"""The code version a row was computed with: the package version plus a hash
of every package source file and every file under ``models/`` (the nominal
parameters).  Rows of another code version are never reused on resume."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

__all__ = ["code_version"]


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    from hydrobiped import __version__
    pkg = Path(__file__).resolve().parents[1]
    files = sorted(pkg.rglob("*.py")) + sorted((pkg / "models").glob("*"))
    h = hashlib.sha256()
    for p in files:
        if p.is_file():
            h.update(str(p.relative_to(pkg.parent)).encode())
            h.update(p.read_bytes())
    return f"{__version__}+{h.hexdigest()[:12]}"
