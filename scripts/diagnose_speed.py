#!/usr/bin/env python
"""Benchmark: wall time of ``hydrobiped diagnose`` on a 12 s, 1 kHz dataset.

Writes synthetic datasets with ``hydrobiped make-data`` (bench-open-loop, the
costlier scenario: five candidate effects; and valves-closed, three), then
runs the ``hydrobiped diagnose --json --quiet`` command ``--repeat`` times on
each and prints the times and the median.  The requirement (issue 6) is at
most 60 s on the project machine (2 shared cores).

    .venv/bin/python scripts/diagnose_speed.py [--repeat 3] [--scenario bench-open-loop]
"""

from __future__ import annotations

import argparse
import json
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", choices=[*CASES, "all"], default="all")
    ap.add_argument("--limit", type=float, default=60.0, help="s (default 60)")
    args = ap.parse_args()
    exe = [sys.executable, "-m", "hydrobiped.cli"]
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for sc, eff in CASES.items():
            if args.scenario not in ("all", sc):
                continue
            data = Path(tmp) / f"{sc}.csv"
            subprocess.run([*exe, "make-data", "--scenario", sc, *eff, "--noise-mpa", "0.02",
                            "--bulk-modulus-scale", "1.05", "--seed", "3", "--out", str(data)],
                           check=True, stdout=subprocess.DEVNULL)
            times = []
            for i in range(args.repeat):
                t0 = time.perf_counter()
                out = subprocess.run([*exe, "diagnose", str(data), "--json", "--quiet"],
                                     check=True, capture_output=True, text=True).stdout
                times.append(time.perf_counter() - t0)
                res = json.loads(out)
                print(f"{sc} run {i + 1}: {times[-1]:.1f} s, cause {res['cause']}, "
                      f"gain {100 * res['gain']:.1f} %", flush=True)
            med = statistics.median(times)
            ok &= med <= args.limit
            print(f"{sc}: median {med:.1f} s over {len(times)} runs "
                  f"(limit {args.limit:g} s) {'OK' if med <= args.limit else 'TOO SLOW'}",
                  flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
