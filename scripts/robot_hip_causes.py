"""What the robot's hydraulic hips miss, and why (docs/control.md, "The robot's
hips", measured causes).  Prints, for a 6-step 0.25 m walk, seed 0, with 3 s
standing after the last step:

* the plan's hip-pitch demand: peak rate and acceleration, against the
  acceleration the slew-limited drive can give the joint (cap side);
* hip max error while walking and while standing (from 1 s after the last
  step), for the servo hips, the proposed hips, the proposed hips on an ideal
  PFCV, and the proposed hips with ``pressure_mode.rest_hold`` = 0.05 s.

    python scripts/robot_hip_causes.py [--steps N]
"""
import argparse
import dataclasses

import numpy as np

from hydrobiped.control.experiments import ideal_pfcv
from hydrobiped.params import load_model
from hydrobiped.robot.hydraulic_hip import (HydraulicHips, load_robot_controller_params,
                                           robot_hip_model_path)
from hydrobiped.robot.walk import _shipped, run_walk


def errors(r, steps, g):
    """(walking max |error| deg per hip, standing max |error| deg per hip)."""
    t, e = r.time, np.degrees(r.hip_actual - r.hip_demand)
    t_end = g.start_time + steps * g.step_time
    walk = (t > r.score_start_s) & (t < t_end)
    stand = t > t_end + 1.0
    return np.abs(e[walk]).max(axis=0), np.abs(e[stand]).max(axis=0) if stand.any() else None


def drive_acceleration_limit(model, cparams, dxdth: float) -> float:
    """Joint acceleration (rad/s^2) of the cap-side flow ramp at the drive's slew."""
    q_dot = cparams.drive.max_slew * model.pump.displacement / 60.0     # m^3/s^2
    return q_dot / model.cylinder.cap_area / abs(dxdth)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=6)
    a = ap.parse_args()
    rp = _shipped()
    g = dataclasses.replace(rp.gait, steps=a.steps, end_time=3.0)
    model = load_model(robot_hip_model_path())
    cp = load_robot_controller_params()
    cases = {"servo": None, "proposed": HydraulicHips("proposed"),
             "proposed, ideal PFCV": HydraulicHips("proposed", model=ideal_pfcv(model),
                                                  controller_model=ideal_pfcv(model)),
             "proposed, rest_hold 0.05 s": HydraulicHips("proposed", controller_params=cp.replace(
                 **{"pressure_mode.rest_hold": 0.05}))}
    for name, hips in cases.items():
        r = run_walk(params=g, hip_actuator=hips, seed=0)
        w, s = errors(r, a.steps, g)
        if name == "servo":
            h = r.hip_demand
            rate = np.abs(np.diff(h, axis=0)).max() / 1e-3
            acc = np.abs(np.diff(h, 2, axis=0)).max() / 1e-6
            lever = HydraulicHips("proposed").lever_arm(0.0)
            print(f"plan hip demand: peak rate {np.degrees(rate):.0f} deg/s, peak acceleration "
                  f"{acc:.0f} rad/s^2; the drive's slew gives at most "
                  f"{drive_acceleration_limit(model, cp, lever):.0f} rad/s^2 (cap side, "
                  f"lever {abs(lever) * 1e3:.1f} mm at 0 deg)")
        stand = "-" if s is None else f"{s[0]:.2f} / {s[1]:.2f}"
        print(f"{name:28s} fell={r.fell!s:5s} walking max error {w[0]:.2f} / {w[1]:.2f} deg, "
              f"standing {stand} deg")


if __name__ == "__main__":
    main()
