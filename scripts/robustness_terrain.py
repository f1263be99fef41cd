"""Does the walk survive a slope and a step?  (issue 15, items 3 and 6)

    .venv/bin/python scripts/robustness_terrain.py [--steps 8] [--hips proposed]

Walks (seed 0, 0.25 m steps) on +-3 deg of slope (from the first footstep
on) and on a +-2 cm step (at the fourth footstep's heel, terrain.py) and
prints fell / cause / touchdowns / steps within 5 cm / hip error / knee.
"""
import argparse
import json
import sys
import time

sys.path.insert(0, ".")
from hydrobiped.robot import walk as wk  # noqa: E402
from hydrobiped.robot.terrain import Terrain  # noqa: E402

sys.path.insert(0, "scripts")
from robustness_pushes import hips_for, report_row  # noqa: E402

CASES = {"flat": (0.0, 0.0), "+3 deg": (3.0, 0.0), "-3 deg": (-3.0, 0.0),
         "+2 cm step": (0.0, 0.02), "-2 cm step": (0.0, -0.02)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--hips", default="proposed")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    a = ap.parse_args()
    rows = []
    for name in a.cases:
        slope, step = CASES[name]
        t0 = time.perf_counter()
        ter = None if slope == step == 0.0 else Terrain.for_walk(slope, step, 0.25)
        r = wk.run_walk(steps=a.steps, hip_actuator=hips_for(a.hips, 0, a.steps), terrain=ter)
        rows.append(report_row(a.hips, name, r, a.steps, t0))
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
