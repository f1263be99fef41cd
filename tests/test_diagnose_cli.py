"""diagnose CLI on bench-like data: --write-model reproduces the bench in a
replay (also when the cause is `none`), folder mode, make-data's bench
options.  Short valves-closed data to stay cheap.

Replay tolerance used here: with the written model, the replay's RMS
residual of every pressure channel is within 3x the noise the data were made
with; the nominal model misses that by far (so the check can fail).
Measured: p_a 2.6x / 1.8x the noise (none / motor lag), the rest at 1.0x;
nominal 20x / 100x.  What is left above the noise is the PFCV: fs0 and the
poppet mass trade off in the switch timing (fitted x1.05 / x1.03 against the
data's x0.90 / x1.07), plus the data's finer sub-step.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from hydrobiped.cli import main

NOISE = 0.02
REPLAY_TOL = 3.0       # replay RMS residual per pressure channel, in noise sd
RIG = ["--rig", "bulk_modulus=1.08", "--rig", "pfcv_friction=0.9", "--rig", "poppet_mass=1.07"]
OFFSETS = ["--pressure-offset", "p_a_mpa=0.04", "--pressure-offset", "p_b_mpa=-0.03",
           "--pressure-offset", "p_rod_mpa=0.02"]


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    data = np.array(rows[1:], dtype=float)
    return {c: data[:, i] for i, c in enumerate(head)}


def _replay_rms(tmp_path, data, model, name):
    out = tmp_path / f"{name}.csv"
    args = ["replay", str(data), "--out", str(out)] + (["--model", str(model)] if model else [])
    assert main(args) == 0
    sim, meas = _read(out), _read(data)
    return {c: float(np.sqrt(np.mean((sim[c] - meas[c]) ** 2)))
            for c in ("p_a_mpa", "p_b_mpa", "p_cap_mpa", "p_rod_mpa")}


def _make(tmp_path, name, extra, duration="4"):
    data = tmp_path / f"{name}.csv"
    assert main(["make-data", "--scenario", "valves-closed", "--duration", duration,
                 "--noise-mpa", str(NOISE), "--substep", "1.25e-5", "--seed", "5",
                 "--out", str(data), *RIG, *OFFSETS, *extra]) == 0
    return data


@pytest.mark.slow
@pytest.mark.parametrize("effect", [[], ["--effect", "motor_lag=0.03"]], ids=["none", "lag"])
def test_write_model_replays_the_bench(tmp_path, capsys, effect):
    data = _make(tmp_path, "d", effect)
    capsys.readouterr()
    mf = tmp_path / "cal.toml"
    assert main(["diagnose", str(data), "--json", "--quiet", "--write-model", str(mf)]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["cause"] == ("motor_lag" if effect else "none"), res["ranking"]
    nu = res["nuisance"]
    assert abs(nu["bulk_modulus"]["scale"] / 1.08 - 1) < 0.01, nu
    assert abs(nu["pressure_offsets_mpa"]["p_a_mpa"]["value"] - 0.04) < 0.01, nu
    fitted = _replay_rms(tmp_path, data, mf, "cal")
    nominal = _replay_rms(tmp_path, data, None, "nom")
    print(f"\nreplay RMS, calibrated {fitted}, nominal {nominal}")
    for c, v in fitted.items():
        assert v <= REPLAY_TOL * NOISE, (c, fitted)
    assert max(nominal.values()) > 3 * REPLAY_TOL * NOISE, nominal


def test_folder_mode_summary_and_json(tmp_path, capsys):
    folder = tmp_path / "runs"
    folder.mkdir()
    for name, eff in (("a", ["--effect", "motor_lag=0.03"]), ("b", [])):
        assert main(["make-data", "--scenario", "valves-closed", "--duration", "2.5",
                     "--seed", "1", "--out", str(folder / f"{name}.csv"), *eff]) == 0
    capsys.readouterr()
    assert main(["diagnose", str(folder), "--json", "--quiet", "--effects", "motor_lag",
                 "--no-pairs"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert [r["dataset"] for r in res["summary"]] == ["a.csv", "b.csv"]
    assert [r["cause"] for r in res["summary"]] == ["motor_lag", "none"]
    assert [d["dataset"] for d in res["datasets"]] == ["a.csv", "b.csv"]
    assert "nuisance" in res["datasets"][0]
    assert main(["diagnose", str(folder), "--quiet", "--effects", "motor_lag",
                 "--no-pairs"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith("dataset") and len(text) == 3


def test_folder_mode_bad_file_is_an_error(tmp_path, capsys):
    folder = tmp_path / "runs"
    folder.mkdir()
    (folder / "bad.csv").write_text("time_s,pump_speed_cmd_rpm\n0,0\n0.001,0\n")
    rc = main(["diagnose", str(folder), "--quiet"])
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.err.strip().startswith("hydrobiped: error:") and "bad.csv" in cap.err
    assert main(["diagnose", str(folder), "--write-model", str(tmp_path / "m.toml")]) == 2
    assert "single dataset" in capsys.readouterr().err


@pytest.mark.parametrize("args, words", [
    (["--rig", "gremlin=1.1"], "--rig"),
    (["--rig", "bulk_modulus=x"], "not a number"),
    (["--pressure-offset", "p_q_mpa=0.01"], "--pressure-offset"),
    (["--noise-tau", "-1"], "--noise-tau"),
    (["--substep", "1"], "--substep"),
])
def test_make_data_bench_options_are_checked(tmp_path, capsys, args, words):
    rc = main(["make-data", "--scenario", "valves-closed", "--duration", "0.2",
               "--out", str(tmp_path / "x.csv"), *args])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("hydrobiped: error:") and words in err
    assert not (tmp_path / "x.csv").exists()


def test_make_data_coloured_noise_and_offsets(tmp_path):
    out = tmp_path / "c.csv"
    assert main(["make-data", "--scenario", "valves-closed", "--duration", "2",
                 "--noise-mpa", "0.03", "--noise-tau", "0.01", "--out", str(out),
                 "--pressure-offset", "p_cap_mpa=0.05"]) == 0
    cols = _read(out)
    x = cols["p_cap_mpa"]          # chamber C holds 0 with valves closed: offset + noise
    assert abs(np.mean(x) - 0.05) < 0.01
    assert abs(np.std(x) / 0.03 - 1) < 0.2
    r1 = np.corrcoef(x[1:] - 0.05, x[:-1] - 0.05)[0, 1]
    assert abs(r1 - np.exp(-0.1)) < 0.05       # lag-1 correlation of a 10 ms Gauss-Markov


def test_result_does_not_depend_on_the_number_of_workers():
    from pathlib import Path

    from hydrobiped.ident.dataset import Dataset
    from hydrobiped.ident.diagnose import diagnose
    from hydrobiped.params import load_model
    from hydrobiped.ident.synth import make_dataset

    m = load_model()
    cols, side, _ = make_dataset(m, "valves-closed", {"motor_lag": {"tau_m": 0.02}}, 0.02,
                                 seed=4, duration=2.5, rig={"bulk_modulus": 0.95})
    ds = Dataset(Path("w.csv"), cols, side)
    a = diagnose(ds, m, effects=["motor_lag", "entrained_air"], workers=1)
    b = diagnose(ds, m, effects=["motor_lag", "entrained_air"], workers=2)
    assert a.cause == b.cause == "motor_lag"
    assert [c.effect for c in a.ranking] == [c.effect for c in b.ranking]
    assert [c.criterion for c in a.ranking] == [c.criterion for c in b.ranking]
    assert a.best.params == b.best.params and a.best.scales == b.best.scales


def test_implicit_forward_model_names_the_same_cause(tmp_path, capsys):
    """``--integrator implicit``: the fit's forward model is the implicit
    scheme while the data come from the explicit one at a 2x finer
    sub-step (with rig constants off and offsets); the cause and its
    parameter are the explicit fit's."""
    data = _make(tmp_path, "lag", ["--effect", "motor_lag=0.03"], duration="3")
    capsys.readouterr()
    out = {}
    for integ in ("explicit", "implicit"):
        assert main(["diagnose", str(data), "--json", "--quiet", "--effects",
                     "motor_lag,pump_leakage", "--integrator", integ]) == 0
        out[integ] = json.loads(capsys.readouterr().out)
    assert out["implicit"]["cause"] == out["explicit"]["cause"] == "motor_lag"
    tau = {k: v["parameters"]["tau_m"] for k, v in out.items()}
    assert abs(tau["implicit"] / 0.03 - 1.0) < 0.02, tau      # measured -0.18 %
    assert abs(tau["implicit"] / tau["explicit"] - 1.0) < 0.002, tau   # measured 2.5e-5
