"""hydrobiped sweep: study files, determinism across workers, resume, failures,
bad input, and the shipped studies behind bench robustness / tune-v0k."""

from __future__ import annotations

import os

import numpy as np
import pytest

from hydrobiped.control import experiments as ex
from hydrobiped.cli import main
from hydrobiped.params import load_model
from hydrobiped.study import load_study
from hydrobiped.study.engine import run_one, run_study
from hydrobiped.study.samples import draw_values, expand, prepare
from hydrobiped.study.store import RowStore

# 3 random samples x 2 controllers = 6 short runs (one scored sine period, 4 s each)
SIX = """
name = "six"
[run]
what = "bench"
case = "sine-0.5"
controller = ["baseline", "proposed"]
periods = 1
controller_knows = "nominal"
[fixed]
"sensors.pressure_noise_mpa" = 0.02
[random]
samples = 3
seed = 7
[random.draw]
"pfcv.mass_kg" = {uniform = [0.7, 1.3], relative = true}
"oil.bulk_modulus_mpa" = {uniform = [90.0, 130.0]}
[seeds]
per_sample = 1000
"""


def _study(tmp_path, text=SIX, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return load_study(p)


def _results(rows):
    return [(r["key"], r["status"], r["max_err_deg"], r["rms_err_deg"]) for r in rows]


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory):
    st = _study(tmp_path_factory.mktemp("serial"))
    run = run_study(st, None, workers=0)
    assert run.ran == 6 and all(r["status"] == "ok" for r in run.rows)
    return run.rows


def _ray_listen_addresses() -> set[str]:
    """Listening TCP addresses of the processes this test's ray.init started."""
    import psutil
    me = psutil.Process()
    pids = {p.pid: p.name() for p in me.children(recursive=True)}
    return {(c.laddr.ip, pids[c.pid]) for c in psutil.net_connections(kind="tcp")
            if c.status == psutil.CONN_LISTEN and c.pid in pids}


def test_two_local_workers_equal_serial_bit_for_bit(tmp_path, serial_rows):
    st = _study(tmp_path)
    seen = []

    def first_row(row):
        if not seen:
            seen.append(_ray_listen_addresses())
    run = run_study(st, tmp_path / "out", workers=2, on_row=first_row)
    assert run.ran == 6
    assert _results(run.rows) == _results(serial_rows)
    assert {r["node_id"] for r in run.rows} != {"local"}   # ran on Ray
    # the local Ray listens on the loopback interface only
    assert seen[0] and {ip for ip, _ in seen[0]} <= {"127.0.0.1", "::ffff:127.0.0.1"}, seen[0]


def test_resume_after_interruption_loses_and_repeats_nothing(tmp_path, serial_rows):
    st = _study(tmp_path)
    out = tmp_path / "out"
    n = [0]

    def ctrl_c_after_three(row):
        n[0] += 1
        if n[0] == 3:
            raise KeyboardInterrupt
    first = run_study(st, out, workers=0, on_row=ctrl_c_after_three)
    assert first.interrupted and first.ran == 3 and len(first.rows) == 3
    again = run_study(st, out, workers=0)
    assert (again.skipped, again.ran) == (3, 3)
    tab = RowStore(out).read()
    assert tab.num_rows == 6 and len(set(tab.column("key").to_pylist())) == 6
    assert _results(again.rows) == _results(serial_rows)
    assert run_study(st, out, workers=0).ran == 0


def test_rows_of_a_killed_run_are_kept(tmp_path, serial_rows):
    """Part files a killed process left behind (never merged) count as done."""
    st = prepare(_study(tmp_path))
    out = tmp_path / "out"
    store = RowStore(out)
    for s in expand(st)[:2]:
        store.append([run_one(st, s)])        # no merge: as if killed here
    run = run_study(st, out, workers=0)
    assert (run.skipped, run.ran) == (2, 4)
    assert _results(run.rows) == _results(serial_rows)
    assert not list((out / "rows").glob("*.parquet"))


