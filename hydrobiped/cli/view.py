"""hydrobiped view [walk | bench CASE]: MuJoCo's interactive viewer, live."""

from __future__ import annotations

import os
import sys

from hydrobiped.errors import UserError

BENCH_CASES = ("sine-0.25", "sine-0.5", "walking")


def add_arguments(p) -> None:
    p.description = (
        "Open MuJoCo's interactive viewer (mujoco.viewer.launch_passive) with the "
        "simulation running live at wall-clock pace. 'walk': the biped with hydraulic "
        "hip-pitch joints. 'bench CASE': the reference bench's pendulum as a MuJoCo "
        "model with its hydraulic joint attached by hydrobiped.attach (cases: "
        f"{', '.join(BENCH_CASES)}; repeats until the window is closed). Needs a display.")
    p.add_argument("what", choices=("walk", "bench"))
    p.add_argument("case", nargs="?", help="bench case (default sine-0.25)")
    p.add_argument("--controller", default="proposed", choices=("baseline", "proposed", "improved"))
    p.add_argument("--steps", type=int, default=20, help="walk: number of steps (default 20)")
    p.add_argument("--seconds", type=float, default=None,
                   help="bench: stop after this simulated time (default: until closed)")


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _open_window_system() -> None:
    """GLFW must initialise: MuJoCo's viewer would otherwise end the process
    from C (exit code 1) without an exception."""
    import warnings

    import glfw
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ok = glfw.init()
    if not ok:
        where = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or "the display"
        raise UserError(f"view: cannot open a window on {where} (GLFW could not initialise)")


def _launcher():
    import mujoco.viewer
    _open_window_system()

    def launch(m, d):
        try:
            return mujoco.viewer.launch_passive(m, d)
        except Exception as exc:      # GLFW / OpenGL could not open a window
            raise UserError(f"view: cannot open MuJoCo's viewer ({exc})") from None
    return launch


def run(args) -> int:
    if args.what == "bench":
        case = args.case or "sine-0.25"
        if case not in BENCH_CASES:
            raise UserError(f"view bench: unknown case {case!r} (choose from {', '.join(BENCH_CASES)})")
    elif args.case is not None:
        raise UserError(f"view walk: takes no case (got {args.case!r})")
    if args.steps < 1:
        raise UserError(f"view walk: --steps must be >= 1, got {args.steps}")
    if not _has_display():
        raise UserError("view: no display (DISPLAY / WAYLAND_DISPLAY not set); the interactive "
                        "viewer needs a graphical session")
    from hydrobiped.record import live
    if args.what == "bench":
        live.run_bench(case, args.controller, _launcher(), seconds=args.seconds)
        return 0
    from hydrobiped.robot.hydraulic_hip import HydraulicHips
    res = live.run_walk_live(_launcher(), steps=args.steps,
                             hip_actuator=HydraulicHips(args.controller))
    print(f"walk: {res.steps_completed} steps, fell: {res.fell}")
    return 0
