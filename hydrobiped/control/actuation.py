"""What the actuation of a run asked of the drive and the valve: counts that
tell whether a real motor-pump could have done it (``docs/control.md``,
"Actuation a real drive can do").

:func:`actuation_stats` reads a :class:`~hydrobiped.runlog.JointLog` over a
scoring window and returns, per demand reversal, how often the pump command
changed sign and how often the plant's PFCV poppet completed a switch from
one seat to the other; the fraction of the time in pressure mode and at the
pump's speed limit; and the largest slew of the pump command.

Counting rules (chosen so that numerical dither does not count):

* a *demand reversal* is a turning point of the demanded angle that moves
  back by more than ``demand_band`` (0.1 deg) from its extremum;
* a *pump reversal* is a change of sign of the command between values
  beyond ``speed_band`` (10 rpm) in magnitude;
* a *PFCV switch* is a poppet that leaves one seat and reaches the other.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ACTUATION_KEYS", "actuation_stats", "turning_points"]

ACTUATION_KEYS = ("pump_reversals_per_demand_reversal", "pfcv_switches_per_demand_reversal",
                  "pressure_mode_fraction", "speed_limit_fraction", "max_cmd_slew_rpm_per_s")

DEMAND_BAND_RAD = math.radians(0.1)
SPEED_BAND_RPM = 10.0


def turning_points(x: np.ndarray, band: float) -> int:
    """Number of reversals of ``x`` that retrace more than ``band``."""
    count, direction = 0, 0
    hi = lo = x[0] if x.size else 0.0
    for v in x[1:]:
        if direction >= 0:          # rising (or not yet known)
            hi = max(hi, v)
            if v < hi - band:
                count += direction > 0
                direction, lo = -1, v
                continue
        if direction <= 0:          # falling (or not yet known)
            lo = min(lo, v)
            if v > lo + band:
                count += direction < 0
                direction, hi = 1, v
    return int(count)


def _sign_changes(n: np.ndarray, band: float) -> int:
    s = np.sign(n[np.abs(n) > band])
    return int(np.count_nonzero(s[1:] != s[:-1])) if s.size > 1 else 0


def _seat_switches(y: np.ndarray, stroke: float, tol: float = 1e-9) -> int:
    seat = np.where(y <= tol, 0, np.where(y >= stroke - tol, 1, -1))
    s = seat[seat >= 0]
    return int(np.count_nonzero(s[1:] != s[:-1])) if s.size > 1 else 0


def actuation_stats(t: np.ndarray, joint, window: tuple[float, float], pfcv_stroke: float,
                    speed_limit: float) -> dict:
    """The five actuation figures of one joint over ``window`` (s)."""
    sel = (t >= window[0]) & (t <= window[1])
    n_cmd = np.asarray(joint.pump_speed_cmd)[sel]
    if n_cmd.size < 2:
        return {k: math.nan for k in ACTUATION_KEYS}
    reversals = max(turning_points(np.asarray(joint.theta_demand)[sel], DEMAND_BAND_RAD), 1)
    dt = np.diff(np.asarray(t)[sel])
    return {
        "pump_reversals_per_demand_reversal": _sign_changes(n_cmd, SPEED_BAND_RPM) / reversals,
        "pfcv_switches_per_demand_reversal":
            _seat_switches(np.asarray(joint.poppet_y)[sel], pfcv_stroke) / reversals,
        "pressure_mode_fraction": float(np.mean(np.asarray(joint.mode)[sel] == 1)),
        "speed_limit_fraction": float(np.mean(np.abs(n_cmd) >= speed_limit * (1 - 1e-9))),
        "max_cmd_slew_rpm_per_s": float(np.max(np.abs(np.diff(n_cmd)) / dt)),
    }
