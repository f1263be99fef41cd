"""hydrobiped view: one line and exit 2 without a display; with a virtual
display (Xvfb, when installed) MuJoCo's real passive viewer runs the bench."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest


def test_view_without_display_exits_2_with_one_line(monkeypatch, capsys):
    from hydrobiped import cli
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["view", "bench", "sine-0.5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hydrobiped: error: view: no display")
    assert cli.main(["view", "bench", "nope"]) == 2
    assert "unknown case 'nope'" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Xvfb for a virtual display")
def test_view_bench_in_a_real_viewer_on_a_virtual_display(tmp_path):
    display = f":{90 + os.getpid() % 100}"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1024x768x24"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.5)
        exe = Path(sys.executable).parent / "hydrobiped"
        out = subprocess.run([str(exe), "view", "bench", "sine-0.25", "--seconds", "0.5"],
                             cwd=tmp_path, env=dict(os.environ, DISPLAY=display),
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)
