"""Which pushes does the walk survive?  (issue 15, item 6)

    .venv/bin/python scripts/robustness_pushes.py [--steps 8] [--hips proposed]

Pushes on the pelvis during step 3 (right foot swinging, 3.12 .. 4.02 s):
single support = mid swing (3.5 s), double support = from heel contact of
step 2 (4.02 s; double support lasts 0.06 s, so a 0.1 s push runs 40 ms
into the next single support).  Prints one row per case: fell, fall time
and cause, steps from contacts, hip error, stance knee.
"""
import argparse
import json
import sys
import time

sys.path.insert(0, ".")
from hydrobiped.robot import walk as wk  # noqa: E402
from hydrobiped.robot.disturbance import Push  # noqa: E402

CASES = {
    "none": [],
    "+40 N x SS": [Push(3.5, 40.0, 0.0, 0.1)],
    "-40 N x SS": [Push(3.5, -40.0, 0.0, 0.1)],
    "+40 N x DS": [Push(4.02, 40.0, 0.0, 0.1)],
    "-40 N x DS": [Push(4.02, -40.0, 0.0, 0.1)],
    "+30 N y SS": [Push(3.5, 0.0, 30.0, 0.1)],
    "-30 N y SS": [Push(3.5, 0.0, -30.0, 0.1)],
}


def hips_for(name, seed, steps):
    if name == "servo":
        return wk.ServoHipActuator()
    from hydrobiped.robot.hydraulic_hip import (HydraulicHips, load_robot_controller_params,
                                          robot_hip_model_path)
    from hydrobiped.params import load_model
    return HydraulicHips(name, model=load_model(robot_hip_model_path()), seed=seed,
                         controller_params=load_robot_controller_params(None),
                         n_steps=int(steps * 960) + 4000)   # as `hydrobiped walk` builds them


def report_row(hips: str, name: str, r, steps: int, t0: float) -> dict:
    """One walk's row (fall, steps from touchdowns, hip error, stance knee),
    printed as a line; shared by the robustness scripts."""
    td = sum(x["t_touch_s"] is not None for x in r.touchdowns)
    row = {"case": name, "fell": r.fell, "fall_time_s": r.fall_time_s,
           "fall_cause": r.fall_cause, "steps": r.steps_completed, "touchdowns": td,
           "hip_max_err_deg": max(r.hip_pitch_max_err_deg.values()),
           "knee_stance_deg": r.knee_stance_max_flexion_deg,
           "wall_s": time.perf_counter() - t0}
    print(f"{hips:9s} {name:12s} fell={str(r.fell):5s} t={r.fall_time_s} "
          f"cause={r.fall_cause} steps={r.steps_completed}/{steps} touchdowns={td} "
          f"hip={row['hip_max_err_deg']:.2f} deg knee={row['knee_stance_deg']:.1f} deg "
          f"({row['wall_s']:.0f} s)", flush=True)
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--hips", default="proposed")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    a = ap.parse_args()
    rows = []
    for name in a.cases:
        t0 = time.perf_counter()
        r = wk.run_walk(steps=a.steps, hip_actuator=hips_for(a.hips, a.seed, a.steps),
                        seed=a.seed, pushes=CASES[name])
        rows.append(report_row(a.hips, name, r, a.steps, t0))
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