def test_failing_sample_is_recorded_and_the_study_goes_on(tmp_path):
    text = SIX.replace('"oil.bulk_modulus_mpa" = {uniform = [90.0, 130.0]}',
                       '"pfcv.friction_n" = {normal = [0.5, 1.0]}').replace(
        "samples = 3", "samples = 4").replace('["baseline", "proposed"]', '"baseline"')
    st = _study(tmp_path, text)
    friction = [v[1] for v in draw_values(st)]
    assert any(f < 0 for f in friction) and any(f >= 0 for f in friction)
    run = run_study(st, tmp_path / "out", workers=0)
    assert len(run.rows) == 4
    for f, r in zip(friction, run.rows):
        if f < 0:
            assert r["status"] == "failed" and r["max_err_deg"] is None
            assert "out of range" in r["error"] and "[pfcv].friction_n" in r["error"]
        else:
            assert r["status"] == "ok" and np.isfinite(r["max_err_deg"])


@pytest.mark.parametrize("change, says", [
    (('"pfcv.mass_kg" = {uniform', '"pfcv.mass" = {uniform'), "unknown key"),
    (('[random]', '[grid]\n"feedback.kp_per_s" = []\n[random]'), "empty grid"),
    (("{uniform = [90.0, 130.0]}", "{gaussian = [90.0, 5.0]}"), "unknown key"),
    (("{uniform = [90.0, 130.0]}", "{uniform = [130.0, 90.0]}"), "low < high"),
    (("{uniform = [90.0, 130.0]}", "{normal = [100.0, -1.0]}"), "sd > 0"),
    (('what = "bench"', 'what = "bench"\ncolour = 1'), "unknown key"),
    (('case = "sine-0.5"', 'case = "sine-9"'), "unknown 'sine-9'"),
    (("[fixed]", '[grid]\n"feedback.kp_per_s" = [-5.0]\n[fixed]'), "out of range"),
])
def test_bad_study_file_is_one_line_and_exit_2(tmp_path, capsys, change, says):
    p = tmp_path / "bad.toml"
    p.write_text(SIX.replace(*change))
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hydrobiped: error: ") and says in err[0], err
    assert str(p) in err[0] and not out.exists()


def test_gait_and_controller_keys_convert_with_the_loaders_units(tmp_path):
    from hydrobiped.study.keys import apply, resolve
    st = prepare(load_study(ex_path("v0k")))
    t = resolve("feedback.force_gain_mm_per_s_per_kn", "x")
    p = apply(st.base_params, "controller", [(t, 500.0, False)], "x")
    assert p.feedback.force_gain == 500.0 * 1e-6
    t = resolve("pfcv.tank_passage_diameter_mm", "x")
    m = apply(st.base_model, "model", [(t, 3.0, False)], "x")
    assert m.pfcv.tank_passage_diameter == 3.0e-3
    assert resolve("gait.step_length", "x").kind == "gait"


def ex_path(name):
    from hydrobiped.study import studies_dir
    return studies_dir() / f"{name}.toml"


def test_shipped_studies_load():
    sizes = {n: len(expand(load_study(ex_path(n)))) for n in
             ("robustness", "v0k", "walk_seeds", "pfcv_design", "tune_baseline")}
    assert sizes == {"robustness": 180, "v0k": 12, "walk_seeds": 90, "pfcv_design": 96,
                     "tune_baseline": 3}


def test_bench_robustness_numbers_equal_the_serial_loop():
    """experiments.robustness (the study machinery) against the loop it replaced."""
    from hydrobiped.study import builtin
    got = builtin.robustness(samples=2, seed=1, cases=("walking",))
    model = load_model()
    rng = np.random.default_rng(1)
    draws = [ex.mismatch_sample(model, rng) for _ in range(2)]
    for k in ex.CONTROLLER_NAMES:
        mx, rms = [], []
        for i, (plant, sens) in enumerate(draws):
            r = ex.run_case("walking", k, model=plant, ctrl_model=model, sensor_model=sens,
                            seed=1000 + i)
            mx.append(r.summary["max_err_deg"])
            rms.append(r.summary["rms_err_deg"])
        e = got["cases"]["walking"]
        assert e[f"{k}_max_err_deg_median"] == float(np.median(mx))
        assert e[f"{k}_max_err_deg_worst"] == max(mx)
        assert e[f"{k}_rms_err_deg_worst"] == max(rms)
    assert (got["spread"], got["pressure_noise_mpa"]) == (0.3, 0.02)


