"""Start-up (issue 16): what a command imports and compiles.  Each check runs
a fresh interpreter, since the test process itself has imported everything."""
import os
import subprocess
import sys

PROBE = """
import os, sys
from hydrobiped import cli
rc = cli.main({argv!r})
heavy = ["numpy", "scipy.interpolate", "scipy.optimize", "scipy.special", "rerun",
         "pyarrow", "pandas", "ray", "matplotlib", "tqdm", "pinocchio", "numba", "mujoco"]
print("RC", rc, "MUJOCO_GL" in os.environ)
print("LOADED", " ".join(m for m in heavy if m in sys.modules))
"""


def _probe(argv, tmp_path, env=None):
    out = subprocess.run([sys.executable, "-c", PROBE.format(argv=argv)], cwd=tmp_path,
                         capture_output=True, text=True, env=dict(os.environ, **(env or {})),
                         check=False)
    lines = {ln.split(" ", 1)[0]: ln.split(" ")[1:] for ln in out.stdout.splitlines()
             if ln.startswith(("RC", "LOADED"))}
    assert "RC" in lines, out.stderr[-2000:]
    return lines["RC"], set(lines["LOADED"]) - {""}, out.stdout + out.stderr   # numba logs to stdout


def test_help_imports_nothing_heavy(tmp_path):
    rc, loaded, _ = _probe(["--help"], tmp_path)
    assert rc[0] == "0"
    assert loaded == set()


def test_walk_without_recording_imports_only_what_it_runs(tmp_path):
    rc, loaded, err = _probe(["walk", "--steps", "1", "--no-record", "--quiet"], tmp_path,
                             env={"NUMBA_DEBUG_CACHE": "1"})
    assert rc == ["0", "False"]                    # MUJOCO_GL not left behind
    assert {"numpy", "numba", "mujoco", "pinocchio"} <= loaded
    assert not loaded & {"scipy.interpolate", "scipy.optimize", "scipy.special", "rerun",
                         "pyarrow", "pandas", "ray", "matplotlib", "tqdm"}, loaded


def test_warm_walk_compiles_nothing(tmp_path):
    """A second walk on an unchanged tree loads every kernel from numba's
    cache (the sources stamp in __init__ does not force recompiles, and no
    kernel is called with types that miss the cache)."""
    argv = ["walk", "--steps", "1", "--no-record", "--quiet"]
    _probe(argv, tmp_path)                          # fills the cache if it was stale
    _, _, err = _probe(argv, tmp_path, env={"NUMBA_DEBUG_CACHE": "1"})
    assert "data loaded" in err
    assert "data saved" not in err and "index saved" not in err


def test_recorded_walk_skips_pandas(tmp_path):
    rc, loaded, _ = _probe(["walk", "--steps", "1", "--quiet", "--record",
                            str(tmp_path / "w.rrd")], tmp_path,
                           env={"HYDROBIPED_RECORD_HELPER": "on"})
    assert rc[0] == "0" and (tmp_path / "w.rrd").stat().st_size > 0
    # the recording's helper process imports rerun and pyarrow (record/background.py;
    # its own pandas check: tests/test_record_background.py); the walk's process neither
    assert not loaded & {"rerun", "pyarrow", "pandas"}, loaded
    rc, loaded, _ = _probe(["walk", "--steps", "1", "--quiet", "--record",
                            str(tmp_path / "w2.rrd")], tmp_path,
                           env={"HYDROBIPED_RECORD_HELPER": "off"})
    assert rc[0] == "0" and (tmp_path / "w2.rrd").stat().st_size > 0
    assert {"rerun", "pyarrow"} <= loaded and "pandas" not in loaded     # in-process
