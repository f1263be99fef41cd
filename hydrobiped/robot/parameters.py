"""Typed parameters of the walking robot: ``models/robot.toml``.

Sections (file keys carry their unit as a suffix; values are converted to SI
and range-checked, and every error names the file, section and key, like
the circuit and controller files):

* ``[gait]``: the gait plan (:class:`~hydrobiped.robot.gait.GaitParams`);
* ``[balance]``: the stabiliser (:class:`~hydrobiped.robot.balance.BalanceGains`);
* ``[servo_hip]``: the electric hip-pitch servo of ``--hips servo``
  (:class:`~hydrobiped.robot.walk.ServoHipActuator`);
* ``[fall]``: the fall limits of the walk;
* ``[hydraulic_hip]``: what the plan asks of hydraulic hips
  (:class:`HydraulicHipPlan`).

A file may name ``base = "other.toml"`` (relative to itself, or else a
bundled file of that name) whose values it then overrides; keys it omits keep
the defaults (the dataclass defaults, which ``tests/test_robot_params.py``
holds equal to the shipped file).  Leg lengths are not parameters: they are
read from the MJCF (:func:`hydrobiped.robot.ik.leg_lengths`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from hydrobiped.robot.gait import GaitParams
from hydrobiped.params import ModelFileError, base_path, models_dir, q, read_toml, section_from
from hydrobiped.robot.balance import BalanceGains

__all__ = ["RobotParams", "ServoHip", "FallLimits", "HydraulicHipPlan", "load_robot_params",
           "robot_params_path"]

_U = {"": 1.0, "m": 1.0, "s": 1.0, "deg": math.pi / 180.0, "rad": 1.0, "per_s": 1.0,
      "rad_per_rad": 1.0, "rad_s_per_rad": 1.0, "rad_per_m": 1.0, "rad_per_s_m": 1.0,
      "nm_per_rad": 1.0, "nm_s_per_rad": 1.0, "nm": 1.0, "rad_per_s2": 1.0}


def _q(default, unit, lo=-math.inf, hi=math.inf, doc="", lo_open=False):
    return q(default, unit, lo, hi, doc, lo_open, units=_U)


@dataclass(frozen=True)
class ServoHip:
    kp: float = _q(4000.0, "nm_per_rad", 0.0, doc="position gain")
    kd: float = _q(60.0, "nm_s_per_rad", 0.0, doc="rate gain")
    tau_max: float = _q(300.0, "nm", 0.0, lo_open=True, doc="torque limit")


@dataclass(frozen=True)
class HydraulicHipPlan:
    hip_accel_max: float = _q(100.0, "rad_per_s2", 0.0, 1e6,
                              doc="the plan's hip-pitch acceleration bound when the hips are "
                                  "hydraulic and [gait] sets none (0: none either)")


@dataclass(frozen=True)
class FallLimits:
    pelvis_z_min: float = _q(0.55, "m", 0.0, 2.0, doc="fallen: pelvis origin below")
    tilt_max: float = _q(35.0, "deg", 0.0, 90.0, lo_open=True, doc="fallen: trunk tilt above")


@dataclass(frozen=True)
class _GaitFile:
    steps: float = _q(20, "", 1, 200)
    step_length: float = _q(0.25, "m", 0.0, 0.5)
    step_time: float = _q(0.96, "s", 0.5, 3.0)
    double_support: float = _q(0.06, "s", 0.0, 1.0, lo_open=True)
    foot_y: float = _q(0.069, "m", 0.0, 0.3)
    swing_height: float = _q(0.05, "m", 0.0, 0.3)
    heel_strike_angle: float = _q(3.0, "deg", 0.0, 30.0)
    toe_off_angle: float = _q(18.0, "deg", 0.0, 60.0)
    heel_roll_time: float = _q(0.12, "s", 0.0, 1.0)
    toe_rise_lead: float = _q(0.15, "s", 0.0, 1.0)
    zmp_heel: float = _q(-0.04, "m", -0.2, 0.2)
    zmp_toe: float = _q(0.15, "m", -0.2, 0.3)
    zmp_toe_frac: float = _q(0.6, "", 0.0, 1.0)
    zmp_flat_start: float = _q(0.0, "m", -0.2, 0.2)
    zmp_flat_end: float = _q(0.05, "m", -0.2, 0.2)
    zmp_inset: float = _q(0.0, "m", -0.1, 0.1)
    pelvis_yaw_amp: float = _q(6.0, "deg", 0.0, 30.0)
    pelvis_roll_amp: float = _q(0.0, "deg", -10.0, 10.0)
    knee_min: float = _q(4.0, "deg", 0.0, 60.0)
    knee_max: float = _q(9.0, "deg", 0.0, 180.0)
    hip_accel_max: float = _q(0.0, "rad_per_s2", 0.0, 1e6,
                              doc="planned hip-pitch acceleration bound (0: none)")
    height_window: float = _q(0.08, "s", 0.0, 1.0)
    start_time: float = _q(1.2, "s", 0.0, 10.0)
    end_time: float = _q(1.5, "s", 0.0, 10.0)
    dt: float = _q(0.01, "s", 0.001, 0.05)
    preview_time: float = _q(1.6, "s", 0.0, 5.0, lo_open=True)
    preview_q: float = _q(1.0, "", 0.0, lo_open=True)
    preview_r: float = _q(1e-6, "", 0.0, lo_open=True)
    zmp_passes: float = _q(0, "", 0, 5)


@dataclass(frozen=True)
class _BalanceFile:
    att_kp: float = _q(0.5, "rad_per_rad", 0.0, 10.0)
    att_kd: float = _q(0.2, "rad_s_per_rad", 0.0, 10.0)
    dcm_k: float = _q(2.0, "per_s", 0.0, 50.0)
    zmp_max: float = _q(0.08, "m", 0.0, 0.3)
    ank_ff: float = _q(0.15, "rad_per_m", 0.0, 5.0)
    zmp_ki: float = _q(0.0, "rad_per_s_m", 0.0, 100.0)
    zmp_leak: float = _q(0.3, "s", 0.0, 100.0, lo_open=True)
    zmp_tau: float = _q(0.01, "s", 0.0, 1.0)
    int_max: float = _q(0.08, "rad", 0.0, 1.0)
    swing_att: float = _q(1.0, "", 0.0, 2.0)
    hip_roll_share: float = _q(0.0, "", 0.0, 1.0)
    fade_in: float = _q(0.5, "s", 0.0, 10.0, lo_open=True)
    ankle_leg_att: float = _q(0.0, "", 0.0, 1.0)
    foot_relative: float = _q(1.0, "", 0.0, 1.0, doc="1: CoM error relative to the feet")
    drift_tau: float = _q(0.05, "s", 0.0, 10.0)


_INTS = {"steps", "zmp_passes"}
_BOOLS = {"foot_relative"}


@dataclass(frozen=True)
class RobotParams:
    gait: GaitParams = field(default_factory=GaitParams)
    balance: BalanceGains = field(default_factory=BalanceGains)
    servo_hip: ServoHip = field(default_factory=ServoHip)
    fall: FallLimits = field(default_factory=FallLimits)
    hydraulic_hip: HydraulicHipPlan = field(default_factory=HydraulicHipPlan)
    source: str = field(default="", repr=False, compare=False)


def robot_params_path() -> Path:
    return models_dir() / "robot.toml"


def _file_view(schema: type, values) -> object:
    """A schema instance (SI values) holding the fields of ``values``."""
    return schema(**{f.name: float(getattr(values, f.name)) for f in dataclasses.fields(schema)})


def _section(where: str, sec: str, table, current, schema: type | None):
    if schema is None:                      # the section is its own schema
        return section_from(f"{where}: [{sec}]", type(current), table, current)
    view = section_from(f"{where}: [{sec}]", schema, table, _file_view(schema, current))
    kw = {}
    for f in dataclasses.fields(schema):
        v = getattr(view, f.name)
        if f.name in _INTS:
            if v != int(v):
                raise ModelFileError(f"{where}: [{sec}].{f.name}: expected a whole number, "
                                     f"got {v!r}")
            v = int(v)
        kw[f.name] = bool(v) if f.name in _BOOLS else v
    return dataclasses.replace(current, **kw)


_SCHEMAS = {"gait": _GaitFile, "balance": _BalanceFile, "servo_hip": None, "fall": None,
            "hydraulic_hip": None}


def _base(where: str, p: Path, data: dict) -> RobotParams:
    bpath = base_path(where, p, data)
    return load_robot_params(bpath) if bpath is not None else RobotParams()


def load_robot_params(path: str | Path | None = None) -> RobotParams:
    """Read a robot parameter file (default ``models/robot.toml``)."""
    p = Path(path) if path is not None else robot_params_path()
    where = str(p)
    data, text = read_toml(p, "robot parameter file")
    out = _base(where, p, data)
    for sec, table in data.items():
        if sec == "base":
            continue
        if sec not in _SCHEMAS:
            raise ModelFileError(f"{where}: [{sec}]: unknown section "
                                 f"(known: {', '.join(_SCHEMAS)})")
        out = dataclasses.replace(out, **{sec: _section(where, sec, table, getattr(out, sec),
                                                         _SCHEMAS[sec])})
    return dataclasses.replace(out, source=text)
