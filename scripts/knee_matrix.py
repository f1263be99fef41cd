"""knee/fall over step lengths x hips x seeds for a knee_max value"""
import os, sys, json, time
sys.path.insert(0, "scripts")
from dataclasses import replace
import numpy as np
from hydrobiped.robot import gait as gt, walk as wk
from robustness_pushes import hips_for
km = float(sys.argv[1]); Ls = [float(x) for x in sys.argv[2].split(",")]
hips = sys.argv[3].split(","); seeds = [int(x) for x in sys.argv[4].split(",")]
steps = int(sys.argv[5]) if len(sys.argv) > 5 else 20
for L in Ls:
    for h in hips:
        for seed in seeds:
            p = replace(gt.GaitParams(steps=steps, step_length=L), knee_max=np.deg2rad(km))
            t = time.perf_counter()
            r = wk.run_walk(params=p, hip_actuator=hips_for(h, seed, steps), seed=seed)
            print(json.dumps({"knee_max_deg": km, "L": L, "hips": h, "seed": seed,
                              "knee": round(r.knee_stance_max_flexion_deg, 2), "fell": r.fell,
                              "fall_t": r.fall_time_s, "cause": r.fall_cause, "steps": r.steps_completed,
                              "hip_err": round(max(r.hip_pitch_max_err_deg.values()), 2),
                              "wall": round(time.perf_counter() - t, 1)}), flush=True)
