"""Real runs recorded and read back (issue 5, end to end)."""

from __future__ import annotations

import json

import pytest

from hydrobiped.cli import main
from hydrobiped.control.experiments import CASES, Case, run_case
from hydrobiped.record.recording import record_run, summarize_log
from hydrobiped.record.review import summarize_recording


def test_bench_run_round_trip(tmp_path):
    log = run_case("walking", "proposed")
    path = tmp_path / "w.rrd"
    record_run(log, path)
    mem = summarize_log(log)
    rec = summarize_recording(path)
    assert rec["recording_status"] == "complete"
    a, b = mem["joints"]["hip"], rec["joints"]["hip"]
    assert b["max_err_deg"] == pytest.approx(a["max_err_deg"], abs=1e-6)
    assert b["rms_err_deg"] == pytest.approx(a["rms_err_deg"], abs=1e-6)
    assert b["mode_switches"] == a["mode_switches"] > 0
    assert a["max_err_deg"] == pytest.approx(log.summary["max_err_deg"], abs=1e-12)


def test_interrupted_bench_run_leaves_a_readable_recording(tmp_path):
    """Ctrl-C during a run: the run stops, what ran is recorded and marked."""
    base = CASES["sine-0.25"]

    def demand(t):
        if t >= 2.0:
            raise KeyboardInterrupt
        return base.demand(t)

    case = Case("sine-0.25", demand, base.period, base.periods, base.description)
    log = run_case(case, "proposed", interruptible=True)
    assert log.meta["interrupted"] and log.t[-1] == pytest.approx(1.999)
    path = tmp_path / "i.rrd"
    record_run(log, path)
    rec = summarize_recording(path)
    assert rec["recording_status"].startswith("interrupted at t = 1.999")
    assert rec["samples"] == log.t.size
    with pytest.raises(KeyboardInterrupt):
        run_case(case, "proposed")


def test_bench_cli_json_and_review_agree(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "walking", "--controller", "baseline", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["cases"]["walking"]
    assert main(["review", "bench-walking.rrd", "--json"]) == 0
    rev = json.loads(capsys.readouterr().out)
    assert rev["max_err_deg"] == pytest.approx(run["baseline_max_err_deg"], abs=1e-6)
    assert rev["rms_err_deg"] == pytest.approx(run["baseline_rms_err_deg"], abs=1e-6)


@pytest.mark.slow
def test_diagnose_record_round_trip(tmp_path, capsys):
    data = tmp_path / "d.csv"
    assert main(["make-data", "--scenario", "bench-open-loop", "--effect", "motor_lag=0.02",
                 "--duration", "4", "--out", str(data)]) == 0
    capsys.readouterr()
    rec = tmp_path / "diag.rrd"
    assert main(["diagnose", str(data), "--record", str(rec), "--quiet", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["cause"] == "motor_lag"
    s = summarize_recording(rec)
    assert set(s["joints"]) == {"measured", "nominal", "extended"}
    # the joint "error" of a replay is its residual against the measured angle
    assert s["joints"]["extended"]["rms_err_deg"] < 0.2 * s["joints"]["nominal"]["rms_err_deg"]
