"""Rerun recording of runs and `hydrobiped review` (issue 5)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from hydrobiped import cli
from hydrobiped.record import recording as R
from hydrobiped.record import review as RV
from hydrobiped.runlog import JointLog, RunLog

MJCF = """
<mujoco model="two-body">
  <asset>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="3 3 0.1" rgba="0.8 0.8 0.8 1"/>
    <body name="torso" pos="0 0 1">
      <freejoint name="root"/>
      <geom name="trunk" type="box" size="0.1 0.15 0.2" rgba="0.2 0.4 0.8 1"/>
      <geom name="head" type="sphere" size="0.08" pos="0 0 0.3"/>
      <geom name="marker" type="mesh" mesh="tet" pos="0.1 0 0"/>
      <body name="leg" pos="0 0 -0.2">
        <joint name="hip" type="hinge" axis="0 1 0"/>
        <geom name="thigh" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04"/>
        <geom name="shin" type="cylinder" size="0.03 0.1" pos="0 0 -0.5"/>
        <geom name="foot" type="ellipsoid" size="0.1 0.05 0.02" pos="0 0 -0.62"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _joint(t, phase=0.0, seed=0):
    rng = np.random.default_rng(seed)
    n = t.size
    j = JointLog.empty(n)
    j.theta_demand = 0.3 * np.sin(2 * np.pi * 0.7 * t + phase)
    j.theta = j.theta_demand - 0.01 * np.sin(5 * t) - 1e-4 * rng.standard_normal(n)
    j.p_a = 2e6 + 1e6 * np.sin(3 * t)
    j.p_b = 1.5e6 + 0.5e6 * np.cos(3 * t)
    j.p_cap = 3e6 + 2e6 * np.sin(t) ** 2
    j.p_rod = 1e6 + 1e5 * rng.standard_normal(n)
    j.poppet_y = 1e-3 * np.tanh(np.sin(4 * t))
    j.poppet_y_pred = j.poppet_y + 1e-5
    j.poppet_y_pred[:10] = np.nan
    j.mode = (np.sin(2.3 * t + phase) > 0.4).astype(np.int8)
    j.pump_speed_cmd = 1500 * np.sin(2 * t)
    j.pump_speed = j.pump_speed_cmd * 0.98
    j.valve_1a = (j.mode == 0).astype(float)
    j.valve_1b = 0.5 + 0 * t
    j.x = 0.05 + 0.02 * np.sin(t)
    j.force = 1000 * np.cos(t)
    return j


def bench_log(duration=3.0, dt=1e-3):
    t = np.cumsum(np.full(int(duration / dt) + 1, dt)) - dt   # accumulated, not exact
    return RunLog(kind="bench", t=t, joints={"joint": _joint(t)}, window=(0.5, 2.5),
                  meta={"command_line": "hydrobiped bench sine --record x.rrd",
                        "controller": "hybrid", "seed": 7, "version": "0.1.0",
                        "model_text": "name = 'x'\n[linkage]\ncrank_length_mm = 60.0\n"},
                  summary={"max_err_deg": 1.0})


def walk_log(tmp_path, duration=2.0, dt=1e-3, with_t3d=True):
    mjcf = tmp_path / "two_body.xml"
    mjcf.write_text(MJCF)
    t = np.arange(int(duration / dt) + 1) * dt
    joints = {"left": _joint(t, 0.0, 1), "right": _joint(t, np.pi, 2)}
    t3d = t[::10] if with_t3d else t
    nf = t3d.size
    qpos = np.zeros((nf, 8))
    qpos[:, 0] = 0.3 * t3d
    qpos[:, 2] = 1.0
    qpos[:, 3] = 1.0
    qpos[:, 7] = 0.5 * np.sin(3 * t3d)
    contacts = [(np.array([[0.3 * tt, 0.0, 0.0]]), np.array([[0.0, 0.0, 300.0]]))
                if k % 3 else (np.zeros((0, 3)), np.zeros((0, 3))) for k, tt in enumerate(t3d)]
    support = [np.array([[0, 0, 0], [0.2, 0, 0], [0.2, 0.1, 0], [0, 0.1, 0]]) + [0.3 * tt, 0, 0]
               for tt in t3d]
    robot = {"mjcf": str(mjcf), "qpos": qpos, "contacts": contacts,
             "zmp": np.c_[0.3 * t3d, 0.01 * np.sin(t3d)], "support_polygon": support}
    if with_t3d:
        robot["t3d"] = t3d
    return RunLog(kind="walk", t=t, joints=joints, window=(0.5, duration),
                  meta={"command_line": "hydrobiped walk --steps 2", "seed": 1},
                  summary={"fell": False, "steps_completed": 2}, robot=robot)


