"""The recording written by a helper process (record/background.py, issue 16)
is the recording written in-process: same entities, rows and values, same
read-back; its errors reach the caller; it leaves no process or file behind."""
import os
import signal

import numpy as np
import pytest

from hydrobiped.errors import UserError
from hydrobiped.record import recording as R
from hydrobiped.record import review as RV
from hydrobiped.record.background import BackgroundRecorder

from test_recording import bench_log, walk_log


def _rows(path):
    """{(entity, static): [row, ...]} of a file, every row a tuple of its
    (column, value) pairs, row ids and log times left out: rerun's batcher
    may merge chunks differently from run to run, rows stay."""
    from rerun.chunk import RrdReader
    out = {}
    for ch in RrdReader(path).stream():
        rb = ch.to_record_batch()
        names = [n for n in rb.schema.names
                 if "RowId" not in n and "row_id" not in n and "log_time" not in n
                 and "log_tick" not in n]
        cols = [rb.column(n).to_pylist() for n in names]
        rows = out.setdefault((ch.entity_path.lstrip("/"), bool(ch.is_static)), [])
        rows.extend(repr(tuple(zip(names, r))) for r in zip(*cols))   # repr: NaN == NaN
    return out


@pytest.mark.parametrize("prepared", [False, True])
@pytest.mark.parametrize("kind", ["bench", "walk"])
def test_background_file_equals_in_process_file(tmp_path, kind, prepared):
    log = bench_log(duration=0.5) if kind == "bench" else walk_log(tmp_path, duration=0.5)
    mjcf = None if kind == "bench" else log.robot["mjcf"]
    a = R.record_run(log, tmp_path / "in_process.rrd")
    prep = {"path": tmp_path / "helper.rrd", "kind": kind, "joint_names": list(log.joints)}
    with BackgroundRecorder(mjcf=mjcf, prepare=prep if prepared else None) as bg:
        b = bg.write(log, tmp_path / "helper.rrd")
    assert b["path"] == str(tmp_path / "helper.rrd") and b["bytes"] > 0
    assert b["prepared"] is prepared
    ca, cb = _rows(a["path"]), _rows(b["path"])
    assert ca.keys() == cb.keys()
    for key in ca:
        assert ca[key] == cb[key], key
    log.joints[next(iter(log.joints))].p_cap[7] += 1.0          # the comparison sees values
    c = R.record_run(log, tmp_path / "changed.rrd")
    cc = _rows(c["path"])
    assert [k for k in ca if ca[k] != cc[k]] == [("joints/" + next(iter(log.joints))
                                                  + "/pressure", False)]
    ra, rb = RV.read_recording(a["path"]), RV.read_recording(b["path"])
    np.testing.assert_array_equal(ra.t, rb.t)
    for name, j in ra.joints.items():
        for f in j.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(j, f), getattr(rb.joints[name], f))
    assert ra.meta == rb.meta and ra.summary == rb.summary
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".rrd") == \
        ["changed.rrd", "helper.rrd", "in_process.rrd"]                  # no temporary file left


def test_a_job_the_helper_did_not_prepare_is_written_anew(tmp_path):
    """Prepared for other joints or another path: the prepared temporary
    file is removed and the recording written as record_run writes it."""
    log = walk_log(tmp_path, duration=0.2)
    a = R.record_run(log, tmp_path / "in_process.rrd")
    for i, prep in enumerate(({"path": tmp_path / "other.rrd", "kind": "walk",
                               "joint_names": list(log.joints)},
                              {"path": tmp_path / "w1.rrd", "kind": "walk",
                               "joint_names": ["left_hip_pitch", "right_hip_pitch"]})):
        with BackgroundRecorder(mjcf=log.robot["mjcf"], prepare=prep) as bg:
            b = bg.write(log, tmp_path / f"w{i}.rrd")
        assert b["prepared"] is False
        assert _rows(a["path"]) == _rows(b["path"])
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix in (".rrd", ".tmp")) == \
        ["in_process.rrd", "w0.rrd", "w1.rrd"]
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())


def test_unused_prepared_helper_removes_its_file(tmp_path):
    log = walk_log(tmp_path, duration=0.2)
    bg = BackgroundRecorder(mjcf=log.robot["mjcf"], prepare={
        "path": tmp_path / "w.rrd", "kind": "walk", "joint_names": list(log.joints)})
    bg._conn.send("modules")
    bg._conn.recv()                              # warmed up and prepared by now
    assert any(p.name.startswith(".w.rrd.") for p in tmp_path.iterdir())
    bg.close()
    bg._proc.join(10)
    assert not any(p.name.startswith((".w.rrd", "w.rrd")) for p in tmp_path.iterdir())


def test_helper_error_reaches_the_caller_and_no_file(tmp_path):
    log = walk_log(tmp_path, duration=0.2)
    log.robot["mjcf"] = str(tmp_path / "missing.xml")
    with BackgroundRecorder() as bg:
        with pytest.raises(UserError, match="cannot load MJCF"):
            bg.write(log, tmp_path / "x.rrd")
    assert not any(p.name.endswith((".rrd", ".tmp")) for p in tmp_path.iterdir())
    assert not bg._proc.is_alive()


