"""The recording's file format: entity paths, the signal table, names."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from hydrobiped.runlog import JointLog


# ---------------------------------------------------------------- format
FORMAT = "hydrobiped-recording/1"
APP_ID = "hydrobiped"
TIMELINE = "sim_time"

E_WORLD = "world"                        # 3D root (Z up)
E_BODIES = "world/bodies"                # world/bodies/<body>: Transform3D (world pose)
#                                          world/bodies/<body>/<geom>: static shape + local pose
E_CONTACTS = "world/contacts"            # Points3D, contact points
E_CONTACT_FORCES = "world/contact_forces"  # Arrows3D, force * CONTACT_FORCE_SCALE
E_ZMP = "world/zmp"                      # Points3D
E_SUPPORT = "world/support_polygon"      # LineStrips3D (closed)
E_BENCH_LINKAGE = "world/bench/linkage"  # LineStrips3D: input crank, coupler, output crank
E_BENCH_CYLINDER = "world/bench/cylinder"  # LineStrips3D: base pivot G -> rod end P
E_BENCH_PIVOTS = "world/bench/pivots"    # Points3D: O, Q, G, P, T
E_JOINTS = "joints"                      # joints/<joint>/<signal group> (SIGNALS)
E_TIME = "run/t_s"                       # exact float64 sample time (s), for scoring
E_META = "meta"
E_META_FORMAT = "meta/format"            # TextDocument FORMAT
E_META_RUN = "meta/run"                  # TextDocument JSON: kind, window, joints, entity names
E_META_INFO = "meta/info"                # TextDocument JSON: RunLog.meta (all of it)
E_META_SUMMARY = "meta/summary"          # TextDocument JSON: RunLog.summary (run's own)
E_META_STATUS = "meta/status"            # TextDocument: recording / complete / interrupted ...
E_META_OVERVIEW = "meta/overview"        # TextDocument markdown: status, short meta, summary
E_META_TEXT = "meta/text"                # meta/text/<key>: TextDocument per multi-line meta value

CONTACT_FORCE_SCALE = 1e-3               # m of arrow per N
FLOOR_RGBA = (0.42, 0.46, 0.5, 1.0)      # colour of planes (floors) in the 3D view
_DEG = 180.0 / math.pi
_NAN = float("nan")


@dataclass(frozen=True)
class Signal:
    """One time-series entity per joint: ``joints/<joint>/<path>``, one row
    per sample holding ``len(fields)`` float64 values = SI value * scale."""
    path: str
    fields: tuple[str, ...]
    scale: float
    unit: str
    names: tuple[str, ...]


# "error" is derived: theta_demand - theta.
SIGNALS: tuple[Signal, ...] = (
    Signal("pressure", ("p_a", "p_b", "p_cap", "p_rod"), 1e-6, "MPa",
           ("p_A", "p_B", "p_cap", "p_rod")),
    Signal("poppet", ("poppet_y", "poppet_y_pred"), 1e3, "mm",
           ("y plant", "y predicted")),
    Signal("mode", ("mode",), 1.0, "0 = flow, 1 = pressure", ("mode",)),
    Signal("valves", ("valve_1a", "valve_1b"), 1.0, "opening 0..1", ("valve 1a", "valve 1b")),
    Signal("pump", ("pump_speed_cmd", "pump_speed"), 1.0, "rpm", ("command", "actual")),
    Signal("cylinder/x", ("x",), 1e3, "mm", ("x",)),
    Signal("cylinder/force", ("force",), 1.0, "N", ("force",)),
    Signal("angle", ("theta_demand", "theta"), _DEG, "deg", ("demand", "actual")),
    Signal("error", ("error",), _DEG, "deg", ("demand - actual",)),
)
JOINT_FIELDS = tuple(JointLog.__dataclass_fields__)   # SI fields of a JointLog

# Every joint of a walk (RunLog.robot["joint_series"]): angle (demand, actual)
# and torque.  Hydraulic joints take only the torque from here (their angle is
# in SIGNALS); the others are logged at ``joint_rate_hz``.
JOINT_SERIES: tuple[Signal, ...] = (
    Signal("angle", ("theta_demand", "theta"), _DEG, "deg", ("demand (deg)", "actual (deg)")),
    Signal("torque", ("tau",), 1.0, "N m", ("torque (N m)",)),
)
# fixed colours, so the compact panel needs no legends
JOINT_SERIES_COLORS = {"angle": [(150, 150, 150), (40, 110, 200)], "torque": [(220, 120, 30)]}

_SAFE = re.compile(r"[^A-Za-z0-9_\-.]")


def entity_name(name: str) -> str:
    """Entity-path part for a joint / body / geom name (unsafe chars -> _)."""
    s = _SAFE.sub("_", str(name))
    return s or "_"


def joint_entity(joint: str, signal: str | None = None) -> str:
    base = f"{E_JOINTS}/{entity_name(joint)}"
    return base if signal is None else f"{base}/{signal}"
