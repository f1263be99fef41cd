#!/usr/bin/env python
"""Benchmark: wall time of ``hydrobiped diagnose`` on a 12 s, 1 kHz dataset.

Writes bench-like datasets with ``hydrobiped make-data`` (rig constants off
the nominal, pressure offsets, coloured noise, a finer sub-step;
bench-open-loop, the costlier scenario: five single effects, three or four
pairs, five rig constants; and valves-closed: three singles, two pairs), then runs
``hydrobiped diagnose --json --quiet`` ``--repeat`` times on each and prints
the wall time, the CPU time of the diagnose process and its workers, the
machine's load average, and the medians.  Target (issue 13): at most 30 s on
the project machine (2 cores), moonshot 10 s.  On a shared machine the wall
time follows the load: the CPU time / cores is the figure for an idle
machine.

Baseline measured in the same run (``--baseline-repeat`` times, default 1):
the same diagnosis (the same pair search) without the speed measures of
issue 13's second round: the model's own (explicit) integrator everywhere,
``JAC_CHEAP = COARSE_CHEAP = False`` (no cheaper implicit scheme for the
start scans and the shorter horizons), and no early rejection of pairs
(``REJECT_FLOOR = 0``); and the CPU
time of one plain replay of the 12 s dataset (the unit every fit is made
of); the script prints the ratios.

    .venv/bin/python scripts/diagnose_speed.py [--repeat 3] [--scenario bench-open-loop]
        [--integrator implicit]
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


BASELINE = """
import json, sys
from hydrobiped.ident import fit as diagnose_fit
from hydrobiped.ident.dataset import read_dataset
from hydrobiped.ident.diagnose import diagnose
from hydrobiped.params import load_model
from hydrobiped.ident import search as diagnose_search
diagnose_fit.JAC_CHEAP = diagnose_fit.COARSE_CHEAP = False
diagnose_search.REJECT_FLOOR = 0.0
d = diagnose(read_dataset(sys.argv[1]), load_model())
print(json.dumps({"cause": d.cause, "gain": d.gain, "workers": d.workers,
                  "parameters": d.best.params}))
"""
REPLAY = """
import sys, time
from hydrobiped.ident.dataset import read_dataset
from hydrobiped.params import load_model
from hydrobiped.ident.replay import replay
ds, m = read_dataset(sys.argv[1]), load_model()
replay(ds, m)
ts = []
for _ in range(5):
    t0 = time.process_time()
    replay(ds, m)
    ts.append(time.process_time() - t0)
print(sorted(ts)[2])
"""


def timed_run(cmd: list[str], label: str) -> tuple[float, float, dict]:
    """Run a diagnosis command; wall s, CPU s (it and its workers), its JSON."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    res = json.loads(out.strip().splitlines()[-1] if label == "baseline" else out)
    print(f"  {label}: {wall:.1f} s wall, {cpu:.1f} s CPU ({res['workers']} workers), "
          f"load average {os.getloadavg()[0]:.1f}, cause {res['cause']}, "
          f"gain {100 * res['gain']:.1f} %, "
          + ", ".join(f"{k} {v:.4g}" for k, v in res["parameters"].items()), flush=True)
    return wall, cpu, res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", choices=[*CASES, "all"], default="all")
    ap.add_argument("--baseline-repeat", type=int, default=1)
    ap.add_argument("--limit", type=float, default=30.0, help="s (default 30)")
    ap.add_argument("--integrator", choices=["explicit", "implicit"], default="explicit",
                    help="diagnose --integrator for the timed runs (the baseline: explicit)")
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
            unit = float(subprocess.run([sys.executable, "-c", REPLAY, str(data)], check=True,
                                        capture_output=True, text=True).stdout)
            print(f"{sc}: one replay of the 12 s dataset {unit:.3f} s CPU", flush=True)
            runs = [timed_run([*exe, "diagnose", str(data), "--json", "--quiet", "--integrator",
                               args.integrator], f"run {i + 1}")
                    for i in range(args.repeat)]
            base = [timed_run([sys.executable, "-c", BASELINE, str(data)], "baseline")
                    for _ in range(args.baseline_repeat)]
            med = statistics.median(w for w, _, _ in runs)
            cpu = statistics.median(c for _, c, _ in runs)
            bcpu = statistics.median(c for _, c, _ in base) if base else float("nan")
            bwall = statistics.median(w for w, _, _ in base) if base else float("nan")
            ok &= med <= args.limit
            print(f"{sc}: median {med:.1f} s wall, {cpu:.1f} s CPU ({cpu / unit:.0f} replays) "
                  f"over {len(runs)} runs; baseline {bwall:.1f} s wall, {bcpu:.1f} s CPU "
                  f"({bcpu / unit:.0f} replays); CPU ratio {cpu / bcpu:.2f}, wall ratio "
                  f"{med / bwall:.2f} (limit {args.limit:g} s) "
                  f"{'OK' if med <= args.limit else 'TOO SLOW'}", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
