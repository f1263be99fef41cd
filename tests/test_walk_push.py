"""walk --push: one-line errors, JSON, the push arrow in the recording (issue 15)."""
import json

import numpy as np
import pytest

from hydrobiped.cli import main
from hydrobiped.record.push import E_PUSH, PUSH_SCALE, push_columns


@pytest.mark.parametrize("argv,msg", [
    (["--push", "3:40:0"], "expected T:FX:FY:DUR"),
    (["--push", "3:x:0:0.1"], "FX = 'x' is not a number"),
    (["--push", "3:40:0:-1"], "DUR must be within"),
    (["--push", "3:40:0:0.1", "--push=-2:1:1:1"], "T must be >= 0"),
    (["--steps", "2", "--push", "30:40:0:0.1"], "the walk ends at 4.62 s"),
])
def test_walk_push_bad_values(tmp_path, capsys, argv, msg):
    out = tmp_path / "w.rrd"
    assert main(["walk", "--quiet", "--record", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_push_columns_end_at_the_pelvis():
    t = np.array([1.0, 1.001, 1.002, 2.0, 2.001])
    o = np.arange(15.0).reshape(5, 3)
    f = np.tile([40.0, 0.0, 0.0], (5, 1))
    ts, org, vec, ln = push_columns({"t": t, "origin": o, "force": f})
    assert ln == [1, 1, 1, 0, 1, 1, 0]                # cleared after each push
    assert np.allclose(ts, [1.0, 1.001, 1.002, 1.003, 2.0, 2.001, 2.002])
    assert np.allclose(org + vec, o) and np.allclose(vec[:, 0], 40.0 * PUSH_SCALE)


def test_walk_with_pushes_json_and_recording(tmp_path, capsys):
    rrd = tmp_path / "p.rrd"
    argv = ["walk", "--hips", "servo", "--steps", "2", "--json", "--quiet", "--record", str(rrd),
            "--push", "2.5:40:0:0.1", "--push", "3.2:0:-30:0.1"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pushes"] == [{"t_s": 2.5, "fx_n": 40.0, "fy_n": 0.0, "dur_s": 0.1},
                             {"t_s": 3.2, "fx_n": 0.0, "fy_n": -30.0, "dur_s": 0.1}]
    assert not out["fell"] and out["fall_cause"] is None and out["steps_completed"] == 2
    assert out["footstep_error_max_m"] < 0.05
    from rerun.chunk import RrdReader
    rows = 0
    for ch in RrdReader(str(rrd)).stream():
        if ch.entity_path.lstrip("/") == E_PUSH and not ch.is_static:
            rows += ch.num_rows
    assert rows == 2 * (100 + 1)                      # 1 kHz arrows + a clear per push
    # the push changes the walk (it is applied), the same run is repeatable
    assert main(argv[:-4] + ["--no-record"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["distance_m"] != out["distance_m"] and plain["pushes"] == []
    assert main(argv + ["--no-record"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["distance_m"] == out["distance_m"]


@pytest.mark.slow
@pytest.mark.parametrize("push", ["3.5:40:0:0.1", "4.02:40:0:0.1", "3.5:0:30:0.1"],
                         ids=["40N-x-single-support", "40N-x-double-support", "30N-y"])
def test_proposed_walk_survives_issue_15_pushes(push):
    """Issue 15, item 2, on an 8-step walk (push during step 3): measured no
    fall and 8 / 8 touchdowns for each (scripts/robustness_pushes.py)."""
    from hydrobiped.robot import walk as wk
    from hydrobiped.robot.disturbance import parse_push
    from hydrobiped.robot.hydraulic_hip import HydraulicHips, load_robot_controller_params
    hips = HydraulicHips("proposed", controller_params=load_robot_controller_params(None),
                         n_steps=8 * 960 + 4000)
    r = wk.run_walk(steps=8, hip_actuator=hips, pushes=[parse_push(push)])
    assert not r.fell, f"fell at {r.fall_time_s} s: {r.fall_cause}"
    assert sum(t["t_touch_s"] is not None for t in r.touchdowns) == 8
