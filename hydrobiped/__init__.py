"""hydrobiped: hydraulic direct-drive biped simulation."""

from __future__ import annotations

__version__ = "0.1.0"


def _refresh_numba_cache() -> None:
    """Drop the package's numba cache when any package source changed.

    The kernels are compiled with ``cache=True``; numba invalidates a cached
    function only when *its own* file changes, not when a kernel it calls in
    another module does (e.g. the fused hip step calling the controller
    kernel).  A stamp of all package sources next to the cache files makes
    any source edit discard the whole cache, so a stale kernel can never run.
    """
    import hashlib
    from pathlib import Path

    here = Path(__file__).resolve().parent
    cache = here / "__pycache__"
    try:
        h = hashlib.sha256()
        for p in sorted(here.glob("*.py")):
            h.update(p.name.encode())
            h.update(p.read_bytes())
        stamp = h.hexdigest()
        sfile = cache / "numba-sources.stamp"
        if sfile.exists() and sfile.read_text() == stamp:
            return
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        sfile.write_text(stamp)
    except OSError:
        pass   # read-only install: numba then compiles in memory or uses its own checks


_refresh_numba_cache()
