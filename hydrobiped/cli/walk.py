"""hydrobiped walk: the biped walking in MuJoCo with hydraulic hip-pitch joints."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np

from hydrobiped.cli.args import (Progress, check_not_inputs, check_output, check_suffix, print_json,
                      reject_unused, seed)
from hydrobiped.errors import UserError

CONTROLLER_NAMES = ("baseline", "proposed", "improved")


def add_arguments(p):
    p.description = (
        "Walk the WABIAN-2R-like biped (models/wabian.xml) on flat ground with a "
        "stretched-knee gait from Pinocchio IK. Both hip-pitch joints are driven, every "
        "1 ms physics step, by the reference hydraulic circuit and the chosen controller "
        "through the four-bar linkage; all other joints are electric position servos. "
        "The run is recorded to a Rerun .rrd file (headless).")
    p.add_argument("--steps", type=int, default=20, help="number of steps (default 20)")
    p.add_argument("--controller", choices=CONTROLLER_NAMES,
                   help="hip-pitch controller (default proposed; hydraulic hips only)")
    p.add_argument("--hips", choices=("hydraulic", "servo"), default="hydraulic",
                   help="hip-pitch actuation (servo: electric position servo, for comparison)")
    p.add_argument("--step-length", type=float, default=0.25, help="m (default 0.25)")
    p.add_argument("--step-time", type=float, default=0.96,
                   help="s per step (default 0.96: 0.06 s double + 0.90 s single support)")
    p.add_argument("--model", help="hip circuit model file (default models/robot_hip.toml)")
    p.add_argument("--controller-params",
                   help="controller parameter file (default models/controller_robot.toml)")
    p.add_argument("--record", default="walk.rrd",
                   help="Rerun recording to write (default walk.rrd; '' for none)")
    p.add_argument("--no-record", action="store_true", help="do not record")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--seed", type=seed, default=0,
                   help="seed of the sensor noise and the initial-pose perturbation, >= 0 "
                        "(default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    add_robustness_arguments(p)     # issue 15


def _push(text: str):
    """argparse type of --push: a disturbance.Push (one-line error)."""
    import argparse
    from hydrobiped.robot.disturbance import parse_push
    try:
        return parse_push(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e).removeprefix("--push ")) from None


def add_robustness_arguments(p):
    """Issue 15's options (pushes, terrain)."""
    p.add_argument("--push", type=_push, action="append", default=[], metavar="T:FX:FY:DUR",
                   help="push the pelvis with FX, FY newtons (world x forward, y left) for "
                        "DUR s from time T s; repeatable (forces of overlapping pushes add)")
    p.add_argument("--slope", type=float, default=0.0, metavar="DEG",
                   help="ground slope from the first footstep on, deg (> 0 uphill; within "
                        "+-10; default 0)")
    p.add_argument("--step-height", type=float, default=0.0, metavar="M",
                   help="a single step of M metres (> 0 up) at the fourth footstep's heel "
                        "(within +-0.1; default 0)")


def walk_terrain(args):
    """The terrain.Terrain of --slope / --step-height (None: flat)."""
    from hydrobiped.robot.terrain import Terrain
    for name, v, lim in (("--slope", args.slope, 10.0), ("--step-height", args.step_height, 0.1)):
        if not (math.isfinite(v) and abs(v) <= lim):
            raise UserError(f"{name} must be within -{lim:g}..{lim:g}, got {v:g}")
    if args.slope == 0.0 and args.step_height == 0.0:
        return None
    return Terrain.for_walk(args.slope, args.step_height, args.step_length)


def _check_pushes(args):
    from hydrobiped.robot.gait import GaitParams
    g = GaitParams(steps=args.steps, step_time=args.step_time)
    for p in args.push:
        if p.t_s >= g.duration:
            raise UserError(f"--push at T = {p.t_s:g} s: the walk ends at {g.duration:.2f} s")


# options that only the hydraulic hips use
USED_BY = {o: ("hydraulic",) for o in ("--controller", "--controller-params", "--model")}


def _check(args):
    reject_unused(args, "walk --hips", args.hips, USED_BY)
    args.controller = args.controller or "proposed"
    if args.steps < 1 or args.steps > 200:
        raise UserError(f"--steps must be between 1 and 200, got {args.steps}")
    if not (0.0 <= args.step_length <= 0.5):
        raise UserError(f"--step-length must be within 0..0.5 m, got {args.step_length}")
    if not (0.5 <= args.step_time <= 3.0):
        raise UserError(f"--step-time must be within 0.5..3.0 s, got {args.step_time}")
    _check_pushes(args)
    args.terrain = walk_terrain(args)
    rec = None if args.no_record or not args.record else Path(args.record)
    if rec is not None and not rec.parent.resolve().is_dir():
        raise UserError(f"--record {rec}: directory {rec.parent} does not exist")
    check_suffix("--record", rec, ".rrd", "recording")
    check_output("--record", rec)
    check_not_inputs({"--record": rec}, {"--model": args.model,
                                         "--controller-params": args.controller_params})
    return rec


