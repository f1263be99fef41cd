"""Benchmark: planning a walk without the plan cache (issue 16: < 0.3 s for 20 steps).

Times ``walk.plan_walk`` (robot, gait plan, the whole-body IK's passes, the
1 kHz references) with ``HYDROBIPED_PLAN_CACHE=off``, for this tree and for
a base tree (another git revision, exported with ``git archive`` into a
temporary directory), each in its own process, interleaved base / new /
base / new, so both see the same machine load.  Each process plans once to
warm the numba cache and imports, then ``--repeats`` times; the medians and
the base / new ratio are printed, with the load average.  The two plans'
largest joint difference (rad) is printed too.

    python scripts/bench_plan.py [--base REV] [--steps 20] [--step-length 0.25]
                                 [--repeats 5] [--rounds 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, os, sys, time
import numpy as np
os.environ["HYDROBIPED_PLAN_CACHE"] = "off"
from hydrobiped.robot import walk
from hydrobiped.robot.parameters import load_robot_params
from dataclasses import replace
import hydrobiped
assert hydrobiped.__file__.startswith(sys.argv[5]), (hydrobiped.__file__, sys.argv[5])
rp = load_robot_params()
params = replace(rp.gait, steps=int(sys.argv[1]), step_length=float(sys.argv[2]))
wp = walk.plan_walk(params, rp.balance)              # warm-up (numba cache, imports)
ts = []
for _ in range(int(sys.argv[3])):
    t0 = time.perf_counter()
    wp = walk.plan_walk(params, rp.balance)
    ts.append(time.perf_counter() - t0)
np.save(sys.argv[4], wp.ikres.q)
print(json.dumps(ts))
"""


def _run(src: Path, a, out: str) -> list[float]:
    """The child in ``src``'s tree: PYTHONPATH first, run from a directory
    that holds no package (``python -c`` puts the working directory first)."""
    env = dict(os.environ, PYTHONPATH=str(src), HYDROBIPED_PLAN_CACHE="off")
    r = subprocess.run([sys.executable, "-c", _CHILD, str(a.steps), str(a.step_length),
                        str(a.repeats), out, str(src)], env=env, capture_output=True,
                       text=True, check=True, cwd=str(Path(out).parent))
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", default="main", help="git revision of the base tree")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--step-length", type=float, default=0.25)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()
    import numpy as np
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", a.base], check=True,
                         capture_output=True, text=True).stdout.strip()
    # the base tree is kept (keyed by its commit) so that its numba cache
    # stays warm between runs of this script
    base = Path(tempfile.gettempdir()) / f"hydrobiped-bench-base-{rev[:12]}"
    if not (base / "hydrobiped").is_dir():
        base.mkdir(parents=True, exist_ok=True)
        arch = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                              capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=arch, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        times = {"base": [], "new": []}
        qs = {}
        for _ in range(a.rounds):
            for name, src in (("base", base), ("new", ROOT)):
                out = str(Path(tmp) / f"{name}.npy")
                times[name] += _run(src, a, out)
                qs[name] = np.load(out)
    med = {k: statistics.median(v) for k, v in times.items()}
    res = {"steps": a.steps, "step_length_m": a.step_length, "base_rev": rev[:12],
           "runs_each": len(times["new"]), "base_plan_s": med["base"], "new_plan_s": med["new"],
           "base_over_new": med["base"] / med["new"],
           "max_abs_dq_rad": float(np.abs(qs["new"][:, 7:] - qs["base"][:, 7:]).max()),
           "load_average": os.getloadavg()[0]}
    if a.json:
        print(json.dumps(res))
        return
    print(f"plan_walk, {a.steps} steps of {a.step_length} m, cache off, medians of "
          f"{res['runs_each']} (load average {res['load_average']:.1f})")
    print(f"  base ({a.base}): {med['base']:.3f} s")
    print(f"  new:        {med['new']:.3f} s")
    print(f"  base / new: {res['base_over_new']:.2f}x")
    print(f"  joint trajectories, max |dq| new - base: {res['max_abs_dq_rad']:.2e} rad")


if __name__ == "__main__":
    main()