def _assert_same(a, b):
    assert a.keys() == b.keys() - {"recording_status"}
    for name in a["joints"]:
        ja, jb = a["joints"][name], b["joints"][name]
        assert abs(ja[R.K_MAX_ERR] - jb[R.K_MAX_ERR]) < 1e-6
        assert abs(ja[R.K_RMS_ERR] - jb[R.K_RMS_ERR]) < 1e-6
        assert ja[R.K_SWITCHES] == jb[R.K_SWITCHES]
        assert abs(ja[R.K_PRESSURE_TIME] - jb[R.K_PRESSURE_TIME]) < 1e-9
        for k in R.K_PEAK_FIELDS:
            assert abs(ja[R.K_PEAK][k] - jb[R.K_PEAK][k]) < 1e-9
    assert a["samples"] == b["samples"]
    assert a["window_s"] == b["window_s"]


def test_bench_roundtrip(tmp_path):
    log = bench_log()
    out = R.record_run(log, tmp_path / "bench.rrd")
    assert out["bytes"] > 0 and (tmp_path / "bench.rrd").is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["bench.rrd"]     # no temp left
    a = R.summarize_log(log)
    b = RV.summarize_recording(out["path"])
    _assert_same(a, b)
    assert a["joints"]["joint"][R.K_SWITCHES] >= 3
    assert b[R.K_MAX_ERR] == pytest.approx(a[R.K_MAX_ERR], abs=1e-6)    # bench: flat keys
    assert b["recording_status"] == "complete"
    back = RV.read_recording(out["path"])
    assert back.kind == "bench" and back.meta["seed"] == 7
    assert back.meta["command_line"] == log.meta["command_line"]
    assert back.summary == log.summary
    j0, j1 = log.joints["joint"], back.joints["joint"]
    np.testing.assert_array_equal(back.t, log.t)
    np.testing.assert_array_equal(j1.mode, j0.mode)
    np.testing.assert_allclose(j1.p_cap, j0.p_cap, rtol=1e-14)
    np.testing.assert_allclose(j1.poppet_y_pred, j0.poppet_y_pred, rtol=1e-12)  # NaNs kept
    # bench 3D: the four-bar and cylinder as line strips at 50 Hz
    from rerun.chunk import RrdReader
    rows = {}
    for ch in RrdReader(out["path"]).stream():
        if not ch.is_static:
            rows[ch.entity_path.lstrip("/")] = rows.get(ch.entity_path.lstrip("/"), 0) + ch.num_rows
    for e in (R.E_BENCH_LINKAGE, R.E_BENCH_CYLINDER, R.E_BENCH_PIVOTS):
        assert rows[e] == 151, e
    for sig in R.SIGNALS:
        assert rows[R.joint_entity("joint", sig.path)] == log.t.size


@pytest.mark.parametrize("with_t3d", [True, False])
def test_walk_roundtrip_and_3d(tmp_path, with_t3d):
    log = walk_log(tmp_path, with_t3d=with_t3d)
    out = R.record_run(log, tmp_path / "walk.rrd", pose_rate_hz=50)
    a = R.summarize_log(log)
    b = RV.summarize_recording(out["path"])
    _assert_same(a, b)
    assert b[R.K_FELL] is False and b[R.K_STEPS] == 2
    assert set(b[R.K_WALK_MAX]) == {"left", "right"}
    for s in ("left", "right"):
        assert abs(a[R.K_WALK_RMS][s] - b[R.K_WALK_RMS][s]) < 1e-6
    # 3D content: every geom under its body, body transforms at ~50 Hz
    from rerun.chunk import RrdReader
    ents, rows = set(), {}
    for ch in RrdReader(out["path"]).stream():
        ents.add(ch.entity_path.lstrip("/"))
        if not ch.is_static:
            rows[ch.entity_path.lstrip("/")] = rows.get(ch.entity_path.lstrip("/"), 0) + ch.num_rows
    for g in ("world/floor", "torso/trunk", "torso/head", "torso/marker", "leg/thigh",
              "leg/shin", "leg/foot"):
        assert f"{R.E_BODIES}/{g}" in ents, g
    assert rows[f"{R.E_BODIES}/leg"] == 101          # 2 s at 50 Hz + last frame
    for e in (R.E_CONTACTS, R.E_CONTACT_FORCES, R.E_ZMP, R.E_SUPPORT):
        assert rows[e] == 101


def test_blueprint_in_file(tmp_path):
    from rerun.chunk import RrdReader
    out = R.record_run(bench_log(duration=0.2), tmp_path / "b.rrd")
    assert len(RrdReader(out["path"]).blueprints()) == 1


