"""Scaling of `hydrobiped sweep` on this machine: hydrobiped/studies/robustness.toml
(180 bench runs) on a local Ray with 1 worker, then with 2, in one process;
prints both wall times (Ray start-up included) and the ratio.

    .venv/bin/python scripts/bench_sweep.py [--samples N]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from hydrobiped.study import load_study, studies_dir
from hydrobiped.study.engine import run_study


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=20, help="robustness samples (default 20)")
    ap.add_argument("--workers", type=int, nargs=2, default=(1, 2))
    a = ap.parse_args()
    st = load_study(studies_dir() / "robustness.toml")
    st = dataclasses.replace(st, samples=a.samples)
    warm = dataclasses.replace(st, samples=1, cases=("sine-0.5",), controllers=("proposed",),
                               periods=1)
    run_study(warm, None, workers=0)         # compiled kernels in the cache before timing
    times, rows = {}, {}
    for w in a.workers:
        t0 = time.perf_counter()
        run = run_study(st, None, workers=w)
        times[w] = time.perf_counter() - t0
        rows[w] = [(r["key"], r["max_err_deg"], r["rms_err_deg"]) for r in run.rows]
        cpu = sum(r["cpu_time_s"] for r in run.rows)
        print(f"{w} worker(s): {len(run.rows)} runs in {times[w]:.1f} s; the runs' CPU time "
              f"{cpu:.1f} s = {cpu / times[w]:.2f} cores busy on average "
              f"(load average {os.getloadavg()[0]:.2f})", flush=True)
    last = run.rows
    for c in st.cases:
        cells = []
        for k in st.controllers:
            v = sorted(r["max_err_deg"] for r in last if r["case"] == c and r["controller"] == k)
            cells.append(f"{k} {float(np.median(v)):.2f}/{v[-1]:.2f}")
        print(f"  {c}: max error median/worst deg: " + ", ".join(cells))
    w1, w2 = a.workers
    same = rows[w1] == rows[w2]
    print(f"speed-up {w2} vs {w1} workers: {times[w1] / times[w2]:.2f}x "
          f"(target >= 1.7x); rows identical: {same}")


if __name__ == "__main__":
    main()
