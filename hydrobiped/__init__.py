"""hydrobiped: hydraulic direct-drive biped simulation.

Public API (imported on first use, so ``import hydrobiped`` and the command
line start fast):

* ``attach(m, {"joint": HydraulicJoint(...)})``: hydraulic joints on any
  ``mujoco.MjModel`` (:mod:`hydrobiped.attach`); ``LeverArm``,
  ``SliderCrank``, ``FourBar``: the linkages;
* ``load_model(path)``: a circuit model file; ``models_dir()``: the bundled
  model files; ``Circuit``: the circuit as a stateful plant;
* ``make_controller(name, model, params)``, ``load_controller_params(path)``;
* ``read_dataset(path)`` / ``write_dataset``: the measured-data format;
  ``replay(dataset, model)``; ``diagnose(dataset, model)``.

The layers, and what each subpackage owns: docs/architecture.md.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_API = {
    "attach": "joints.attach", "HydraulicJoint": "joints.attach", "AttachError": "joints.attach",
    "LeverArm": "hydraulics.linkage", "SliderCrank": "hydraulics.linkage",
    "FourBar": "hydraulics.linkage",
    "load_model": "params", "models_dir": "params", "Model": "params",
    "Circuit": "hydraulics.circuit",
    "make_controller": "control.controllers", "load_controller_params": "control.controllers",
    "read_dataset": "ident.dataset", "write_dataset": "ident.dataset", "Dataset": "ident.dataset",
    "replay": "ident.replay", "diagnose": "ident.diagnose",
}
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))




_STAMP: str | None = None


def _sources_stamp() -> str:
    """SHA-256 of every package source file (``hydrobiped/**/*.py``), computed
    once per process; the key of the numba cache and of ``plancache``."""
    global _STAMP
    if _STAMP is None:
        import hashlib
        from pathlib import Path
        h = hashlib.sha256()
        here = Path(__file__).resolve().parent
        for p in sorted(here.rglob("*.py")):
            h.update(p.relative_to(here).as_posix().encode())
            h.update(p.read_bytes())
        _STAMP = h.hexdigest()
    return _STAMP


def _refresh_numba_cache() -> None:
    """Drop the package's numba cache (and the plan cache) when any package
    source changed.

    The kernels are compiled with ``cache=True``; numba invalidates a cached
    function only when *its own* file changes, not when a kernel it calls in
    another module does (e.g. the fused hip step calling the controller
    kernel).  A stamp of all package sources next to the cache files makes
    any source edit discard the whole cache, so a stale kernel can never run.
    On an unchanged tree the stamp matches and nothing is recompiled.
    """
    from pathlib import Path

    cache = Path(__file__).resolve().parent / "__pycache__"
    try:
        stamp = _sources_stamp()
        sfile = cache / "numba-sources.stamp"
        if sfile.exists() and sfile.read_text() == stamp:
            return
        pkg = cache.parent            # every subpackage has its own __pycache__
        stale = list(pkg.rglob("__pycache__/*.nbi")) + list(pkg.rglob("__pycache__/*.nbc"))
        for f in stale + list((cache / "plans").glob("*.pkl")):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        sfile.write_text(stamp)
    except OSError:
        pass   # read-only install: numba then compiles in memory or uses its own checks


_refresh_numba_cache()