def walk_summary(res, controller: str, hips: str) -> dict:
    """The run's summary (the keys of `hydrobiped walk --json`)."""
    s = res.summary()
    out = {
        "fell": bool(s["fell"]),
        "steps_completed": int(s["steps_completed"]),
        "steps_planned": int(s["steps_planned"]),
        "distance_m": float(s["distance_m"]),
        "sim_time_s": float(s["sim_time_s"]),
        "wall_time_s": float(s["wall_time_s"]),
        "realtime_factor": float(s["realtime_factor"]),
        "hip_pitch_max_err_deg": {k: float(v) for k, v in s["hip_pitch_max_err_deg"].items()},
        "hip_pitch_rms_err_deg": {k: float(v) for k, v in s["hip_pitch_rms_err_deg"].items()},
        "knee_stance_max_flexion_deg": float(s["knee_stance_max_flexion_deg"]),
        "ik_max_pos_residual_m": float(s["ik_max_pos_residual_m"]),
        "ik_max_rot_residual_rad": float(s["ik_max_rot_residual_rad"]),
        "controller": controller if hips == "hydraulic" else "servo",
        "fall_time_s": s["fall_time_s"],
    }
    out.update(robustness_summary(res))     # issue 15
    return out


def robustness_summary(res) -> dict:
    """Fall cause, footstep placement errors (footsteps.py) and pushes."""
    td = getattr(res, "touchdowns", None) or []
    err = [t["error_m"] for t in td if t["error_m"] is not None]
    werr = [t["world_error_m"] for t in td if t["world_error_m"] is not None]
    return {"steps_touched_down": sum(t["t_touch_s"] is not None for t in td),
            "fall_cause": getattr(res, "fall_cause", None),
            "fall_detail": getattr(res, "fall_detail", ""),
            "footstep_error_max_m": float(max(err)) if err else None,
            "footstep_world_error_max_m": float(max(werr)) if werr else None,
            "pushes": list(getattr(res, "pushes_applied", None) or []),
            "terrain": getattr(res, "terrain", None)}


def walk_actuation(res, hips_obj, model) -> dict:
    """``{"left": {...}, "right": {...}}``: what each hydraulic hip asked of its
    drive and PFCV over the walk's scoring window (the five figures of
    :data:`hydrobiped.control.actuation.ACTUATION_KEYS`); NaN for hips without a
    hydraulic log (``--hips servo``)."""
    from hydrobiped.control.actuation import ACTUATION_KEYS, actuation_stats
    from hydrobiped.runlog import JointLog
    logs = hips_obj.joint_logs() if hasattr(hips_obj, "joint_logs") else {}
    n = res.time.size
    window = (_score_start(res), float(res.time[-1]) if n else 0.0)
    out = {}
    for side in ("left", "right"):
        j = logs.get(side)
        if j is None or n < 2:
            out[side] = {k: math.nan for k in ACTUATION_KEYS}
            continue
        out[side] = {k: float(v) for k, v in actuation_stats(
            res.time, _fit(j, n, JointLog), window, model.pfcv.stroke,
            model.pump.speed_limit).items()}
    return out


def _fit(j, n: int, cls):
    """A JointLog of exactly n samples (an interrupted step may leave one hip
    a sample ahead of the walk's own record)."""
    if j is None:
        return cls.empty(n)
    out = cls.empty(n)
    for name in cls.__dataclass_fields__:
        a = getattr(j, name)
        m = min(n, a.size)
        getattr(out, name)[:m] = a[:m]
    return out


