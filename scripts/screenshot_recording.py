"""Screenshot of a walk recording as a user sees it in Rerun's web viewer.

Makes a short walk recording (``hydrobiped walk --record``), serves it with
``rerun --serve-web`` on 127.0.0.1, opens the viewer headless in Debian's
chromium through playwright (WebGL on the software rasteriser), waits until
it has drawn (a walk recording plays on open, in a loop, so the shot
catches the robot mid-walk), and writes a PNG (default docs/img/walk_recording.png, reduced
to a 256-colour palette to stay small).

Dev tool only (playwright is not a package dependency):

    apt-get install chromium
    .venv/bin/pip install playwright
    .venv/bin/python scripts/screenshot_recording.py [--steps 6] [--wait 60]
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM_FLAGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--ignore-gpu-blocklist"]


def make_recording(rrd: Path, steps: int) -> None:
    """``hydrobiped walk --record NAME`` run in the file's directory (the
    command line is shown on the recording's run page)."""
    exe = Path(sys.executable).parent / "hydrobiped"
    cmd = [str(exe), "walk", "--steps", str(steps), "--record", rrd.name, "--quiet"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=rrd.parent)


def serve(rrd: Path, web_port: int, grpc_port: int) -> subprocess.Popen:
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or "rerun"
    cmd = [rerun, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web_port),
           "--port", str(grpc_port), str(rrd)]
    # own session: the `rerun` entry point runs the viewer binary as a child,
    # so stopping means stopping the whole group this script started
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def stop(server: subprocess.Popen) -> None:
    try:
        os.killpg(server.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        server.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(server.pid, signal.SIGKILL)
        server.wait(timeout=10)


def viewer_url(web_port: int, grpc_port: int) -> str:
    data = urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc_port}/proxy", safe="")
    return f"http://127.0.0.1:{web_port}/?url={data}"


def shoot(url: str, png: Path, width: int, height: int, wait_s: float, chromium: str,
          tab: str | None = None) -> None:
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True,
                                    args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url, wait_until="load", timeout=120_000)
            time.sleep(wait_s)
            if tab:                      # open another tab of the layout first
                page.mouse.click(*_tab_position(page, tab))
                time.sleep(5.0)
            page.screenshot(path=str(png))
        finally:
            browser.close()


def _tab_position(page, tab: str) -> tuple[float, float]:
    """Where the tab titled ``tab`` is drawn.  The viewer paints its UI on a
    canvas (no DOM to query), so the caller gives it as "TITLE@X,Y"."""
    _, _, xy = tab.partition("@")
    x, y = (float(v) for v in xy.split(","))
    return x, y


def shrink(png: Path) -> None:
    """256-colour palette: the viewer's flat UI survives it, the file is small."""
    from PIL import Image
    img = Image.open(png).convert("RGB")
    img.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(png, optimize=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "walk_recording.png")
    ap.add_argument("--steps", type=int, default=6, help="walk steps to record")
    ap.add_argument("--rrd", type=Path, help="use this recording instead of making one")
    ap.add_argument("--tab", default=None,
                    help='click a layout tab first, given as "TITLE@X,Y" (pixels)')
    ap.add_argument("--wait", type=float, default=60.0, help="seconds to let the viewer draw")
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=1000)
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    ap.add_argument("--web-port", type=int, default=9091)
    ap.add_argument("--grpc-port", type=int, default=9877)
    a = ap.parse_args()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        rrd = a.rrd or Path(tmp) / "walk.rrd"
        if a.rrd is None:
            make_recording(rrd, a.steps)
        server = serve(rrd, a.web_port, a.grpc_port)
        try:
            time.sleep(3.0)
            shot = Path(tmp) / "shot.png"
            shoot(viewer_url(a.web_port, a.grpc_port), shot, a.width, a.height, a.wait,
                  a.chromium, a.tab)
            shrink(shot)
            shutil.move(str(shot), a.out)
        finally:
            stop(server)
    print(f"{a.out}: {a.out.stat().st_size / 1024:.0f} KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
