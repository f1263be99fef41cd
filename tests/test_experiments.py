"""Bench experiments: the paper's Section III table, against fixed figures.

Reference figures measured on this implementation (max error, deg; nominal
model, models/controller.toml):

    case       baseline  proposed  improved   paper baseline / proposed
    sine-0.25    1.58      0.93      0.53      2.8 / 0.8
    sine-0.5     2.66      2.61      2.50      2.4 / 0.9
    walking      1.33      0.82      0.58      4.1 / 1.6

(improved = PFCV leak feed-forward + load-compression feed-forward)

Targets of issue 3 that this model misses are kept as strict xfail tests
with the measured number in the reason (never loosened).
"""
import math

import numpy as np
import pytest

from hydrobiped import experiments as ex
from hydrobiped.params import load_model

MEASURED = {  # (baseline, proposed, improved) max error, deg
    "sine-0.25": (1.58, 0.93, 0.53),
    "sine-0.5": (2.66, 2.61, 2.50),
    "walking": (1.33, 0.82, 0.58),
}
TOL = 1.05  # regression margin over the measured figure


@pytest.fixture(scope="module")
def table():
    return ex.bench_all()["cases"]


@pytest.mark.parametrize("case", list(MEASURED))
def test_errors_do_not_regress(table, case):
    e = table[case]
    for i, name in enumerate(ex.CONTROLLER_NAMES):
        assert e[f"{name}_max_err_deg"] <= MEASURED[case][i] * TOL, name
        assert e[f"{name}_rms_err_deg"] < e[f"{name}_max_err_deg"]


@pytest.mark.parametrize("case", list(MEASURED))
def test_baseline_same_order_as_paper(table, case):
    assert 1.0 <= table[case]["baseline_max_err_deg"] <= 6.0


@pytest.mark.parametrize("case", list(MEASURED))
def test_proposed_beats_baseline(table, case):
    e = table[case]
    assert e["proposed_max_err_deg"] < e["baseline_max_err_deg"]
    assert e["improved_max_err_deg"] < e["proposed_max_err_deg"]


def test_walking_proposed_at_or_below_paper(table):
    assert table["walking"]["proposed_max_err_deg"] <= 1.6


@pytest.mark.xfail(strict=True, reason="target missed: proposed cuts the baseline by "
                   "41 % (sine-0.25), 2 % (sine-0.5), 38 % (walking), not 55 %")
@pytest.mark.parametrize("case", list(MEASURED))
def test_target_proposed_cuts_55_percent(table, case):
    e = table[case]
    assert e["proposed_max_err_deg"] <= 0.45 * e["baseline_max_err_deg"]


@pytest.mark.xfail(strict=True, reason="target missed: proposed 0.93 deg (sine-0.25) and "
                   "2.61 deg (sine-0.5) vs paper 0.8 / 0.9")
@pytest.mark.parametrize("case", ["sine-0.25", "sine-0.5"])
def test_target_proposed_at_or_below_paper_sines(table, case):
    assert table[case]["proposed_max_err_deg"] <= ex.PAPER[case][1]


@pytest.mark.xfail(strict=True, reason="target missed: improved beats proposed on walking "
                   "by 29.6 % (0.579 vs 0.822 deg), not 30 %")
def test_target_improved_30_percent_on_walking(table):
    e = table["walking"]
    assert e["improved_max_err_deg"] <= 0.7 * e["proposed_max_err_deg"]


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
    out = ex.tune_v0k(values=[56.8, 86.7, 160.9])
    assert len(out["curve"]) == 3
    assert all(math.isfinite(c["max_err_deg"]) for c in out["curve"])