def test_unused_helper_exits_and_writes_nothing(tmp_path):
    bg = BackgroundRecorder()
    pid = bg._proc.pid
    bg.close()
    # 0: stopped by its SIGTERM handler (warm-up files removed); -SIGTERM:
    # stopped before it installed the handler, i.e. before it made any file
    assert not bg._proc.is_alive() and bg._proc.exitcode in (0, -signal.SIGTERM)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert list(tmp_path.iterdir()) == []


def test_helper_ignores_ctrl_c(tmp_path):
    """Ctrl-C goes to the whole process group; the caller records the
    interrupted run, so the helper must survive it."""
    with BackgroundRecorder() as bg:
        os.kill(bg._proc.pid, signal.SIGINT)
        out = bg.write(bench_log(duration=0.2), tmp_path / "b.rrd")
    assert out["bytes"] > 0
    assert RV.summarize_recording(out["path"])["recording_status"] == "complete"


def test_one_recording_per_helper(tmp_path):
    with BackgroundRecorder() as bg:
        bg.write(bench_log(duration=0.1), tmp_path / "a.rrd")
        with pytest.raises(RuntimeError, match="one recording"):
            bg.write(bench_log(duration=0.1), tmp_path / "b.rrd")


def test_walk_command_gives_the_helper_the_walk_scene():
    """cli/walk.py names the scene without importing robot.model (Pinocchio)
    before the helper starts; it must be the walk's SCENE_PATH."""
    import inspect

    from hydrobiped.cli import walk as cw
    from hydrobiped.params import models_dir
    from hydrobiped.robot.model import SCENE_PATH
    assert 'models_dir() / "scene.xml"' in inspect.getsource(cw.run)
    assert models_dir() / "scene.xml" == SCENE_PATH


def test_helper_of_the_command_line_imports_rerun_without_pandas():
    """cli's walk and bench set recording.pandas_free_arrow(); the helper
    inherits it (fork) or is told (spawn), and its pyarrow never imports pandas."""
    import subprocess
    import sys
    code = ("from hydrobiped.record import rerun_import as ri, background as b\n"
            "ri.pandas_free_arrow()\n"
            "bg = b.BackgroundRecorder()\n"
            "bg._conn.send('modules'); mods = set(bg._conn.recv()); bg.close()\n"
            "print('rerun' in mods, 'pyarrow' in mods, 'pandas' in mods)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["True", "True", "False"], out.stderr[-2000:]


def test_helper_mode(monkeypatch):
    from hydrobiped.record.background import use_helper
    assert use_helper("on") and use_helper("YES") and not use_helper("off")
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    monkeypatch.setattr("os.getloadavg", lambda: (0.4, 0.0, 0.0))
    assert use_helper("auto") and use_helper("")
    monkeypatch.setattr("os.getloadavg", lambda: (1.2, 0.0, 0.0))
    assert not use_helper("auto")
    monkeypatch.setattr("os.cpu_count", lambda: 1)
    monkeypatch.setattr("os.getloadavg", lambda: (0.0, 0.0, 0.0))
    assert not use_helper("auto") and use_helper("on")


def test_ctrl_c_to_a_recorded_walk_with_the_helper(tmp_path):
    """Ctrl-C as a terminal sends it (to the process group) during a walk:
    the walk stops, the helper survives and writes the interrupted
    recording, exit 130, no temporary file and no process left."""
    import subprocess
    import sys
    out = tmp_path / "w.rrd"
    env = dict(os.environ, HYDROBIPED_RECORD_HELPER="on")
    p = subprocess.Popen([sys.executable, "-m", "hydrobiped.cli", "walk", "--steps", "200",
                          "--record", str(out), "--json"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                         start_new_session=True)
    try:
        for line in p.stderr:                    # the first progress line: the walk runs
            if "%" in line:
                break
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 130, err[-2000:]
    s = RV.summarize_recording(out)
    assert s["recording_status"].startswith("interrupted at t = ")
    assert [q.name for q in tmp_path.iterdir()] == ["w.rrd"]
    with pytest.raises(ProcessLookupError):
        os.killpg(p.pid, 0)                      # the helper is gone with the walk


def test_walk_error_after_the_helper_started_leaves_no_file(tmp_path, monkeypatch, capsys):
    """The helper starts before the model file is read; a bad one is the
    usual one-line error, exit 2, and no recording or temporary file."""
    from hydrobiped.cli import main
    monkeypatch.setenv("HYDROBIPED_RECORD_HELPER", "on")
    assert main(["walk", "--quiet", "--steps", "1", "--model", str(tmp_path / "none.toml"),
                 "--record", str(tmp_path / "w.rrd")]) == 2
    err = capsys.readouterr().err
    assert "cannot read model file" in err and "Traceback" not in err
    assert [p.name for p in tmp_path.iterdir()] == []
