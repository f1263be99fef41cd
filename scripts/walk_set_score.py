"""Falls and hip errors over a 16-walk set, for gait-parameter overrides
(issue 15: the walk is chaotic, so a plan change is judged by counts over
many walks, not by one).  The set (from the lead's scratch harness): 2 and
3 steps of 0.25 m standing 4 s after (proposed; 2 steps improved), 20
steps of 0.25 m on seeds 0-2 for every controller, and 20 steps of 0.15
and 0.30 m (seed 0) for proposed and improved.  Hydraulic hips with the
shipped circuit and controller files.

    python scripts/walk_set_score.py '[{}, {"hip_accel_max": 40.0}]'

Each JSON object is a set of GaitParams overrides (SI units: rad/s^2,
m, s); one line per object: falls of 16, the proposed 20-step 0.25 m
walks' worst-hip max error (deg, the walks that did not fall), each walk's
outcome.
"""
import dataclasses
import json
import sys

import numpy as np

from hydrobiped.robot.hydraulic_hip import HydraulicHips
from hydrobiped.robot.walk import _shipped, balance_gains_for, run_walk

SET = ([("proposed", 2, 4.0, 0.25, 0), ("proposed", 3, 4.0, 0.25, 0),
        ("improved", 2, 4.0, 0.25, 0)]
       + [(c, 20, 1.5, 0.25, s) for c in ("proposed", "improved", "baseline") for s in (0, 1, 2)]
       + [("proposed", 20, 1.5, L, 0) for L in (0.15, 0.30)]
       + [("improved", 20, 1.5, L, 0) for L in (0.15, 0.30)])


def score(over: dict):
    rp = _shipped()
    falls, errs, rows = 0, [], []
    for ctrl, steps, end, L, seed in SET:
        hip = HydraulicHips(ctrl)
        g = dataclasses.replace(rp.gait, steps=steps, end_time=end, step_length=L, **over)
        r = run_walk(params=g, hip_actuator=hip, gains=balance_gains_for(hip, rp.balance),
                     seed=seed)
        falls += r.fell
        if not r.fell and steps == 20 and L == 0.25 and ctrl == "proposed":
            errs.append(max(r.hip_pitch_max_err_deg.values()))
        rows.append(f"{ctrl[:4]}{steps}/{L}/{seed}:"
                    f"{'F%.1f' % r.fall_time_s if r.fell else 'ok'}")
    return falls, errs, rows


def main():
    for over in json.loads(sys.argv[1]):
        f, e, rows = score(over)
        print(json.dumps(over), "falls", f, "of", len(SET), "proposed 0.25 m err",
              np.round(e, 2).tolist(), " ".join(rows), flush=True)


if __name__ == "__main__":
    main()
