"""In-memory log of one run: the contract between the simulations (bench,
walk) and what sits on top of them (summaries, Rerun recording, review).

All arrays are SI (Pa, m, rad, rpm for pump speeds) and sampled on the run's
time vector ``t`` (s).  Physics modules never import the recorder; they fill a
:class:`RunLog` and the CLI hands it to :mod:`hydrobiped.recording`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

__all__ = ["JointLog", "RunLog", "MODE_FLOW", "MODE_PRESSURE", "error_stats", "json_clean",
           "json_text"]

MODE_FLOW = 0
MODE_PRESSURE = 1


@dataclass
class JointLog:
    """Signals of one hydraulic joint (circuit + controller), per sample."""
    p_a: np.ndarray
    p_b: np.ndarray
    p_cap: np.ndarray
    p_rod: np.ndarray
    poppet_y: np.ndarray          # plant's poppet position, m
    poppet_y_pred: np.ndarray     # controller's predicted poppet position, m (nan if none)
    mode: np.ndarray              # MODE_FLOW / MODE_PRESSURE per sample (int8)
    pump_speed_cmd: np.ndarray    # rpm
    pump_speed: np.ndarray        # rpm (actual)
    valve_1a: np.ndarray          # opening 0..1
    valve_1b: np.ndarray
    x: np.ndarray                 # piston position, m
    force: np.ndarray             # cylinder force, N
    theta_demand: np.ndarray      # rad
    theta: np.ndarray             # rad

    @property
    def error(self) -> np.ndarray:
        """Joint-angle error, demand - actual, rad."""
        return self.theta_demand - self.theta

    @classmethod
    def empty(cls, n: int) -> "JointLog":
        kw = {f: np.full(n, np.nan) for f in cls.__dataclass_fields__}
        kw["mode"] = np.zeros(n, dtype=np.int8)
        return cls(**kw)


@dataclass
class RunLog:
    """One run.  ``kind`` is "bench" or "walk".

    ``window`` is the (start, end) time interval over which tracking errors
    are scored (after settling).  ``meta`` holds run metadata (command line,
    controller, model file text, seed, package version); ``summary`` the
    run's own summary numbers; ``robot`` optional walk data:
    ``{"qpos": (n, nq) array, "mjcf": path, "contacts": ..., "zmp": (n, 2)}``.
    """
    kind: str
    t: np.ndarray
    joints: dict[str, JointLog]
    window: tuple[float, float]
    meta: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    robot: dict | None = None


def error_stats(t: np.ndarray, err_rad: np.ndarray, window: tuple[float, float]):
    """(max |error| deg, RMS error deg) over the scoring window."""
    sel = (t >= window[0]) & (t <= window[1])
    e = np.degrees(err_rad[sel])
    if e.size == 0:
        return float("nan"), float("nan")
    return float(np.max(np.abs(e))), float(np.sqrt(np.mean(e * e)))


def json_clean(o):
    """``o`` with numpy scalars/arrays as Python numbers/lists, paths as
    strings and every non-finite float as None, so it prints as strict JSON."""
    if isinstance(o, bool) or o is None or isinstance(o, (str, int)):
        return o
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): json_clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_clean(v) for v in o]
    if isinstance(o, os.PathLike):
        return os.fspath(o)
    tolist = getattr(o, "tolist", None)       # numpy scalar or array
    if tolist is not None:
        return json_clean(tolist())
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def json_text(obj, indent: int | None = 2, sort_keys: bool = False) -> str:
    """The project's one JSON writer: strictly valid JSON (NaN/inf -> null)."""
    return json.dumps(json_clean(obj), indent=indent, allow_nan=False, sort_keys=sort_keys)
