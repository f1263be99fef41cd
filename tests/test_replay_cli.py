"""replay / bench valves-closed commands and SPEC 3 data validation."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from hydrobiped.hydraulics.openloop import simulate, static_state
from hydrobiped.cli import main
from hydrobiped.ident.dataset import read_dataset, write_dataset
from hydrobiped.params import Model


def _dataset(tmp_path, name="d.csv", joint0_deg=0.0, n=1500, **extra):
    m = Model()
    t = np.arange(n) * 1e-3
    u = np.ones((n, 3))
    u[:, 0] = 500 * np.sin(2 * math.pi * 0.8 * t) * np.minimum(1, t / 0.2)
    u[:, 1:] = 0.7
    tr = simulate(m, t, u, static_state(m, math.radians(joint0_deg)))
    cols = {"time_s": t, "pump_speed_cmd_rpm": u[:, 0], "p_a_mpa": tr.p_a / 1e6,
            "p_b_mpa": tr.p_b / 1e6, "valve_1a_cmd": u[:, 1], "valve_1b_cmd": u[:, 2],
            "p_cap_mpa": tr.p_c / 1e6, "p_rod_mpa": tr.p_r / 1e6,
            "joint_deg": np.degrees(tr.theta), "extra_col": np.zeros(n)}
    cols.update(extra)
    p = tmp_path / name
    write_dataset(p, cols, {"rig": "reference-bench", "joint0_deg": joint0_deg,
                            "unknown_key": 1})
    return p, tr


@pytest.mark.parametrize("joint0", [0.0, 15.0, -15.0])
def test_replay_reproduces_the_model(tmp_path, joint0):
    p, tr = _dataset(tmp_path, joint0_deg=joint0)
    out = tmp_path / "sim.csv"
    assert main(["replay", str(p), "--out", str(out)]) == 0
    sim = read_dataset(out)
    ds = read_dataset(p)
    for c in ("time_s", "pump_speed_cmd_rpm", "p_a_mpa", "p_b_mpa", "valve_1a_cmd",
              "valve_1b_cmd", "p_cap_mpa", "p_rod_mpa", "joint_deg"):
        assert c in sim.columns
    # the data came from the same model and the same SPEC 3 initial state
    assert np.max(np.abs(sim.columns["p_a_mpa"] - ds.columns["p_a_mpa"])) < 1e-6
    assert np.max(np.abs(sim.columns["joint_deg"] - ds.columns["joint_deg"])) < 1e-6
    assert np.ptp(ds.columns["joint_deg"]) > 5.0


def _bad(tmp_path, capsys, mutate, msg):
    p, _ = _dataset(tmp_path)
    mutate(p)
    out = tmp_path / "sim.csv"
    rc = main(["replay", str(p), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert msg in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()
    assert not list(tmp_path.glob(".sim.csv*"))


def _edit_csv(col, fn):
    def mutate(p):
        lines = p.read_text().splitlines()
        head = lines[0].split(",")
        j = head.index(col)
        rows = [ln.split(",") for ln in lines[1:]]
        fn(head, rows, j)
        p.write_text("\n".join([",".join(head)] + [",".join(r) for r in rows]) + "\n")
    return mutate


def test_missing_column(tmp_path, capsys):
    def drop(head, rows, j):
        head.pop(j)
        for r in rows:
            r.pop(j)
    _bad(tmp_path, capsys, _edit_csv("p_b_mpa", drop), "missing required column 'p_b_mpa'")


def test_time_not_increasing(tmp_path, capsys):
    def f(head, rows, j):
        rows[10][j] = rows[9][j]
    _bad(tmp_path, capsys, _edit_csv("time_s", f), "line 12: time_s not strictly increasing")


def test_nan(tmp_path, capsys):
    def f(head, rows, j):
        rows[5][j] = "nan"
    _bad(tmp_path, capsys, _edit_csv("p_a_mpa", f), "line 7, column 'p_a_mpa'")


@pytest.mark.parametrize("scale,unit", [(10.0, "bar"), (1e6, "Pa")])
def test_pressure_units(tmp_path, capsys, scale, unit):
    def f(head, rows, j):
        for r in rows:
            r[j] = repr(float(r[j]) * scale + 20.0 * scale)
    _bad(tmp_path, capsys, _edit_csv("p_rod_mpa", f), f"looks like {unit}")


def test_unknown_rig(tmp_path, capsys):
    def f(p):
        side = p.with_suffix(".json")
        d = json.loads(side.read_text())
        d["rig"] = "other-bench"
        side.write_text(json.dumps(d))
    _bad(tmp_path, capsys, f, "unknown rig 'other-bench'")


def test_bad_model_option(tmp_path, capsys):
    p, _ = _dataset(tmp_path)
    bad = tmp_path / "m.toml"
    bad.write_text("[oil]\nbulk_modulus_mpa = 0\n")
    rc = main(["replay", str(p), "--model", str(bad), "--out", str(tmp_path / "o.csv")])
    assert rc == 2 and "bulk_modulus_mpa" in capsys.readouterr().err


def test_bench_valves_closed_cli(tmp_path):
    r = subprocess.run([sys.executable, "-m", "hydrobiped.cli", "bench", "valves-closed",
                        "--duration", "6", "--json"], capture_output=True, text=True,
                       timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["p_a_max_mpa"] > 21.0 and d["p_b_max_mpa"] > 21.0
    seats = [s["seat"] for s in d["switches"]]
    assert len(seats) >= 3 and all(a != b for a, b in zip(seats, seats[1:]))
    # every bench run is recorded by default, and the recording reads back
    rec = tmp_path / "bench-valves-closed.rrd"
    assert rec.exists()
    from hydrobiped.record.review import summarize_recording
    s = summarize_recording(rec)
    assert s["joints"]["hip"]["peak_pressure_mpa"]["p_a"] == pytest.approx(d["p_a_max_mpa"],
                                                                          rel=1e-9)
