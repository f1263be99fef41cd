"""hydrobiped view: one line and exit 2 without a display; with a virtual
display (Xvfb, when installed) MuJoCo's real passive viewer runs the bench."""

import os
import select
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


def _xvfb():
    """Start Xvfb on a free display (it reports the number itself); (process, ":N")."""
    r, w = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1024x768x24"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    text, end = b"", time.monotonic() + 30.0
    while not text.endswith(b"\n") and time.monotonic() < end:
        if select.select([r], [], [], 1.0)[0]:
            chunk = os.read(r, 64)
            if not chunk:
                break
            text += chunk
    os.close(r)                           # only after the whole line: Xvfb dies on EPIPE
    if not text.endswith(b"\n"):
        proc.kill()
        pytest.fail(f"Xvfb did not report a display within 30 s ({text!r})")
    return proc, f":{text.decode().strip()}"


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Xvfb for a virtual display")
def test_view_bench_in_a_real_viewer_on_a_virtual_display(tmp_path):
    xvfb, display = _xvfb()
    try:
        exe = Path(sys.executable).parent / "hydrobiped"
        out = subprocess.run([str(exe), "view", "bench", "sine-0.25", "--seconds", "1"],
                             cwd=tmp_path, env=dict(os.environ, DISPLAY=display),
                             capture_output=True, text=True, timeout=240)
        assert out.returncode == 0, out.stderr[-2000:]
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)
