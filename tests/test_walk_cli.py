"""hydrobiped walk: JSON keys, recording round trip, Ctrl-C (issues 4 and 5)."""

from __future__ import annotations

import json

import pytest

from hydrobiped.robot import walk as wk
from hydrobiped.cli import main
from hydrobiped.cli.walk import build_runlog, walk_summary
from hydrobiped.robot.hydraulic_hip import HydraulicHips
from hydrobiped.record.recording import record_run, summarize_log
from hydrobiped.record.review import summarize_recording

KEYS = ("fell", "steps_completed", "distance_m", "sim_time_s", "wall_time_s",
        "realtime_factor", "hip_pitch_max_err_deg", "hip_pitch_rms_err_deg",
        "knee_stance_max_flexion_deg", "controller")


def test_walk_json_and_review_agree(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["walk", "--steps", "2", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in KEYS:
        assert k in out
    assert out["controller"] == "proposed" and not out["fell"]
    assert set(out["hip_pitch_max_err_deg"]) == {"left", "right"}
    assert (tmp_path / "walk.rrd").exists()          # recorded by default
    assert main(["review", "walk.rrd", "--json"]) == 0
    rev = json.loads(capsys.readouterr().out)
    for side in ("left", "right"):
        assert rev["hip_pitch_max_err_deg"][side] == pytest.approx(
            out["hip_pitch_max_err_deg"][side], abs=1e-6)
        assert rev["hip_pitch_rms_err_deg"][side] == pytest.approx(
            out["hip_pitch_rms_err_deg"][side], abs=1e-6)
    assert rev["fell"] == out["fell"] and rev["steps_completed"] == out["steps_completed"]
    assert rev["joints"]["left_hip_pitch"]["mode_switches"] > 0


class _InterruptingHips(HydraulicHips):
    def torque(self, side, t, *a, **k):
        if t >= 1.5:
            raise KeyboardInterrupt
        return super().torque(side, t, *a, **k)


def test_interrupted_walk_is_recorded(tmp_path):
    hips = _InterruptingHips("proposed")
    res = wk.run_walk(steps=2, hip_actuator=hips)
    assert res.interrupted and res.time[-1] == pytest.approx(1.5, abs=2e-3)
    s = walk_summary(res, "proposed", "hydraulic")
    log = build_runlog(res, hips, s, {"interrupted": True}, res.score_start_s)
    path = tmp_path / "i.rrd"
    record_run(log, path)
    rec = summarize_recording(path)
    assert rec["recording_status"].startswith("interrupted")
    mem = summarize_log(log)
    assert rec["hip_pitch_max_err_deg"]["left"] == pytest.approx(
        mem["hip_pitch_max_err_deg"]["left"], abs=1e-6)


@pytest.mark.parametrize("argv,msg", [
    (["--steps", "0"], "--steps must be between"),
    (["--step-length", "2"], "--step-length must be within"),
    (["--record", "/nonexistent/dir/w.rrd"], "does not exist"),
    (["--model", "/nonexistent.toml"], "cannot read model file"),
])
def test_walk_bad_options(tmp_path, capsys, argv, msg):
    assert main(["walk", "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err
