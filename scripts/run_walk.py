#!/usr/bin/env python
"""Walk the WABIAN-2R-like biped with servo hips and print the summary.

    python scripts/run_walk.py --steps 20 --step-length 0.25 --step-time 0.96
"""
import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hydrobiped import walk  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--step-length", type=float, default=0.25, help="m")
    ap.add_argument("--step-time", type=float, default=0.96, help="s per step")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    ap.add_argument("--degraded-hip", action="store_true",
                    help="lagging weak hip servo (kp 400, kd 20, 140 Nm, 8 ms delay)")
    a = ap.parse_args(argv)
    res = walk.run_walk(steps=a.steps, step_length=a.step_length,
                        step_time=a.step_time, seed=a.seed,
                        hip_actuator=(walk.DelayedServoHipActuator()
                                      if a.degraded_hip else None))
    s = res.summary()
    if a.json:
        print(json.dumps(s, indent=2, default=float))
    else:
        for k, v in s.items():
            if isinstance(v, float):
                v = f"{v:.4g}"
            elif isinstance(v, dict):
                v = {kk: round(vv, 3) for kk, vv in v.items()}
            print(f"{k:36s} {v}")
    return 1 if res.fell else 0


if __name__ == "__main__":
    sys.exit(main())
