"""Bench experiments: the paper's Section III comparison, the outer loop's
damping, and what the drive is asked (docs/control.md).

Reference figures measured on this implementation (``hydrobiped bench all
--json``; max error, deg; nominal model, models/controller.toml: every
controller with its own gains chosen by one rule, docs/control.md section 5):

    case       baseline  proposed  improved   ideal-PFCV baseline   paper
    sine-0.25    5.24      1.78      1.48          2.97             2.8 / 0.8
    sine-0.5     5.38      1.31      0.53          1.89             2.4 / 0.9
    walking      7.54      2.48      2.19          4.60             4.1 / 1.6

Targets that this model misses are strict xfail tests with the measured
number in the reason (never loosened).
"""
import math

import numpy as np
import pytest

from hydrobiped.control import experiments as ex
from hydrobiped.control.actuation import turning_points
from hydrobiped.params import load_model

MEASURED = {  # (baseline, proposed, improved) max error, deg
    "sine-0.25": (5.24, 1.78, 1.48),
    "sine-0.5": (5.38, 1.31, 0.53),
    "walking": (7.54, 2.48, 2.19),
}
TOL = 1.05  # regression margin over the measured figure
SLEW = 50000.0


@pytest.fixture(scope="module")
def result():
    runs = {}
    out = ex.bench_all(keep_runs=runs)
    return out, runs


@pytest.fixture(scope="module")
def table(result):
    return result[0]["cases"]


@pytest.mark.parametrize("case", list(MEASURED))
def test_errors_do_not_regress(table, case):
    e = table[case]
    for i, name in enumerate(ex.CONTROLLER_NAMES):
        assert e[f"{name}_max_err_deg"] <= MEASURED[case][i] * TOL, name
        assert e[f"{name}_rms_err_deg"] < e[f"{name}_max_err_deg"]


@pytest.mark.parametrize("case", list(MEASURED))
def test_proposed_cuts_baseline_by_50_percent(table, case):
    """Target: the proposed controller at least 50 % below the baseline, each
    with its own gains by the same rule (measured 66 / 76 / 67 %)."""
    e = table[case]
    assert e["proposed_max_err_deg"] <= 0.5 * e["baseline_max_err_deg"]


@pytest.mark.parametrize("case", list(MEASURED))
def test_improved_beats_proposed(table, case):
    """Measured 1.48 / 0.53 / 2.19 against 1.78 / 1.31 / 2.48 deg (with the
    seat reaction time, docs/control.md section 5; before it, 1.80 and 2.58
    deg on sine-0.25 and walking, no better than proposed)."""
    e = table[case]
    assert e["improved_max_err_deg"] < 0.95 * e["proposed_max_err_deg"]


@pytest.mark.xfail(strict=True, reason="target missed: the improved controller is 12 % below "
                   "the proposed one on walking (2.19 vs 2.48 deg), not 30 %; its nominal "
                   "optimum under the actuation rules alone reaches 1.72 deg but fails the "
                   "motor-lag rule")
def test_target_improved_30_percent_on_walking(table):
    e = table["walking"]
    assert e["improved_max_err_deg"] <= 0.7 * e["proposed_max_err_deg"]


@pytest.mark.parametrize("case", ["sine-0.25", "sine-0.5"])
def test_target_baseline_in_paper_range(table, case):
    """The baseline with its own tuned gains: 5.24 / 5.38 deg (target 1.5-6)."""
    assert 1.5 <= table[case]["baseline_max_err_deg"] <= 6.0


@pytest.mark.xfail(strict=True, reason="target missed: the best baseline the tuning rule "
                   "allows has 7.54 deg on walking (target 1.5-6 deg; paper 4.1); sets with "
                   "less (6.9-7.3 deg) ring (damping below 0.35) or grow by > 25 % with a "
                   "10 ms motor lag")
def test_target_baseline_in_paper_range_walking(table):
    assert 1.5 <= table["walking"]["baseline_max_err_deg"] <= 6.0