def walk_joint_series(res, mjcf) -> dict:
    """Angle, demand and torque of every hinge joint of a walk (rad, N m, on
    ``res.time``), for the recording.  Hip pitch: the walk's demand and the
    hip actuator's torque.  Servo joints: set-point and actuator force from
    ``res.ctrl`` / ``res.actuator_force`` ((n, nu), if the walk kept them;
    else NaN).  Passive toes: no demand; torque of their spring-damper."""
    import mujoco

    from hydrobiped.record.scene import hinge_joint_names, scene_model
    m = scene_model(mjcf)          # compiled once, shared with the recording's scene
    n = res.time.size
    hinge = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    names = hinge_joint_names(m)   # the names the recording's helper prepares
    theta = np.stack([res.qpos[:, m.jnt_qposadr[j]] for j in hinge], 1)
    demand = np.full((n, len(hinge)), np.nan)
    tau = np.full((n, len(hinge)), np.nan)
    ctrl, force = getattr(res, "ctrl", None), getattr(res, "actuator_force", None)
    col = {j: i for i, j in enumerate(hinge)}
    for a in range(m.nu):
        i = col.get(int(m.actuator_trnid[a, 0]))
        if i is None:
            continue
        servo = m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
        if servo and ctrl is not None:
            demand[:, i] = np.asarray(ctrl)[:n, a]
        if force is not None:
            tau[:, i] = np.asarray(force)[:n, a]
    for k, side in enumerate(("left", "right")):
        i = names.index(f"{side}_hip_pitch")
        demand[:, i] = res.hip_demand[:, k]
        tau[:, i] = res.hip_torque[:, k]
    for j in hinge:
        if m.jnt_stiffness[j] > 0 and not np.any(m.actuator_trnid[:, 0] == j):
            i, q = col[j], theta[:, col[j]]
            qd = np.gradient(q, res.time) if n > 1 else np.zeros(n)
            tau[:, i] = -m.jnt_stiffness[j] * (q - m.qpos_spring[m.jnt_qposadr[j]]) \
                - m.dof_damping[m.jnt_dofadr[j]] * qd
    return {"names": names, "theta": theta, "theta_demand": demand, "tau": tau}


def build_runlog(res, hips_obj, summary: dict, meta: dict, window_start: float):
    """RunLog of a walk: hydraulic signals from the hips, joint demand and angle
    as the walk scored them (MuJoCo's hip pitch at each step), and the angle,
    demand and torque of every joint."""
    from hydrobiped.robot.model import SCENE_PATH
    from hydrobiped.runlog import JointLog, RunLog
    n = res.time.size
    joints = {}
    jl = hips_obj.joint_logs() if hasattr(hips_obj, "joint_logs") else {}
    for i, side in enumerate(("left", "right")):
        j = _fit(jl.get(side), n, JointLog)
        j.theta_demand = res.hip_demand[:, i].copy()
        j.theta = res.hip_actual[:, i].copy()
        joints[f"{side}_hip_pitch"] = j
    robot = {"mjcf": str(SCENE_PATH), "qpos": res.qpos, "t3d": res.time,
             "zmp": res.zmp, "joint_series": walk_joint_series(res, SCENE_PATH)}
    for key in ("contacts", "support_polygon", "t_contacts", "push"):
        if getattr(res, key, None) is not None:
            robot[key] = getattr(res, key)
    return RunLog(kind="walk", t=res.time.copy(), joints=joints,
                  window=(window_start, float(res.time[-1])), meta=meta,
                  summary=summary, robot=robot)


def run(args) -> int:
    rec_path = _check(args)
    if rec_path is None:
        return _run(args, None, None)
    from hydrobiped.record.background import use_helper
    if not use_helper(os.environ.get("HYDROBIPED_RECORD_HELPER", "auto")):
        from hydrobiped.record import recording  # noqa: F401  (rerun before the run, not after)
        return _run(args, rec_path, None)        # in this process (docs/recording.md)
    from hydrobiped.params import models_dir
    from hydrobiped.record.background import BackgroundRecorder
    # the recorder's helper process imports rerun while the walk runs (issue
    # 16); started first, before Pinocchio is imported (the scene is
    # robot.model.SCENE_PATH, tested)
    with BackgroundRecorder(mjcf=models_dir() / "scene.xml", prepare={
            "path": rec_path, "kind": "walk", "series_hinges": True,
            "joint_names": [f"{side}_hip_pitch" for side in ("left", "right")]}) as bg:
        return _run(args, rec_path, bg)


