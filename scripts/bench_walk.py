"""Benchmark: speed of the walking simulation (issue 4).

Measured in one run, medians of ``--repeats``:

* full walk (planning + simulation) with both hydraulic hips, as simulated
  time / wall time (the real-time factor);
* wall time per physics step of the walk loop with hydraulic hips against
  the same walk with electric position servos on the hip pitch joints (the
  cost ratio of the hydraulic actuation, target <= 2.0);
* baseline: plain ``mj_step`` of the same MJCF with no control (us/step).

Each figure also as the process's CPU time (``"cpu"`` in the JSON:
``time.process_time``, the loop's from the first progress call, which comes
as the loop starts): on the shared machine the wall clock also counts the
time other processes hold the core, the CPU time much less so.

    python scripts/bench_walk.py [--steps 20] [--repeats 3] [--controller proposed]
                                 [--hip-integrators explicit:40 implicit:1 ...] [--json]

``--json`` prints one JSON object (realtime_factor: the hydraulic whole walk
incl. planning; hydraulic_over_servo: the per-step loop cost ratio; the
planning and per-step times) instead of the table.

``--hip-integrators`` adds, in the same rounds, one hydraulic walk per
choice of the hips' circuit integrator (``explicit:N`` / ``implicit:M``,
:func:`hydrobiped.joints.kernel.with_hip_integrator`; the default hips are
``explicit:40``): per choice the loop cost per step, its ratio to the servo
loop of the same rounds, the whole walk's real-time factor and the walk's
outcome (fell, hip max error), under ``"hip_integrators"`` in the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import mujoco

from hydrobiped.joints.kernel import parse_integrator, with_hip_integrator
from hydrobiped.params import load_model
from hydrobiped.robot import walk
from hydrobiped.robot.hydraulic_hip import HydraulicHips, robot_hip_model_path
from hydrobiped.robot.model import SCENE_PATH


def one_walk(a, kind: str, hip_model) -> dict:
    """One timed walk with the hips ``kind`` (servo, hydraulic = the default
    hips, or an integrator choice)."""
    if kind == "servo":
        hip = walk.ServoHipActuator()
    elif kind == "hydraulic":
        hip = HydraulicHips(a.controller)
    else:
        hip = HydraulicHips(a.controller, model=with_hip_integrator(hip_model, kind))
    cpu_at_start = []

    def progress(f):            # called first as the loop starts: the planning's CPU time
        if not cpu_at_start:
            cpu_at_start.append(time.process_time())
    c0 = time.process_time()
    t0 = time.perf_counter()
    res = walk.run_walk(steps=a.steps, hip_actuator=hip, progress=progress)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    loop = res.wall_time_s - res.plan_time_s     # wall_time_s includes planning
    return {"wall": wall, "loop_per_step": loop / res.time.size, "plan": res.plan_time_s,
            "sim": res.sim_time_s, "fell": res.fell, "cpu": cpu,
            "cpu_loop_per_step": (c0 + cpu - cpu_at_start[0]) / res.time.size,
            "hip_max_err": max(res.hip_pitch_max_err_deg.values())}


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--controller", default="proposed",
                    choices=("baseline", "proposed", "improved"))
    ap.add_argument("--warmup", type=int, default=1,
                    help="uncounted rounds first (numba cache loads, first dispatch; default 1)")
    ap.add_argument("--hip-integrators", nargs="*", default=[], metavar="CHOICE",
                    help="also walk with these hip integrators (explicit:N, implicit:M)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()
    for c in a.hip_integrators:
        try:
            parse_integrator(c)
        except ValueError as e:
            ap.error(str(e))
    hip_model = load_model(robot_hip_model_path())

    m = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0) if m.nkey else None
    n_mj = 5000

    def plain():
        mujoco.mj_resetData(m, d)
        c0 = time.process_time()
        t0 = time.perf_counter()
        for _ in range(n_mj):
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t0) / n_mj, (time.process_time() - c0) / n_mj

    load0 = [round(x, 2) for x in os.getloadavg()]
    kinds = ["servo", "hydraulic", *a.hip_integrators]
    rows = {k: [] for k in kinds}
    mj = []
    for r in range(-a.warmup, a.repeats):        # r < 0: warm-up, not counted
        mj.append(plain())
        for kind in kinds:
            row = one_walk(a, kind, hip_model)
            if r >= 0:
                rows[kind].append(row)
        if r < 0:
            mj.pop()
        if not a.json:
            print(f"repeat {r + 1}/{a.repeats} done" + (" (warm-up)" if r < 0 else ""),
                  flush=True)

    def med(kind, key):
        return statistics.median(x[key] for x in rows[kind])

    ratio = med('hydraulic', 'loop_per_step') / med('servo', 'loop_per_step')
    per_choice = {c: {"loop_us_per_step": med(c, "loop_per_step") * 1e6,
                      "over_servo": med(c, "loop_per_step") / med("servo", "loop_per_step"),
                      "over_default_hips": (med(c, "loop_per_step")
                                            / med("hydraulic", "loop_per_step")),
                      "realtime_factor": med(c, "sim") / med(c, "wall"),
                      "cpu_loop_us_per_step": med(c, "cpu_loop_per_step") * 1e6,
                      "cpu_over_servo": (med(c, "cpu_loop_per_step")
                                         / med("servo", "cpu_loop_per_step")),
                      "cpu_over_default_hips": (med(c, "cpu_loop_per_step")
                                                / med("hydraulic", "cpu_loop_per_step")),
                      "fell": any(x["fell"] for x in rows[c]),
                      "hip_max_err_deg": rows[c][0]["hip_max_err"]}
                  for c in a.hip_integrators}
    if a.json:
        print(json.dumps({
            "steps": a.steps, "controller": a.controller, "repeats": a.repeats,
            "loadavg_before": load0, "loadavg_after": [round(x, 2) for x in os.getloadavg()],
            "mj_step_us": statistics.median(x[0] for x in mj) * 1e6,
            "cpu": {"mj_step_us": statistics.median(x[1] for x in mj) * 1e6,
                    "realtime_factor": med("hydraulic", "sim") / med("hydraulic", "cpu"),
                    "servo_realtime_factor": med("servo", "sim") / med("servo", "cpu"),
                    "hydraulic_loop_us_per_step": med("hydraulic", "cpu_loop_per_step") * 1e6,
                    "servo_loop_us_per_step": med("servo", "cpu_loop_per_step") * 1e6,
                    "hydraulic_over_servo": (med("hydraulic", "cpu_loop_per_step")
                                             / med("servo", "cpu_loop_per_step"))},
            "realtime_factor": med("hydraulic", "sim") / med("hydraulic", "wall"),
            "servo_realtime_factor": med("servo", "sim") / med("servo", "wall"),
            "hydraulic_over_servo": ratio,
            "hydraulic_loop_us_per_step": med("hydraulic", "loop_per_step") * 1e6,
            "servo_loop_us_per_step": med("servo", "loop_per_step") * 1e6,
            "plan_time_s": med("hydraulic", "plan"),
            "hip_max_err_deg": rows["hydraulic"][0]["hip_max_err"],
            "fell": any(x["fell"] for k in rows for x in rows[k]),
            "hip_integrators": per_choice}))
        return
    show(a, rows, {k: {f: med(k, f) for f in ("loop_per_step", "plan", "sim", "wall")}
                   for k in rows}, mj, ratio, per_choice, load0)


def show(a, rows, med, mj, ratio, per_choice, load0) -> None:
    """The table (medians ``med[kind][field]``)."""
    print(f"walk, {a.steps} steps, hydraulic controller {a.controller}; medians of "
          f"{a.repeats} (wall clock)")
    print(f"  plain mj_step of the robot (no control):      "
          f"{statistics.median(x[0] for x in mj) * 1e6:7.1f} us/step (CPU "
          f"{statistics.median(x[1] for x in mj) * 1e6:.1f})")
    for kind in ("servo", "hydraulic"):
        print(f"  {kind:<9} loop {med[kind]['loop_per_step'] * 1e6:7.1f} us/step, "
              f"planning {med[kind]['plan']:5.2f} s, whole walk "
              f"{med[kind]['sim'] / med[kind]['wall']:5.2f}x real time"
              f"{'  (FELL)' if any(x['fell'] for x in rows[kind]) else ''}")
    print(f"  hydraulic / servo wall time per step:         "
          f"{ratio:7.2f}")
    cpu = {k: statistics.median(x["cpu_loop_per_step"] for x in rows[k]) for k in rows}
    print(f"  CPU time per step (process_time): servo {cpu['servo'] * 1e6:.1f}, hydraulic "
          f"{cpu['hydraulic'] * 1e6:.1f} us, ratio {cpu['hydraulic'] / cpu['servo']:.2f}")
    print(f"  load average before {load0}, after {[round(x, 2) for x in os.getloadavg()]}")
    for c, v in per_choice.items():
        print(f"  hips {c:<14} loop {v['loop_us_per_step']:7.1f} us/step, / servo "
              f"{v['over_servo']:5.2f}, / default hips {v['over_default_hips']:5.2f}, whole "
              f"walk {v['realtime_factor']:5.2f}x real time, CPU / servo "
              f"{v['cpu_over_servo']:5.2f}, / default {v['cpu_over_default_hips']:5.2f}, "
              f"hip max error "
              f"{v['hip_max_err_deg']:.2f} deg{'  (FELL)' if v['fell'] else ''}")


if __name__ == "__main__":
    main()
