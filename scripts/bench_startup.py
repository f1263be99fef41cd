"""Benchmark: whole-process wall time of the command line (issue 16, items 3-4).

Runs each case as a fresh process, round-robin (so a burst of load on the
shared machine hits every case alike), ``--repeats`` times after one
uncounted warm-up round (fills the numba cache, the plan cache and the OS
file cache), and prints medians of the wall time and of the CPU time (user
+ sys of the child: less sensitive to the load of the shared machine), the
ratios between cases and the load average before and after:

* ``import``: ``python -c "import hydrobiped"``
* ``help``: ``hydrobiped --help``
* ``walk1``: ``hydrobiped walk --steps 1 --no-record``
* ``walk20``: ``hydrobiped walk --steps 20 --no-record`` (its real-time factor
  is simulated time / process wall time, the issue's target >= 8x)
* ``walk20rec``: ``hydrobiped walk --steps 20 --record FILE`` (recording
  overhead = walk20rec / walk20 - 1, target <= 10 %), as a user runs it:
  ``HYDROBIPED_RECORD_HELPER`` unset, i.e. ``auto`` (record/background.py:
  a helper process when a core is likely free, else in-process)
* ``walk20rec_helper`` / ``walk20rec_inproc``: the same with
  ``HYDROBIPED_RECORD_HELPER=on`` (always the helper process, which imports
  rerun during the walk) / ``off`` (in the walk's own process, the path
  before the helper): both measured in the same rounds

``--cold`` adds ``walk20cold``: ``walk --steps 20 --no-record`` with the plan
cache switched off (``HYDROBIPED_PLAN_CACHE=off``), i.e. a first run of new
walk parameters.  ``--baseline DIR`` runs every case against the package
in DIR too (e.g. an unpacked ``git archive main``), interleaved with the
installed one in the same rounds: a baseline measured in the same run, with
the same interpreter and libraries.

    python scripts/bench_startup.py [--repeats 5] [--cold] [--json] [--baseline DIR]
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


def cases(tmp: Path, cold: bool) -> dict[str, tuple[list[str], dict]]:
    exe = Path(sys.executable)
    script = exe.parent / "hydrobiped"
    cli = [str(script)] if script.exists() else [str(exe), "-m", "hydrobiped.cli"]
    walk = [*cli, "walk", "--quiet", "--json"]
    out = {
        "import": ([str(exe), "-c", "import hydrobiped"], {}),
        "help": ([*cli, "--help"], {}),
        "walk1": ([*walk, "--steps", "1", "--no-record"], {}),
        "walk20": ([*walk, "--steps", "20", "--no-record"], {}),
        "walk20rec": ([*walk, "--steps", "20", "--record", str(tmp / "walk.rrd")], {}),
        "walk20rec_helper": ([*walk, "--steps", "20", "--record", str(tmp / "walk1.rrd")],
                             {"HYDROBIPED_RECORD_HELPER": "on"}),
        "walk20rec_inproc": ([*walk, "--steps", "20", "--record", str(tmp / "walk2.rrd")],
                             {"HYDROBIPED_RECORD_HELPER": "off"}),
    }
    if cold:
        out["walk20cold"] = ([*walk, "--steps", "20", "--no-record"],
                             {"HYDROBIPED_PLAN_CACHE": "off"})
    return out


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_once(argv: list[str], env_extra: dict, pythonpath: str | None):
    env = dict(os.environ, **env_extra)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    c0, t0 = _children_cpu(), time.perf_counter()
    p = subprocess.run(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, check=False)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if p.returncode != 0:
        sys.exit(f"bench_startup: {' '.join(argv)} failed ({p.returncode}): "
                 f"{p.stderr.strip().splitlines()[-1:]}")
    info = {}
    if "--json" in argv:
        info = json.loads(p.stdout)
    return wall, cpu, info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cold", action="store_true", help="also walk 20 steps without plan cache")
    ap.add_argument("--only", nargs="*", help="run only these cases")
    ap.add_argument("--baseline", metavar="DIR",
                    help="also measure the package in DIR (interleaved, same rounds) and "
                         "print the ratios installed / baseline")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()
    pkgs = {"installed": None, **({"baseline": a.baseline} if a.baseline else {})}
    with tempfile.TemporaryDirectory() as td:
        todo = cases(Path(td), a.cold)
        if a.only:
            todo = {k: v for k, v in todo.items() if k in a.only}
        load0 = os.getloadavg()
        walls = {p: {k: [] for k in todo} for p in pkgs}
        cpus = {p: {k: [] for k in todo} for p in pkgs}
        sim = {}
        for r in range(a.repeats + 1):           # round 0: warm-up, not counted
            for k, (argv, env) in todo.items():
                for p, path in pkgs.items():
                    w, c, info = run_once(argv, env, path)
                    if r:
                        walls[p][k].append(w)
                        cpus[p][k].append(c)
                    if "sim_time_s" in info:
                        sim[k] = info["sim_time_s"]
            if not a.json:
                print(f"round {r}/{a.repeats} done" + (" (warm-up)" if r == 0 else ""),
                      file=sys.stderr, flush=True)
        load1 = os.getloadavg()
    out = {"repeats": a.repeats, "baseline": a.baseline,
           "loadavg_before": [round(x, 2) for x in load0],
           "loadavg_after": [round(x, 2) for x in load1],
           **{p: summary(walls[p], cpus[p], sim) for p in pkgs}}
    if a.baseline:
        out["installed_over_baseline"] = {
            k: round(out["installed"]["median_s"][k] / out["baseline"]["median_s"][k], 3)
            for k in todo}
    if a.json:
        print(json.dumps(out))
        return
    for p in pkgs:
        show(p, pkgs[p], out[p], a.repeats)
    if a.baseline:
        print("  installed / baseline (wall medians): " + ", ".join(
            f"{k} {v}" for k, v in out["installed_over_baseline"].items()))
    print(f"  load average before {out['loadavg_before']}, after {out['loadavg_after']}")


def summary(walls: dict, cpus: dict, sim: dict) -> dict:
    med = {k: statistics.median(v) for k, v in walls.items()}
    cmed = {k: statistics.median(v) for k, v in cpus.items()}
    out = {"median_s": {k: round(v, 3) for k, v in med.items()},
           "min_s": {k: round(min(v), 3) for k, v in walls.items()},
           "max_s": {k: round(max(v), 3) for k, v in walls.items()},
           "cpu_median_s": {k: round(v, 3) for k, v in cmed.items()},
           "ratios": {}}
    R = out["ratios"]
    for k in ("walk20", "walk20rec", "walk20cold"):
        if k in med and k in sim:
            R[f"{k}_realtime_factor"] = round(sim[k] / med[k], 2)
    for k in ("walk20rec", "walk20rec_helper", "walk20rec_inproc"):
        if k in med and "walk20" in med:
            tag = k.replace("walk20rec", "recording_overhead")
            R[tag] = round(med[k] / med["walk20"] - 1.0, 3)
            R[tag + "_cpu"] = round(cmed[k] / cmed["walk20"] - 1.0, 3)
    if "walk20" in med and "walk1" in med:
        R["walk20_over_walk1"] = round(med["walk20"] / med["walk1"], 2)
    if "walk1" in med and "import" in med:
        R["walk1_over_import"] = round(med["walk1"] / med["import"], 2)
    return out


def show(name: str, path, s: dict, repeats: int) -> None:
    print(f"{name} ({path or 'the installed package'}): process wall time, medians of "
          f"{repeats} (min .. max; CPU time user+sys)")
    for k, v in s["median_s"].items():
        print(f"  {k:<11} {v:7.3f} s   ({s['min_s'][k]:.3f} .. {s['max_s'][k]:.3f}; "
              f"CPU {s['cpu_median_s'][k]:.3f} s)")
    for k, v in s["ratios"].items():
        print(f"  {k:<28} {v}")
    for k in ("walk20rec", "walk20rec_helper", "walk20rec_inproc"):
        if k in s["median_s"] and "walk20" in s["median_s"]:
            print(f"  recording overhead ({k}): "
                  f"{100 * (s['median_s'][k] / s['median_s']['walk20'] - 1):.1f} % wall "
                  f"({s['median_s'][k]:.3f} s against walk20 {s['median_s']['walk20']:.3f} s, "
                  f"medians of {repeats}, same rounds), "
                  f"{100 * (s['cpu_median_s'][k] / s['cpu_median_s']['walk20'] - 1):.1f} % CPU")


if __name__ == "__main__":
    main()
