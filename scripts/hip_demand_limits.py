"""The robot hips' demand against what the hydraulic drive can do, without
and with the planned hip-acceleration bound (issues 9 and 15,
docs/robot.md "A gait the hydraulic hip can follow").  For the 20-step
plan (0.25 m) without the bound (``hip_accel_max`` = 0, the shipped
default) and with ``--accel`` rad/s^2, prints the hip-pitch demand's peak
rate and acceleration (10 ms plan grid and the 1 kHz spline the hips are
given) against the drive's acceleration limit, the stance knee, the IK
residuals (feet; pelvis attitude and height, the soft tasks), then the
proposed hips' walks on seeds 0-2 (fall, steps within 5 cm, hip max error
per hip, pump reversals and PFCV switches per demand reversal) and the
servo hips' walks on the same seeds.

    python scripts/hip_demand_limits.py [--accel 100] [--step-length 0.25] [--seeds 0,1,2]
    HYDROBIPED_PLAN_CACHE=off python scripts/hip_demand_limits.py --timing 5

``--timing N``: only the planning time (``plan_walk``: gait, IK and the
references) without and with the bound, N interleaved runs each in this
process (run it with the plan cache off), medians and their ratio.
"""
import argparse
import dataclasses
import time

import numpy as np

from hydrobiped.cli.walk import walk_actuation
from hydrobiped.params import load_model
from hydrobiped.robot import gait as gt
from hydrobiped.robot import ik
from hydrobiped.robot import model as rb
from hydrobiped.robot.hydraulic_hip import (HydraulicHips, load_robot_controller_params,
                                           robot_hip_model_path)
from hydrobiped.robot.walk import _shipped, plan_walk, run_walk


def drive_acceleration_limit(model, cparams, dxdth: float) -> float:
    """Joint acceleration (rad/s^2) of the cap-side flow ramp at the drive's
    slew (as scripts/robot_hip_causes.py)."""
    q_dot = cparams.drive.max_slew * model.pump.displacement / 60.0     # m^3/s^2
    return q_dot / model.cylinder.cap_area / abs(dxdth)


def plan_figures(g, a_drive: float) -> dict:
    wp = plan_walk(g, _shipped().balance)
    robot, plan, res = wp.robot, wp.plan, wp.ikres
    dt = g.dt
    out = {}
    h = np.stack([res.q[:, robot.pin_q_index(f"{s}_hip_pitch")] for s in rb.SIDES], 1)
    acc = np.abs(np.diff(h, 2, axis=0)) / dt ** 2
    out["grid acc max (rad/s^2)"] = acc.max(axis=0)
    out["grid acc > drive (% of samples)"] = 100 * (acc > a_drive).mean(axis=0)
    out["1 kHz rate max (deg/s)"] = np.degrees(np.abs(wp.refs.hip[:, :, 1]).max(axis=0))
    out["1 kHz acc max (rad/s^2)"] = np.abs(wp.refs.hip[:, :, 2]).max(axis=0)
    k = np.stack([res.q[:, robot.pin_q_index(f"{s}_knee")] for s in rb.SIDES], 1)
    sk = gt.stance_knee_samples(plan.contact, plan.foot_pitch)
    out["plan stance knee max (deg)"] = np.degrees([k[sk[s], i].max()
                                                    for i, s in enumerate(rb.SIDES)])
    out["knee acc max (rad/s^2)"] = np.abs(np.diff(k, 2, axis=0)).max(axis=0) / dt ** 2
    E = task_errors(robot, plan, res)
    out["IK feet pos / rot residual (m, rad)"] = (
        np.abs(E[:, [0, 1, 2, 6, 7, 8]]).max(),
        max(np.linalg.norm(E[:, 3:6], axis=1).max(), np.linalg.norm(E[:, 9:12], axis=1).max()))
    out["IK pelvis rot / z, CoM residual (rad, m, m)"] = (
        np.linalg.norm(E[:, 12:15], axis=1).max(), np.abs(E[:, 15]).max(),
        np.abs(E[:, 16:18]).max())
    return out


def task_errors(robot, plan, res):
    solver = ik.WholeBodyIK(robot)
    return np.array([solver.task_errors(res.q[k], ik.plan_targets(plan, k))[0]
                     for k in range(len(plan.t))])


