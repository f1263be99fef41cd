"""Stance knee at 0.30 m steps against the gait's toe-rise lead (issue 15,
item 5): a measurement, the default gait is unchanged.

    .venv/bin/python scripts/robustness_knee.py [--steps 20] [--seeds 0]

For each toe_rise_lead (s the heel starts rising before double support) and
hip: the plan's stance knee (IK), the simulated one, fell, steps.
"""
import argparse
import sys
from dataclasses import replace

sys.path.insert(0, ".")
sys.path.insert(0, "scripts")
from hydrobiped.robot import gait as gt  # noqa: E402
from hydrobiped.robot import walk as wk  # noqa: E402
from robustness_pushes import hips_for  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--seeds", type=int, nargs="*", default=[0])
    ap.add_argument("--leads", type=float, nargs="*", default=[0.15, 0.20, 0.25])
    ap.add_argument("--hips", nargs="*", default=["servo", "proposed"])
    ap.add_argument("--step-length", type=float, default=0.30)
    a = ap.parse_args()
    for lead in a.leads:
        p = replace(gt.GaitParams(steps=a.steps, step_length=a.step_length), toe_rise_lead=lead)
        for h in a.hips:
            for seed in a.seeds:
                r = wk.run_walk(params=p, hip_actuator=hips_for(h, seed, a.steps), seed=seed)
                print(f"lead {lead:.2f} s  {h:9s} seed {seed}: knee {r.knee_stance_max_flexion_deg:.2f}"
                      f" deg, fell {r.fell} ({r.fall_time_s}, {r.fall_cause}), steps "
                      f"{r.steps_completed}/{a.steps}, hip max "
                      f"{max(r.hip_pitch_max_err_deg.values()):.2f} deg", flush=True)


if __name__ == "__main__":
    main()