@pytest.mark.xfail(strict=True, reason="stretch target missed: proposed 1.78 / 1.31 / 2.48 deg "
                   "vs paper 0.8 / 0.9 / 1.6")
@pytest.mark.parametrize("case", list(MEASURED))
def test_stretch_proposed_at_or_below_paper(table, case):
    assert table[case]["proposed_max_err_deg"] <= ex.PAPER[case][1]


@pytest.mark.parametrize("case", list(MEASURED))
def test_ideal_pfcv_shows_the_poppet_share(result, case):
    """The baseline on an ideal PFCV (light, frictionless poppet in plant and
    predictor) keeps only the loop's own error: measured 2.97 / 1.89 / 4.60
    deg, 57 / 35 / 61 % of the baseline's (with the former, weaker gains it
    was a quarter: the strong baseline's error is mostly its own loop's)."""
    out = result[0]
    ideal = out["ideal_pfcv"][case]["baseline_max_err_deg"]
    assert ideal < 0.7 * out["cases"][case]["baseline_max_err_deg"]
    assert ideal > out["cases"][case]["improved_max_err_deg"] * 0.5   # a real loop error


# -- the drive a real motor-pump can be -------------------------------------------

@pytest.mark.parametrize("case", list(MEASURED))
@pytest.mark.parametrize("name", ex.CONTROLLER_NAMES)
def test_actuation_limits(table, case, name):
    """At most 2 pump reversals and 1 completed PFCV switch per demand
    reversal, at the speed limit at most 1 % of the time, slew-limited
    command (measured: 1-2 reversals, 0.75-1 switches, 0 % at the limit,
    largest slew 44,000-50,000 rpm/s)."""
    a = table[case]["actuation"][name]
    assert a["pump_reversals_per_demand_reversal"] <= 2.0
    assert a["pfcv_switches_per_demand_reversal"] <= 1.0
    assert a["speed_limit_fraction"] <= 0.01
    assert a["max_cmd_slew_rpm_per_s"] <= SLEW * (1 + 1e-9)
    if name == "baseline":
        assert a["pressure_mode_fraction"] == 0.0


@pytest.mark.parametrize("case", list(MEASURED))
@pytest.mark.parametrize("name", ["proposed", "improved"])
def test_pump_reverses_about_once_per_demand_reversal(table, case, name):
    """Target ~1 pump reversal per demand reversal (measured 1.0 on every case)."""
    assert table[case]["actuation"][name]["pump_reversals_per_demand_reversal"] <= 1.25


@pytest.mark.xfail(strict=True, reason="target missed: the tuned baseline reverses its pump "
                   "2.0 times per demand reversal on sine-0.25 and walking (an overshoot after "
                   "the PFCV transit that the position loop corrects), 1.0 on sine-0.5")
@pytest.mark.parametrize("case", ["sine-0.25", "walking"])
def test_baseline_pump_reverses_about_once(table, case):
    assert table[case]["actuation"]["baseline"]["pump_reversals_per_demand_reversal"] <= 1.25


@pytest.mark.parametrize("case", list(MEASURED))
def test_one_pressure_mode_cycle_per_demand_reversal(result, case):
    """Fig. 5 latched: pressure mode is entered at most once per demand
    reversal, and the pump command's slew is what the drive allows."""
    runs = result[1][case]
    for name in ("proposed", "improved"):
        r = runs[name]
        j = r.joints["hip"]
        sel = (r.t >= r.window[0]) & (r.t <= r.window[1])
        entries = int(np.count_nonzero(np.diff(j.mode[sel].astype(int)) == 1))
        reversals = turning_points(j.theta_demand[sel], math.radians(0.1))
        assert 1 <= entries <= reversals, name
        dn = np.abs(np.diff(j.pump_speed_cmd)) / np.diff(r.t)
        assert dn.max() <= SLEW * (1 + 1e-9)