def walk_figures(g, seed: int, model) -> str:
    hips = HydraulicHips("proposed")
    r = run_walk(params=g, hip_actuator=hips, seed=seed)
    act = walk_actuation(r, hips, model)
    e = r.hip_pitch_max_err_deg
    pr = "/".join(f"{act[s]['pump_reversals_per_demand_reversal']:.2f}" for s in rb.SIDES)
    sw = "/".join(f"{act[s]['pfcv_switches_per_demand_reversal']:.2f}" for s in rb.SIDES)
    fell = f"falls {r.fall_time_s:.2f} s" if r.fell else "walks"
    return (f"seed {seed}: {fell}, steps {r.steps_completed}/{r.steps_planned}, "
            f"hip max error {e['left']:.2f} / {e['right']:.2f} deg, stance knee "
            f"{r.knee_stance_max_flexion_deg:.2f} deg, pump reversals {pr}, PFCV "
            f"switches {sw} per demand reversal")


def timing(rp, accel: float, step_length: float, n: int) -> None:
    """Median planning time without / with the bound (interleaved runs)."""
    import os
    cases = {0.0: [], accel: []}
    for _ in range(n + 1):                       # the first round compiles / warms up
        for a_max in cases:
            g = dataclasses.replace(rp.gait, hip_accel_max=a_max, step_length=step_length)
            t0 = time.perf_counter()
            plan_walk(g, rp.balance)
            cases[a_max].append(time.perf_counter() - t0)
    med = {k: float(np.median(v[1:])) for k, v in cases.items()}
    print(f"plan_walk, {rp.gait.steps} steps of {step_length} m, medians of {n} "
          f"(plan cache {os.environ.get('HYDROBIPED_PLAN_CACHE', 'on')}, load average "
          f"{os.getloadavg()[0]:.1f}): no bound {med[0.0]:.3f} s, bound {accel:g} rad/s^2 "
          f"{med[accel]:.3f} s, ratio {med[accel] / med[0.0]:.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--step-length", type=float, default=0.25)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--accel", type=float, default=100.0, help="the bound, rad/s^2")
    ap.add_argument("--timing", type=int, default=0, help="only time the planning, N runs")
    a = ap.parse_args()
    rp = _shipped()
    if a.timing:
        timing(rp, a.accel, a.step_length, a.timing)
        return
    model = load_model(robot_hip_model_path())
    cp = load_robot_controller_params()
    lever = HydraulicHips("proposed").lever_arm(0.0)
    a_drive = drive_acceleration_limit(model, cp, lever)
    print(f"drive: {a_drive:.0f} rad/s^2 at 0 deg (cap side, lever {abs(lever) * 1e3:.1f} mm); "
          f"shipped hip_accel_max = {rp.gait.hip_accel_max:.0f} rad/s^2 (0: none)")
    cases = {"no bound": dataclasses.replace(rp.gait, hip_accel_max=0.0,
                                             step_length=a.step_length),
             f"bound {a.accel:g} rad/s^2": dataclasses.replace(
                 rp.gait, hip_accel_max=a.accel, step_length=a.step_length)}
    for name, g in cases.items():
        t0 = time.perf_counter()
        figs = plan_figures(g, a_drive)
        print(f"== {name} (plan {time.perf_counter() - t0:.2f} s incl. references)")
        for k, v in figs.items():
            print(f"   {k:45s} " + " / ".join(f"{x:.3g}" for x in np.ravel(v)))
        seeds = [int(s) for s in a.seeds.split(",")]
        for seed in seeds:
            print("   proposed " + walk_figures(g, seed, model), flush=True)
        servo = []
        for seed in seeds:
            r = run_walk(params=g, seed=seed)
            servo.append(f"falls {r.fall_time_s:.2f} s" if r.fell else
                         f"{r.steps_completed}/{r.steps_planned} steps, "
                         f"{max(r.hip_pitch_max_err_deg.values()):.2f} deg")
        print("   servo hips, seeds " + ", ".join(map(str, seeds)) + ": " + "; ".join(servo))


if __name__ == "__main__":
    main()
