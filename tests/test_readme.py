"""Every snippet of the Python API page (docs/api.md, linked from the README)
runs: the Python blocks (each in a fresh namespace), the shell blocks (bash,
with this environment's `hydrobiped` on PATH), and the example CSV + JSON
sidecar of "Data format" is read back."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import pytest

import hydrobiped

README = (Path(__file__).resolve().parent.parent / "docs" / "api.md").read_text(encoding="utf-8")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", README, flags=re.S | re.M)


PYTHON = _blocks("python")


def test_readme_has_the_sections_and_snippets():
    assert "## Python API" in README and "## Data format" in README
    assert len(PYTHON) >= 4 and _blocks("sh") and _blocks("csv") and _blocks("json")


@pytest.mark.parametrize("k", range(len(PYTHON)))
def test_python_snippet_runs(k, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    try:
        exec(compile(PYTHON[k], f"README.md python block {k}", "exec"), {"__name__": "__main__"})
    finally:
        assert mujoco.get_mjcb_control() is None      # every snippet cleans up after itself
        mujoco.set_mjcb_control(None)
    if "print(" in PYTHON[k]:
        assert capsys.readouterr().out.strip()


def test_shell_snippets_run(tmp_path):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    for block in _blocks("sh"):
        out = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, env=env,
                             capture_output=True, text=True)
        assert out.returncode == 0, out.stderr[-2000:]
    side = json.loads((tmp_path / "heavy.json").read_text())
    assert (side["load_mass_kg"], side["load_arm_m"]) == (15.0, 0.35)
    assert "cause: none" in out.stdout


def test_example_dataset_reads(tmp_path):
    (csv_text,), (json_text,) = _blocks("csv"), _blocks("json")
    (tmp_path / "data.csv").write_text(csv_text)
    (tmp_path / "data.json").write_text(json_text)
    ds = hydrobiped.read_dataset(tmp_path / "data.csv")
    assert ds.t.size == 3 and ds.sidecar["load_mass_kg"] == 10.0
    tr = hydrobiped.replay(ds, hydrobiped.load_model())
    assert tr.p_a.size == 3