def _make_bad(tmp_path):
    good = R.record_run(bench_log(duration=1.0), tmp_path / "good.rrd")["path"]
    data = open(good, "rb").read()
    bad = {"half.rrd": data[: len(data) // 2], "text.rrd": b"hello, not a recording\n",
           "corrupt.rrd": data[:300] + bytes(4000) + data[4300:], "empty.rrd": b""}
    for name, content in bad.items():
        (tmp_path / name).write_bytes(content)
    return list(bad)


def test_bad_files_clear_error(tmp_path, capsys):
    for name in _make_bad(tmp_path) + ["missing.rrd"]:
        with pytest.raises(RV.RecordingError):
            RV.summarize_recording(tmp_path / name)
        assert cli.main(["review", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("hydrobiped: error: ") and err.count("\n") == 1, err
        assert "Traceback" not in err


def test_review_cli_subprocess(tmp_path):
    log = bench_log(duration=1.0)
    path = R.record_run(log, tmp_path / "b.rrd")["path"]
    (tmp_path / "bad.rrd").write_text("not a recording\n")
    exe = [sys.executable, "-m", "hydrobiped.cli", "review"]
    r = subprocess.run(exe + [path, "--json"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got[R.K_SWITCHES] == R.summarize_log(log)[R.K_SWITCHES]
    r = subprocess.run(exe + [path], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "switches" in r.stdout
    r = subprocess.run(exe + [str(tmp_path / "bad.rrd")], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def _feed(rec, log, k_stop=None):
    q = log.robot["qpos"] if log.robot else None
    t3d = log.robot.get("t3d") if log.robot else None
    for k, tt in enumerate(log.t):
        if k_stop is not None and k == k_stop:
            raise KeyboardInterrupt
        joints = {n: {f: float(getattr(j, f)[k]) for f in R.JOINT_FIELDS}
                  for n, j in log.joints.items()}
        qpos = None
        if q is not None:
            qpos = q[min(np.searchsorted(t3d, tt, side="right") - 1, len(q) - 1)]
        rec.add(tt, joints, qpos=qpos)


def test_recorder_matches_record_run(tmp_path):
    log = walk_log(tmp_path, duration=1.2)
    path = tmp_path / "stream.rrd"
    with R.Recorder(path, kind="walk", meta=log.meta, window=log.window,
                    mjcf=log.robot["mjcf"]) as rec:
        _feed(rec, log)
        rec.set_summary(log.summary)
    assert not (tmp_path / "stream.rrd.partial").exists()
    _assert_same(R.summarize_log(log), RV.summarize_recording(path))


def test_interrupt_leaves_readable_recording(tmp_path):
    log = bench_log(duration=2.0)
    path = tmp_path / "int.rrd"
    k_stop = 1500
    with pytest.raises(KeyboardInterrupt):
        with R.Recorder(path, kind="bench", meta=log.meta, window=log.window) as rec:
            _feed(rec, log, k_stop=k_stop)
    assert path.is_file() and not (tmp_path / "int.rrd.partial").exists()
    back = RV.read_recording(path)
    assert back.meta["recording_status"].startswith("interrupted at t = 1.499")
    assert back.t.size == k_stop
    np.testing.assert_array_equal(back.t, log.t[:k_stop])
    part = RunLog(kind="bench", t=log.t[:k_stop], window=log.window,
                  joints={"joint": JointLog(**{f: getattr(log.joints["joint"], f)[:k_stop]
                                               for f in R.JOINT_FIELDS})})
    _assert_same(R.summarize_log(part), RV.summarize_recording(path))
    # cli review works on it and says so
    assert cli.main(["review", str(path)]) == 0


def test_partial_never_closed_is_reported(tmp_path):
    """A writer killed before close leaves NAME.partial; review says incomplete."""
    log = bench_log(duration=1.0)
    rec = R.Recorder(tmp_path / "k.rrd", kind="bench", meta=log.meta, window=log.window)
    _feed(rec, log)
    rec.flush(sync=True)
    with pytest.raises(RV.RecordingError, match="incomplete"):
        RV.read_recording(tmp_path / "k.rrd.partial")
    rec.close()


def test_output_dir_missing(tmp_path):
    with pytest.raises(R.UserError):
        R.record_run(bench_log(duration=0.1), tmp_path / "nope" / "x.rrd")


def test_partial_flag_reads_unclosed(tmp_path, capsys):
    log = bench_log(duration=1.0)
    rec = R.Recorder(tmp_path / "k.rrd", kind="bench", meta=log.meta, window=log.window,
                     flush_every_s=0.2)
    _feed(rec, log)
    rec.flush(sync=True)
    s = RV.summarize_recording(tmp_path / "k.rrd.partial", allow_incomplete=True)
    assert s["recording_status"].startswith("incomplete") and s["samples"] == log.t.size
    assert cli.main(["review", str(tmp_path / "k.rrd.partial"), "--partial"]) == 0
    rec.close()


def test_interrupt_inside_flush(tmp_path):
    """Ctrl-C arriving while a block is half sent: review keeps the samples
    every signal has."""
    log = bench_log(duration=2.0)
    path = tmp_path / "mid.rrd"
    with pytest.raises(KeyboardInterrupt):
        with R.Recorder(path, kind="bench", meta=log.meta, window=log.window,
                        flush_every_s=0.5, joint_names=["joint"]) as rec:
            real = rec._w.rec.send_columns
            calls = {"n": 0}

            def flaky(*a, **k):
                calls["n"] += 1
                if calls["n"] == 3 * (1 + len(R.SIGNALS)) + 5:   # 4th block, mid-way
                    raise KeyboardInterrupt
                return real(*a, **k)
            rec._w.rec.send_columns = flaky
            _feed(rec, log)
    back = RV.read_recording(path)
    assert back.meta["recording_status"].startswith("interrupted")
    n = back.t.size
    assert 500 < n < 2000
    np.testing.assert_array_equal(back.t, log.t[:n])