@pytest.mark.parametrize("name", ex.CONTROLLER_NAMES)
def test_outer_loop_damping_ratio(name):
    """Every controller's step responses (2 deg steps towards the seated port,
    at +10 and -10 deg) overshoot no more than a second-order loop with a
    damping ratio of 0.35, nominal and with a 10 ms motor lag (the tuning
    rule); measured 0.48 / 0.36 (baseline), 0.64 / 0.39 (proposed), 0.36 /
    0.35 (improved)."""
    assert ex.step_damping(name)["zeta"] >= 0.35
    lag = load_model().replace(**{"effects.motor_lag": 0.01})
    assert ex.step_damping(name, model=lag, ctrl_model=load_model())["zeta"] >= 0.35


def test_overshoot_damping_formula():
    assert ex.overshoot_damping(0.0) == 1.0
    # 16.3 % overshoot is the classic zeta = 0.5
    assert ex.overshoot_damping(math.exp(-math.pi * 0.5 / math.sqrt(0.75))) == \
        pytest.approx(0.5, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", ex.CONTROLLER_NAMES)
def test_motor_lag_robustness(table, name):
    """Each controller's max error with the catalog's motor_lag (10 ms) stays
    within 25 % of its nominal figure on every case (part of the tuning rule;
    measured growth at most 21 % baseline, 19 % proposed, 23 % improved)."""
    lag = load_model().replace(**{"effects.motor_lag": 0.01})
    for case in MEASURED:
        e = ex.run_case(case, name, model=lag, ctrl_model=load_model()).summary["max_err_deg"]
        assert e <= 1.25 * table[case][f"{name}_max_err_deg"], case


# -- runs -------------------------------------------------------------------------

def test_runlog_complete_and_sampled_at_control_period():
    r = ex.run_case("walking", "proposed")
    assert r.kind == "bench" and list(r.joints) == ["hip"]
    j = r.joints["hip"]
    assert np.allclose(np.diff(r.t), 1e-3)
    for f in j.__dataclass_fields__:
        v = getattr(j, f)
        if f == "poppet_y_pred":
            continue
        assert v.shape == r.t.shape, f
        assert np.all(np.isfinite(v)), f
    assert set(np.unique(j.mode)) <= {0, 1} and j.mode.dtype == np.int8
    assert r.window == (ex.GAIT_CYCLE, 3 * ex.GAIT_CYCLE)
    assert np.all(np.isnan(ex.run_case("walking", "baseline").joints["hip"].poppet_y_pred))


def test_walking_pattern_documented_shape():
    t = np.linspace(0, ex.GAIT_CYCLE, 2000)
    th = np.degrees([ex.walking_hip_pitch(x)[0] for x in t])
    assert 19.0 < th.max() < 24.0 and -15.0 < th.min() < -10.0
    a = ex.walking_hip_pitch(0.3)
    b = ex.walking_hip_pitch(0.3 + ex.GAIT_CYCLE)
    assert np.allclose(a, b)
    h = 1e-5  # omega, alpha are the derivatives
    d = (ex.walking_hip_pitch(0.3 + h)[0] - ex.walking_hip_pitch(0.3 - h)[0]) / (2 * h)
    assert d == pytest.approx(a[1], rel=1e-6)


def test_deterministic_with_noise():
    m = load_model()
    plant, sens = ex.mismatch_sample(m, np.random.default_rng(5))
    a = ex.run_case("sine-0.5", "proposed", model=plant, ctrl_model=m, sensor_model=sens, seed=11)
    b = ex.run_case("sine-0.5", "proposed", model=plant, ctrl_model=m, sensor_model=sens, seed=11)
    assert a.summary == b.summary
    np.testing.assert_array_equal(a.joints["hip"].theta, b.joints["hip"].theta)
    c = ex.run_case("sine-0.5", "proposed", model=plant, ctrl_model=m, sensor_model=sens, seed=12)
    assert c.summary["max_err_deg"] != a.summary["max_err_deg"]


@pytest.mark.slow
def test_tune_v0k_short_sweep():
    from hydrobiped.study import builtin
    out = builtin.tune_v0k(values=[56.8, 104.1, 160.9])
    assert len(out["curve"]) == 3
    assert all(math.isfinite(c["max_err_deg"]) for c in out["curve"])