def test_tune_v0k_numbers_equal_the_serial_loop():
    from hydrobiped.control.controllers import load_controller_params
    from hydrobiped.study import builtin
    got = builtin.tune_v0k(values=[56.8, 160.9])
    for c, v in zip(got["curve"], (56.8, 160.9)):
        p = load_controller_params().replace(**{"pressure_mode.v0_over_k": v * 1e-15})
        r = ex.run_case("sine-0.25", "proposed", params=p)
        assert (c["max_err_deg"], c["rms_err_deg"]) == (r.summary["max_err_deg"],
                                                        r.summary["rms_err_deg"])
    default = load_study(ex_path("v0k")).grid[0].values
    ref = np.round(np.linspace(*ex.V0K_RANGE, 12), 1)
    assert default == tuple(float(v) for v in ref)


def test_summary_and_plots(tmp_path):
    """A 2-parameter grid: a heat map and one plot per parameter (synthetic rows)."""
    from hydrobiped.study.report import format_table, plot_study, summarise
    st = _study(tmp_path, """
[run]
what = "bench"
case = "walking"
controller = "proposed"
[grid]
"pfcv.mass_kg" = [10.0, 20.0]
"pfcv.friction_n" = [0.5, 1.0, 2.0]
""")
    rows = [{"status": "ok", "case": "walking", "controller": "proposed", "pfcv.mass_kg": m,
             "pfcv.friction_n": f, "max_err_deg": m * f, "rms_err_deg": f}
            for m in (10.0, 20.0) for f in (0.5, 1.0, 2.0)]
    groups = summarise(st, rows)
    assert len(groups) == 6 and groups[-1]["max_err_deg_max"] == 40.0
    assert "max_err_deg_median" in format_table(st, groups)
    files = plot_study(st, rows, tmp_path)
    assert len(files) == 3 and all(os.path.getsize(f) > 1000 for f in files)
    assert any("heatmap" in f for f in files)


@pytest.mark.slow
def test_walk_sample_with_a_gait_key(tmp_path):
    st = _study(tmp_path, """
[run]
what = "walk"
controller = "proposed"
steps = 1
metrics = ["max_err_deg", "fell", "steps_completed"]
[grid]
"gait.step_length" = [0.15]
""")
    run = run_study(st, None, workers=0)
    r = run.rows[0]
    assert r["status"] == "ok", r["error"]
    assert r["gait.step_length"] == 0.15 and r["fell"] is False and r["steps_completed"] == 1


@pytest.mark.slow
def test_tune_search_reports_shipped_or_better(tmp_path):
    st = _study(tmp_path, """
name = "tune_small"
[run]
what = "bench"
case = "sine-0.5"
controller = "baseline"
periods = 1
[tune]
trials = 3
seed = 0
[tune.space]
"feedback.kp_per_s" = {loguniform = [5.0, 40.0]}
""")
    from hydrobiped.study.tune import run_tune
    res = run_tune(st, tmp_path / "out", workers=2)
    c = res["controllers"][0]
    assert c["trials"] == 3 and c["shipped"] == {"feedback.kp_per_s": 22.3}
    assert c["best_criterion"] <= c["shipped_criterion"]
    tab = RowStore(tmp_path / "out").read()
    assert tab.num_rows == 3 and 22.3 in tab.column("feedback.kp_per_s").to_pylist()


def test_readme_example_study_parses(tmp_path):
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "studies.md").read_text()
    block = text.split("**Study file.**", 1)[1].split("```toml", 1)[1].split("```", 1)[0]
    st = _study(tmp_path, block, "example.toml")
    assert len(expand(st)) == 20 * 3 * 12 * 3 * 2 * 2   # draws x grid x seeds x cases x ctrls


def test_tune_damping_constraint_rejects_a_ringing_candidate():
    """The baseline search's constraint (min_damping): the shipped gains pass
    (least step damping 0.54, with a 10 ms motor lag), kp = 40 1/s rings."""
    from hydrobiped.study.spec import load_study
    from hydrobiped.study.tune import candidate_damping, trial_study
    import pathlib
    from hydrobiped.study import studies_dir
    st = load_study(studies_dir() / "tune_baseline.toml")
    assert st.tune.min_damping == 0.35
    shipped = trial_study(st, "baseline", {})
    assert candidate_damping(shipped, "baseline") >= 0.35
    hot = trial_study(st, "baseline", {"feedback.kp_per_s": 40.0})
    assert candidate_damping(hot, "baseline") < 0.35