def _run(args, rec_path, bg) -> int:
    from hydrobiped.robot import walk as wk
    from hydrobiped.robot.hydraulic_hip import (HydraulicHips, load_robot_controller_params,
                                robot_hip_model_path)
    from hydrobiped.params import load_model
    model_path = Path(args.model) if args.model else robot_hip_model_path()
    model = load_model(model_path)
    from hydrobiped.robot.hydraulic_hip import robot_controller_path
    cparams_path = Path(args.controller_params) if args.controller_params \
        else robot_controller_path()
    if args.hips == "hydraulic":
        cparams = load_robot_controller_params(args.controller_params)
        hips = HydraulicHips(args.controller, model=model, seed=args.seed,
                             controller_params=cparams,
                             n_steps=int(args.steps * args.step_time * 1000) + 4000)
    else:
        hips = wk.ServoHipActuator()
    prog = Progress(f"walk [{args.hips}/{args.controller}]", 100.0, quiet=args.quiet,
                    unit="%")

    def progress(frac):
        prog.update(100.0 * frac)

    res = wk.run_walk(steps=args.steps, step_length=args.step_length,
                      step_time=args.step_time, hip_actuator=hips, seed=args.seed,
                      progress=progress, pushes=args.push,
                      terrain=args.terrain)    # Ctrl-C: returns the partial walk
    prog.close()
    interrupted = bool(getattr(res, "interrupted", False))
    summary = walk_summary(res, args.controller, args.hips)
    summary["interrupted"] = interrupted
    summary["actuation"] = walk_actuation(res, hips, model)
    rec_info = None
    if rec_path is not None:
        rec_info = _record(args, res, hips, summary, (model_path, model, cparams_path),
                           rec_path, bg)
    if args.json:      # the same with and without a recording: its size goes to stderr
        print_json(summary)
        if rec_info is not None:
            print(f"recorded {rec_info['path']} ({rec_info['bytes'] / 1e6:.1f} MB)",
                  file=sys.stderr)
    else:
        _print_table(dict(summary, **({"recording": rec_info} if rec_info else {})))
    if interrupted:
        print(f"hydrobiped: interrupted at t = {summary['sim_time_s']:.3f} s"
              + ("; the recording holds what ran" if rec_path is not None else ""),
              file=sys.stderr)
        return 130
    return 0


def _record(args, res, hips, summary, files, rec_path, bg) -> dict:
    """Write the walk's recording (in the helper ``bg``, or in this process
    when it is None); ``{"path", "bytes"}``."""
    from hydrobiped import __version__
    from hydrobiped.errors import defer_sigint
    model_path, model, cparams_path = files
    meta = {"command_line": " ".join(getattr(args, "argv", [])) or "hydrobiped walk",
            "controller": summary["controller"], "seed": args.seed,
            "package_version": __version__,
            "model_file": str(model_path), "model_text": model.source,
            "controller_params_file": str(cparams_path),
            "controller_params_text": _read_text(cparams_path),
            "interrupted": summary["interrupted"]}
    runlog = build_runlog(res, hips, summary, meta, _score_start(res))
    with defer_sigint():
        if bg is None:
            from hydrobiped.record.recording import record_run
            info = record_run(runlog, rec_path)
        else:
            info = bg.write(runlog, rec_path)
    return {"path": str(rec_path), "bytes": int(info.get("bytes", 0))}


def _read_text(path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError:
        return ""


def _score_start(res) -> float:
    """Start of the walk's error-scoring window (the first step's start)."""
    from hydrobiped.robot.gait import GaitParams
    return float(getattr(res, "score_start_s", GaitParams().start_time))


def _print_table(s: dict) -> None:
    e, r = s["hip_pitch_max_err_deg"], s["hip_pitch_rms_err_deg"]
    rows = [
        ("controller", s["controller"]),
        ("fell", "yes" if s["fell"] else "no"),
        ("steps completed", f"{s['steps_completed']} / {s['steps_planned']}"),
        ("distance", f"{s['distance_m']:.3f} m"),
        ("hip pitch max error L / R", f"{e['left']:.2f} / {e['right']:.2f} deg"),
        ("hip pitch RMS error L / R", f"{r['left']:.2f} / {r['right']:.2f} deg"),
        ("knee flexion in stance (max)", f"{s['knee_stance_max_flexion_deg']:.1f} deg"),
        ("IK residual (max)", f"{s['ik_max_pos_residual_m'] * 1e3:.3g} mm, "
                              f"{s['ik_max_rot_residual_rad']:.2g} rad"),
        ("sim / wall time", f"{s['sim_time_s']:.2f} s / {s['wall_time_s']:.2f} s "
                            f"({s['realtime_factor']:.1f}x real time)"),
    ]
    if "recording" in s:
        rows.append(("recording", f"{s['recording']['path']} "
                                  f"({s['recording']['bytes'] / 1e6:.1f} MB)"))
    for side, a in s.get("actuation", {}).items():
        if math.isfinite(a["max_cmd_slew_rpm_per_s"]):
            rows.append((f"actuation {side}",
                         f"{a['pump_reversals_per_demand_reversal']:.2f} pump reversals, "
                         f"{a['pfcv_switches_per_demand_reversal']:.2f} PFCV switches per "
                         f"demand reversal; pressure mode {a['pressure_mode_fraction']:.3f}, "
                         f"at the speed limit {a['speed_limit_fraction']:.3f}; "
                         f"max slew {a['max_cmd_slew_rpm_per_s']:.0f} rpm/s"))
    w = max(len(a) for a, _ in rows)
    for a, b in rows:
        print(f"{a:<{w}}  {b}")
    if math.isfinite(s.get("fall_time_s") or math.nan):
        print(f"fell at t = {s['fall_time_s']:.2f} s: {s.get('fall_cause')} "
              f"({s.get('fall_detail')})")
