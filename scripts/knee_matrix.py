"""Stance knee and falls over step lengths x hips x seeds (issue 15, item 5).

One JSON line per walk: the gait's ``knee_max`` (deg), step length, hips,
seed, the simulated stance knee (``WalkResult.knee_stance_max_flexion_deg``,
up to the fall if any), fall time and cause, steps counted from contacts
and the worst hip pitch error.

    .venv/bin/python scripts/knee_matrix.py [--knee-max-deg 9] [--lengths 0.30 0.25 0.15]
        [--hips servo proposed] [--seeds 0 1 2] [--steps 20]

``--knee-max-deg 180`` is the plan without the stance-knee bound.
"""
import argparse
import json
import sys
from dataclasses import replace

import numpy as np

sys.path.insert(0, "scripts")
from hydrobiped.robot import gait as gt  # noqa: E402
from hydrobiped.robot import walk as wk  # noqa: E402
from robustness_pushes import hips_for  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--knee-max-deg", type=float, default=None,
                    help="the gait's knee_max (default: the shipped value)")
    ap.add_argument("--lengths", type=float, nargs="*", default=[0.30, 0.25, 0.15])
    ap.add_argument("--hips", nargs="*", default=["servo", "proposed"])
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    ap.add_argument("--steps", type=int, default=20)
    a = ap.parse_args()
    for L in a.lengths:
        for h in a.hips:
            for seed in a.seeds:
                p = gt.GaitParams(steps=a.steps, step_length=L)
                if a.knee_max_deg is not None:
                    p = replace(p, knee_max=float(np.deg2rad(a.knee_max_deg)))
                r = wk.run_walk(params=p, hip_actuator=hips_for(h, seed, a.steps), seed=seed)
                print(json.dumps({
                    "knee_max_deg": round(float(np.rad2deg(getattr(p, "knee_max", np.pi))), 3),
                    "step_length_m": L,
                    "hips": h, "seed": seed, "knee_deg": round(r.knee_stance_max_flexion_deg, 2),
                    "fell": r.fell, "fall_time_s": r.fall_time_s, "fall_cause": r.fall_cause,
                    "steps": r.steps_completed,
                    "hip_max_err_deg": round(max(r.hip_pitch_max_err_deg.values()), 2)}),
                    flush=True)


if __name__ == "__main__":
    main()
