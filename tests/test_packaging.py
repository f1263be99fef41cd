"""A non-editable install works from any directory.

Builds a wheel of this checkout, installs it into a fresh virtual
environment (no access to the checkout's sources; dependencies from pip's
index/cache), and from an unrelated directory runs the CLI and imports the
public API.  Measured on the 2-core VM: wheel ~6 s, install ~58 s from the
local package cache, commands ~20 s (first run compiles the kernels).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

API_CHECK = """
import math, mujoco, hydrobiped
m = mujoco.MjModel.from_xml_path(str(hydrobiped.models_dir() / "hydraulic_arm.xml"))
d = mujoco.MjData(m)
with hydrobiped.attach(m) as hyd:
    hyd.demand["elbow"] = 0.1
    for _ in range(200):
        mujoco.mj_step(m, d)
names = ["attach", "HydraulicJoint", "load_model", "Circuit", "make_controller", "replay",
         "diagnose", "read_dataset"]
assert all(callable(getattr(hydrobiped, n)) for n in names)
assert "site-packages" in hydrobiped.__file__, hydrobiped.__file__
print(hydrobiped.load_model().name, len(hyd.log("elbow")["t"]))
"""


def _run(cmd, cwd, **kw):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, **kw)
    assert out.returncode == 0, f"{cmd}: {out.returncode}\n{out.stderr[-2000:]}"
    return out.stdout


@pytest.mark.slow
def test_wheel_installs_and_runs_from_another_directory(tmp_path):
    wheels, venv, elsewhere = tmp_path / "wheels", tmp_path / "venv", tmp_path / "elsewhere"
    elsewhere.mkdir()
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(ROOT)],
         cwd=tmp_path)
    (wheel,) = wheels.glob("hydrobiped-*.whl")
    _run([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path)
    _run([str(venv / "bin" / "pip"), "install", "-q", str(wheel)], cwd=tmp_path)
    exe = str(venv / "bin" / "hydrobiped")
    walk = json.loads(_run([exe, "walk", "--steps", "2", "--no-record", "--json"], cwd=elsewhere))
    assert walk["steps_touched_down"] == 2 and not walk["fell"]   # see test_cli_hardening
    bench = json.loads(_run([exe, "bench", "valves-closed", "--duration", "1", "--json"],
                            cwd=elsewhere))
    assert bench["case"] == "valves-closed" and bench["p_a_max_mpa"] > 20.0
    out = _run([str(venv / "bin" / "python"), "-c", API_CHECK], cwd=elsewhere)
    assert out.split() == ["reference-bench", "200"], out
