#!/usr/bin/env python
"""Benchmark: wall time of ``hydrobiped diagnose`` on a 12 s, 1 kHz dataset.

Writes bench-like datasets with ``hydrobiped make-data`` (rig constants off
the nominal, pressure offsets, coloured noise, a finer sub-step;
bench-open-loop, the costlier scenario: five single effects, two pairs, five
rig constants; and valves-closed: three singles, two pairs), then runs
``hydrobiped diagnose --json --quiet`` ``--repeat`` times on each and prints
the wall time, the CPU time of the diagnose process and its workers, the
machine's load average, and the median wall time.  Target (issue 13): at
most 30 s on the project machine (2 cores), moonshot 10 s.  On a shared
machine the wall time follows the load: the CPU time / cores is the figure
for an idle machine.

    .venv/bin/python scripts/diagnose_speed.py [--repeat 3] [--scenario bench-open-loop]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {
    "bench-open-loop": ["--effect", "internal_leakage=1e-12"],
    "valves-closed": ["--effect", "motor_lag=0.03"],
}
BENCH = ["--noise-mpa", "0.02", "--noise-tau", "0.005", "--substep", "1.25e-5",
         "--rig", "bulk_modulus=1.05", "--rig", "valve_cda=0.97", "--rig", "pfcv_friction=1.1",
         "--rig", "poppet_mass=0.94", "--rig", "load_mass=1.02",
         "--pressure-offset", "p_a_mpa=0.03", "--pressure-offset", "p_b_mpa=-0.02"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", choices=[*CASES, "all"], default="all")
    ap.add_argument("--limit", type=float, default=30.0, help="s (default 30)")
    args = ap.parse_args()
    exe = [sys.executable, "-m", "hydrobiped.cli"]
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for sc, eff in CASES.items():
            if args.scenario not in ("all", sc):
                continue
            data = Path(tmp) / f"{sc}.csv"
            subprocess.run([*exe, "make-data", "--scenario", sc, *eff, *BENCH, "--seed", "3",
                            "--out", str(data)], check=True, stdout=subprocess.DEVNULL)
            times = []
            for i in range(args.repeat):
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                out = subprocess.run([*exe, "diagnose", str(data), "--json", "--quiet"],
                                     check=True, capture_output=True, text=True).stdout
                times.append(time.perf_counter() - t0)
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
                res = json.loads(out)
                print(f"{sc} run {i + 1}: {times[-1]:.1f} s wall, {cpu:.1f} s CPU "
                      f"({res['workers']} workers), load average {os.getloadavg()[0]:.1f}, "
                      f"cause {res['cause']}, gain {100 * res['gain']:.1f} %", flush=True)
            med = statistics.median(times)
            ok &= med <= args.limit
            print(f"{sc}: median {med:.1f} s over {len(times)} runs "
                  f"(limit {args.limit:g} s) {'OK' if med <= args.limit else 'TOO SLOW'}",
                  flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
