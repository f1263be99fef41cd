"""make-data: synthetic datasets in the SPEC 3 format (issue 6)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hydrobiped.cli import main
from hydrobiped.ident.dataset import read_dataset
from hydrobiped.ident.effects import CATALOG, get_effect, parse_effect_spec
from hydrobiped.params import load_model
from hydrobiped.ident.synth import make_dataset, open_loop_inputs


def run_cli(*argv):
    return main(list(argv))


def test_make_data_writes_spec3_dataset(tmp_path):
    out = tmp_path / "d.csv"
    assert run_cli("make-data", "--scenario", "valves-closed", "--effect", "motor_lag=0.03",
                   "--duration", "1", "--seed", "4", "--out", str(out)) == 0
    ds = read_dataset(out)
    for c in ("time_s", "pump_speed_cmd_rpm", "p_a_mpa", "p_b_mpa", "valve_1a_cmd",
              "valve_1b_cmd", "p_cap_mpa", "p_rod_mpa", "joint_deg", "pump_speed_rpm"):
        assert ds.has(c), c
    assert ds.t.size == 1001
    assert np.all(ds.columns["valve_1a_cmd"] == 0.0)
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["rig"] == "reference-bench"
    assert side["synthetic"]["effects"] == {"motor_lag": {"tau_m": 0.03}}
    # the measured speed lags the command: first-order lag, 30 ms
    n = ds.columns["pump_speed_rpm"]
    assert np.max(np.abs(n - ds.columns["pump_speed_cmd_rpm"])) > 20.0


def test_noise_is_seeded_and_scaled():
    m = load_model()
    a, _, _ = make_dataset(m, "valves-closed", {}, 0.05, seed=1, duration=0.5)
    b, _, _ = make_dataset(m, "valves-closed", {}, 0.05, seed=1, duration=0.5)
    c, _, _ = make_dataset(m, "valves-closed", {}, 0.05, seed=2, duration=0.5)
    assert np.array_equal(a["p_a_mpa"], b["p_a_mpa"])
    assert not np.array_equal(a["p_a_mpa"], c["p_a_mpa"])
    # cap pressure is exactly 0 valves-closed: what is left is the noise
    assert abs(np.std(a["p_cap_mpa"]) - 0.05) < 0.005


def test_open_loop_pattern_is_zero_mean_and_starts_smoothly():
    t, u = open_loop_inputs()
    n = u[:, 0]
    assert n[0] == 0.0 and abs(n[1]) < 1.0
    assert abs(np.mean(n)) < 0.05 * np.max(np.abs(n))
    assert np.all(u[:, 1:] == 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("effect", ["none"] + [e.name for e in CATALOG])
def test_open_loop_joint_stays_in_working_range(effect):
    """Every effect at the top of its plausible range: joint in -60..+45 deg."""
    m = load_model()
    eff = {}
    if effect != "none":
        e = get_effect(effect)
        eff = {effect: {p.name: p.plausible[1] for p in e.params}}
    for ks in (0.95, 1.05):
        cols, _, _ = make_dataset(m, "bench-open-loop", eff, 0.0, bulk_scale=ks)
        j = cols["joint_deg"]
        assert -60.0 < j.min() and j.max() < 45.0, (effect, ks, j.min(), j.max())


def test_parse_effect_spec():
    e, v = parse_effect_spec("cylinder_friction=40")
    assert e.name == "cylinder_friction" and v == {"F_c": 40.0, "b_c": 0.0}
    e, v = parse_effect_spec("cylinder_friction=40,200")
    assert v == {"F_c": 40.0, "b_c": 200.0}
    e, v = parse_effect_spec("internal_leakage=1e-12")
    assert math.isclose(v["C_il"], 1e-12)


@pytest.mark.parametrize("spec, words", [
    ("bogus=1", "unknown effect"),
    ("motor_lag", "needs a value"),
    ("motor_lag=fast", "not a number"),
    ("motor_lag=-0.1", ">= 0"),
    ("motor_lag=nan", "finite"),
    ("motor_lag=0.1,2", "at most 1"),
])
def test_bad_effect_option_is_one_line_error(tmp_path, capsys, spec, words):
    out = tmp_path / "d.csv"
    rc = run_cli("make-data", "--scenario", "valves-closed", "--effect", spec,
                 "--duration", "0.2", "--out", str(out))
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert err.startswith("hydrobiped: error:") and words in err and "\n" not in err
    assert not out.exists()


def test_bad_scenario_is_usage_error(tmp_path, capsys):
    assert run_cli("make-data", "--scenario", "walk", "--out", str(tmp_path / "d.csv")) == 2
    err = capsys.readouterr().err
    assert err.startswith("hydrobiped: error:") and "invalid choice: 'walk'" in err
    assert err.count("\n") == 1
