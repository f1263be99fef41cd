"""Benchmark: speed of the walking simulation (issue 4).

Measured in one run, medians of ``--repeats``:

* full walk (planning + simulation) with both hydraulic hips, as simulated
  time / wall time (the real-time factor);
* wall time per physics step of the walk loop with hydraulic hips against
  the same walk with electric position servos on the hip pitch joints (the
  cost ratio of the hydraulic actuation, target <= 2.0);
* baseline: plain ``mj_step`` of the same MJCF with no control (us/step).

    python scripts/bench_walk.py [--steps 20] [--repeats 3] [--controller proposed] [--json]

``--json`` prints one JSON object (realtime_factor: the hydraulic whole walk
incl. planning; hydraulic_over_servo: the per-step loop cost ratio; the
planning and per-step times) instead of the table.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco

from hydrobiped.robot import walk
from hydrobiped.robot.hydraulic_hip import HydraulicHips
from hydrobiped.robot.model import SCENE_PATH


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--controller", default="proposed",
                    choices=("baseline", "proposed", "improved"))
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()

    m = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0) if m.nkey else None
    n_mj = 5000

    def plain():
        mujoco.mj_resetData(m, d)
        t0 = time.perf_counter()
        for _ in range(n_mj):
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t0) / n_mj

    rows = {"servo": [], "hydraulic": []}
    mj = []
    for r in range(a.repeats):
        mj.append(plain())
        for kind in ("servo", "hydraulic"):
            hip = walk.ServoHipActuator() if kind == "servo" else HydraulicHips(a.controller)
            t0 = time.perf_counter()
            res = walk.run_walk(steps=a.steps, hip_actuator=hip)
            wall = time.perf_counter() - t0
            loop = res.wall_time_s - res.plan_time_s     # wall_time_s includes planning
            rows[kind].append({"wall": wall, "loop_per_step": loop / res.time.size,
                               "plan": res.plan_time_s, "sim": res.sim_time_s,
                               "fell": res.fell})
        if not a.json:
            print(f"repeat {r + 1}/{a.repeats} done", flush=True)

    def med(kind, key):
        return statistics.median(x[key] for x in rows[kind])

    ratio = med('hydraulic', 'loop_per_step') / med('servo', 'loop_per_step')
    if a.json:
        print(json.dumps({
            "steps": a.steps, "controller": a.controller, "repeats": a.repeats,
            "mj_step_us": statistics.median(mj) * 1e6,
            "realtime_factor": med("hydraulic", "sim") / med("hydraulic", "wall"),
            "servo_realtime_factor": med("servo", "sim") / med("servo", "wall"),
            "hydraulic_over_servo": ratio,
            "hydraulic_loop_us_per_step": med("hydraulic", "loop_per_step") * 1e6,
            "servo_loop_us_per_step": med("servo", "loop_per_step") * 1e6,
            "plan_time_s": med("hydraulic", "plan"),
            "fell": any(x["fell"] for k in rows for x in rows[k])}))
        return
    print(f"walk, {a.steps} steps, hydraulic controller {a.controller}; medians of "
          f"{a.repeats} (wall clock)")
    print(f"  plain mj_step of the robot (no control):      {statistics.median(mj) * 1e6:7.1f} us/step")
    for kind in ("servo", "hydraulic"):
        print(f"  {kind:<9} loop {med(kind, 'loop_per_step') * 1e6:7.1f} us/step, "
              f"planning {med(kind, 'plan'):5.2f} s, whole walk "
              f"{med(kind, 'sim') / med(kind, 'wall'):5.2f}x real time"
              f"{'  (FELL)' if any(x['fell'] for x in rows[kind]) else ''}")
    print(f"  hydraulic / servo wall time per step:         "
          f"{ratio:7.2f}")


if __name__ == "__main__":
    main()
