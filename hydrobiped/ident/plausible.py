"""Is a measured dataset physically possible on the model's circuit?

A dataset in the wrong unit (bar, psi, kPa or Pa for MPa; milliradians for
degrees; deg/s for rpm) usually still parses.  These checks compare each
channel with what the model in use can reach and name the column, the row and
the likely unit mistake.

Limits, from the model (reference bench values in brackets):

* pressures at most the highest relief setting plus that valve's override at
  twice the pump's full flow plus 1 MPa, the highest of the relief valves
  [21 + 2 x 1.2 + 1 = 24.4 MPa].  The model's relief passes the full pump flow
  (displacement x speed limit) ``Q/G`` above its setting; twice that allows a
  real valve's steeper override and pressure spikes, and the 1 MPa covers
  transducer error and noise (about 3 % of a 35 MPa sensor's span).
* pressures at least the cavitation floor minus the same 1 MPa
  [-0.09 - 1 = -1.09 MPa]: gauge pressure cannot go below -0.1013 MPa.
* joint angles within the linkage's working range widened by 5 deg each way
  [-65 .. +50 deg]: room for an overshoot and the angle sensor's noise.
* pump speeds (command and measured) within the speed limit plus 10 %
  [6600 rpm]: the command is clipped at the limit; the measured speed may
  overshoot a little and carries noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hydrobiped.ident.dataset import PRESSURE_COLUMNS, DataError

__all__ = ["Limits", "limits_of", "check_columns", "first_violation", "SENSOR_ALLOWANCE_MPA",
           "JOINT_MARGIN_DEG", "SPEED_MARGIN"]

SENSOR_ALLOWANCE_MPA = 1.0
OVERRIDE_FLOW_FACTOR = 2.0
JOINT_MARGIN_DEG = 5.0
SPEED_MARGIN = 0.10

JOINT_COLUMNS = ("joint_deg", "joint_demand_deg")
SPEED_COLUMNS = ("pump_speed_cmd_rpm", "pump_speed_rpm")

# (name, factor): the value in that unit is `factor` times the value in MPa / deg / rpm
PRESSURE_UNITS = (("bar", 10.0), ("psi", 145.0377), ("kPa", 1e3), ("Pa", 1e6))
ANGLE_UNITS = (("mrad", 1e3 * math.pi / 180.0), ("degrees converted twice from rad",
                                                  180.0 / math.pi))
SPEED_UNITS = (("deg/s", 6.0),)


@dataclass(frozen=True)
class Limits:
    """Plausible ranges of a dataset's channels on one model (MPa, deg, rpm)."""
    p_min: float
    p_max: float
    relief: float           # highest relief setting, MPa
    floor: float            # cavitation floor, MPa
    theta_min: float
    theta_max: float
    speed_max: float
    speed_limit: float


def limits_of(model) -> Limits:
    """The :class:`Limits` of a :class:`~hydrobiped.params.Model`."""
    q_max = model.pump.displacement * model.pump.speed_limit / 60.0     # m^3/s
    tops = [(r.set_pressure + OVERRIDE_FLOW_FACTOR * q_max / r.override) / 1e6
            for r in (model.pump_relief, model.variable_relief)]
    relief = max(model.pump_relief.set_pressure, model.variable_relief.set_pressure) / 1e6
    floor = model.oil.pressure_floor / 1e6
    lk = model.linkage
    return Limits(p_min=floor - SENSOR_ALLOWANCE_MPA, p_max=max(tops) + SENSOR_ALLOWANCE_MPA,
                  relief=relief, floor=floor,
                  theta_min=math.degrees(lk.theta_min) - JOINT_MARGIN_DEG,
                  theta_max=math.degrees(lk.theta_max) + JOINT_MARGIN_DEG,
                  speed_max=model.pump.speed_limit * (1.0 + SPEED_MARGIN),
                  speed_limit=model.pump.speed_limit)


def _likely_unit(a: np.ndarray, lo: float, hi: float, units, base: str) -> str:
    """'looks like UNIT, not BASE (...)' for the first unit whose conversion
    puts every value of ``a`` in [lo, hi]; a plain hint otherwise."""
    for name, f in units:
        if np.all((a / f >= lo) & (a / f <= hi)):
            return (f"looks like {name}, not {base} (divided by {f:.4g} it would fit: "
                    f"{a.min() / f:.3g}..{a.max() / f:.3g} {base})")
    return f"check the column's unit ({base}) and the sensor's calibration"


def _first_outside(a: np.ndarray, lo: float, hi: float) -> int | None:
    bad = np.flatnonzero((a < lo) | (a > hi))
    return int(bad[0]) if bad.size else None


def _check(where, c, a, lo, hi, what, units, base, first_line) -> None:
    k = _first_outside(a, lo, hi)
    if k is None:
        return
    v = float(a[k])
    side = f"above {hi:.4g}" if v > hi else f"below {lo:.4g}"
    if base == "MPa" and a.max() <= hi:
        # only too low: a unit slip would scale the peaks too
        hint = "gauge pressure cannot go below -0.101 MPa: check the sensor's sign and offset"
    else:
        hint = _likely_unit(a, lo, hi, units, base)
    raise DataError(f"{where}: line {k + first_line}, column {c!r}: {v:g} {base} is {side} "
                    f"{base}, {what}; {hint}")


def _ranges(lim: Limits):
    """(columns, lo, hi, base unit, unit candidates, what) per channel kind."""
    return (
        (PRESSURE_COLUMNS, lim.p_min, lim.p_max, "MPa", PRESSURE_UNITS,
         f"outside what this circuit can reach ({lim.p_min:.4g}..{lim.p_max:.4g} MPa: "
         f"highest relief {lim.relief:g} MPa plus override margin, floor {lim.floor:g} MPa)"),
        (JOINT_COLUMNS, lim.theta_min, lim.theta_max, "deg", ANGLE_UNITS,
         f"outside the linkage's working range plus {JOINT_MARGIN_DEG:g} deg "
         f"({lim.theta_min:g}..{lim.theta_max:g} deg)"),
        (SPEED_COLUMNS, -lim.speed_max, lim.speed_max, "rpm", SPEED_UNITS,
         f"beyond the pump speed limit {lim.speed_limit:g} rpm plus {100 * SPEED_MARGIN:g} %"),
    )


def first_violation(cols: dict[str, np.ndarray], lim: Limits):
    """(column, row, value, lo, hi) of the first implausible sample, or None."""
    for names, lo, hi, *_ in _ranges(lim):
        for c in names:
            if c in cols:
                k = _first_outside(np.asarray(cols[c], dtype=float), lo, hi)
                if k is not None:
                    return c, k, float(cols[c][k]), lo, hi
    return None


def check_columns(where: str, cols: dict[str, np.ndarray], lim: Limits,
                  first_line: int = 2) -> None:
    """Raise :class:`~hydrobiped.ident.dataset.DataError` for the first channel
    outside ``lim``; ``first_line`` is the file line of row 0."""
    for names, lo, hi, base, units, what in _ranges(lim):
        for c in names:
            if c in cols:
                _check(where, c, cols[c], lo, hi, what, units, base, first_line)
