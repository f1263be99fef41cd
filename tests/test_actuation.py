"""The actuation counters (hydrobiped/control/actuation.py) on signals with known counts."""
import math

import numpy as np

from hydrobiped.control.actuation import ACTUATION_KEYS, actuation_stats, turning_points
from hydrobiped.runlog import JointLog


def test_turning_points_counts_reversals_beyond_the_band():
    t = np.arange(0, 12, 1e-3)
    x = 0.35 * np.sin(2 * math.pi * 0.25 * t)          # 3 periods: 6 turning points
    assert turning_points(x, math.radians(0.1)) == 6
    # dither smaller than the band is not a reversal
    assert turning_points(x + 1e-4 * np.sin(2 * math.pi * 50 * t), math.radians(0.1)) == 6
    assert turning_points(np.zeros(10), 0.01) == 0


def _joint(t, n_cmd, y, theta_d, mode):
    j = JointLog.empty(t.size)
    j.pump_speed_cmd, j.poppet_y, j.theta_demand, j.mode = n_cmd, y, theta_d, mode
    return j


def test_actuation_stats_known_signal():
    t = np.arange(0, 4.0, 1e-3)
    theta_d = 0.3 * np.sin(2 * math.pi * 0.5 * t)                 # 4 reversals in 4 s
    n_cmd = 1000.0 * np.cos(2 * math.pi * 0.5 * t)               # 4 sign changes
    n_cmd[100:110] = 6000.0                                       # 10 samples at the limit
    y = np.where(np.cos(2 * math.pi * 0.5 * t) > 0, 0.0, 2e-3)   # a seat switch per reversal
    mode = (np.abs(np.cos(2 * math.pi * 0.5 * t)) < 0.1).astype(np.int8)
    a = actuation_stats(t, _joint(t, n_cmd, y, theta_d, mode), (0.0, 4.0), 2e-3, 6000.0)
    assert set(a) == set(ACTUATION_KEYS)
    assert a["pump_reversals_per_demand_reversal"] == 1.0
    assert a["pfcv_switches_per_demand_reversal"] == 1.0
    assert a["speed_limit_fraction"] == 10 / t.size
    assert a["pressure_mode_fraction"] == float(np.mean(mode == 1))
    assert a["max_cmd_slew_rpm_per_s"] > 4.0e6                   # the 1000 -> 6000 jump
