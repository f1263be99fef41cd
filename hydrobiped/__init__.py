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

``attach``, ``replay`` and ``diagnose`` are functions here although
submodules of the same names exist: import from those modules by
``from hydrobiped.replay import ...``.
"""

from __future__ import annotations

import importlib
import sys
import types

__version__ = "0.1.0"

_API = {
    "attach": "attach", "HydraulicJoint": "attach", "AttachError": "attach",
    "LeverArm": "linkage", "SliderCrank": "linkage", "FourBar": "linkage",
    "load_model": "params", "models_dir": "params", "Model": "params",
    "Circuit": "circuit",
    "make_controller": "controllers", "load_controller_params": "controllers",
    "read_dataset": "dataset", "write_dataset": "dataset", "Dataset": "dataset",
    "replay": "replay", "diagnose": "diagnose",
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


def _shadowing(name: str) -> property:
    """The API function ``name`` over the submodule of the same name: the
    import system's ``setattr(package, name, submodule)`` is ignored."""
    def get(self):
        return getattr(importlib.import_module(f".{name}", __name__), name)

    def put(self, value):
        if not isinstance(value, types.ModuleType):
            raise AttributeError(f"hydrobiped.{name} is read-only")
    return property(get, put)


class _Package(types.ModuleType):
    attach = _shadowing("attach")
    replay = _shadowing("replay")
    diagnose = _shadowing("diagnose")


sys.modules[__name__].__class__ = _Package


_STAMP: str | None = None


def _sources_stamp() -> str:
    """SHA-256 of every package source file (``hydrobiped/*.py``), computed
    once per process; the key of the numba cache and of ``plancache``."""
    global _STAMP
    if _STAMP is None:
        import hashlib
        from pathlib import Path
        h = hashlib.sha256()
        for p in sorted(Path(__file__).resolve().parent.glob("*.py")):
            h.update(p.name.encode())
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
        stale = list(cache.glob("*.nbi")) + list(cache.glob("*.nbc"))
        for f in stale + list((cache / "plans").glob("*.pkl")):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        sfile.write_text(stamp)
    except OSError:
        pass   # read-only install: numba then compiles in memory or uses its own checks


_refresh_numba_cache()
