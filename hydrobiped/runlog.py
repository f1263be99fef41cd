"""In-memory log of one run: the contract between the simulations (bench,
walk) and what sits on top of them (summaries, Rerun recording, review).

All arrays are SI (Pa, m, rad, rpm for pump speeds) and sampled on the run's
time vector ``t`` (s).  Physics modules never import the recorder; they fill a
:class:`RunLog` and the CLI hands it to :mod:`hydrobiped.record.recording`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

__all__ = ["JointLog", "RunLog", "MODE_FLOW", "MODE_PRESSURE", "error_stats", "json_clean",
           "json_text", "Column", "COLUMNS", "COLUMN", "PRESSURE_COLUMNS", "OFFSET_FIELDS",
           "columns_from_joint", "columns_from_trace"]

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


@dataclass(frozen=True)
class Column:
    """One measured-data column (docs/model.md, Data format) and the names the
    same signal has in a run log (:class:`JointLog` field) and in the bench's
    sampled trace (``Trace`` column of the open-loop bench).  The file holds
    ``SI value * scale``."""
    name: str
    log: str | None
    trace: str | None
    scale: float
    unit: str


_DEG = 180.0 / math.pi
# The one map between traces, run logs and datasets; everything that writes or
# reads a dataset column by a signal's name goes through it.
COLUMNS = (
    Column("pump_speed_cmd_rpm", "pump_speed_cmd", None, 1.0, "rpm"),
    Column("p_a_mpa", "p_a", "p_a", 1e-6, "MPa"),
    Column("p_b_mpa", "p_b", "p_b", 1e-6, "MPa"),
    Column("valve_1a_cmd", "valve_1a", None, 1.0, "1"),
    Column("valve_1b_cmd", "valve_1b", None, 1.0, "1"),
    Column("p_cap_mpa", "p_cap", "p_c", 1e-6, "MPa"),
    Column("p_rod_mpa", "p_rod", "p_r", 1e-6, "MPa"),
    Column("joint_deg", "theta", "theta", _DEG, "deg"),
    Column("joint_demand_deg", "theta_demand", None, _DEG, "deg"),
    Column("pump_speed_rpm", "pump_speed", "n", 1.0, "rpm"),
    Column("pfcv_y_mm", "poppet_y", "y", 1e3, "mm"),
)
COLUMN = {c.name: c for c in COLUMNS}
PRESSURE_COLUMNS = ("p_a_mpa", "p_b_mpa", "p_cap_mpa", "p_rod_mpa")
# pressure column -> its sensor-offset field in a model's [calibration]
OFFSET_FIELDS = {"p_a_mpa": "p_a_offset", "p_b_mpa": "p_b_offset",
                 "p_cap_mpa": "p_cap_offset", "p_rod_mpa": "p_rod_offset"}


def columns_from_joint(t: np.ndarray, j: JointLog) -> dict[str, np.ndarray]:
    """A dataset's columns (file units) from one joint's run log."""
    out = {"time_s": t}
    for c in COLUMNS:
        out[c.name] = getattr(j, c.log) * c.scale
    return out


def columns_from_trace(t: np.ndarray, tr, u: np.ndarray) -> dict[str, np.ndarray]:
    """A dataset's columns from an open-loop trace ``tr`` and its inputs
    ``u`` (n, 3): pump speed command rpm, valve 1a, valve 1b."""
    inputs = {"pump_speed_cmd_rpm": u[:, 0], "valve_1a_cmd": u[:, 1], "valve_1b_cmd": u[:, 2]}
    out = {"time_s": t}
    for c in COLUMNS:
        if c.trace is not None:
            out[c.name] = getattr(tr, c.trace) * c.scale
        elif c.name in inputs:
            out[c.name] = inputs[c.name]
    return out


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
