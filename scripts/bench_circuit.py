"""Benchmark: the hips' circuit kernel alone, per 1 ms physics step (issue 16).

The left hip's motion of a short walk (``hip_integrator_accuracy.logged_motion``:
MuJoCo's angle and rate at each step start) and the drive's own logged
commands (pump speed, valves 1a / 1b) are replayed through
:func:`hydrobiped.hydraulics.circuit.advance` (prescribed motion) by one
compiled loop, so the time is the kernel's, without the Python call.  The
baseline in the same run is a compiled loop of the same shape calling a
no-op.  Times are the process's CPU time (``time.process_time``: on the
shared, loaded machine the wall clock also counts the time other processes
hold the core), medians of ``--repeats``.  Also printed: a sha256 of every step's state (pressures, poppet,
pump speed, joint) and of the flow books, so a change of the kernel's
arithmetic shows (the same hash before and after = bit-identical).

    python scripts/bench_circuit.py [--steps 3] [--choice explicit:40] [--repeats 15] [--json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import runpy
import statistics
import time
from pathlib import Path

import numpy as np
from numba import njit

from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED, NACC, NZ, Z_OM, Z_TH, advance

ACC = runpy.run_path(str(Path(__file__).resolve().parent / "hip_integrator_accuracy.py"),
                     run_name="hip_integrator_accuracy")


@njit(cache=False)
def _replay(z, U, TH, OM, P, g, dt, max_h, acc, trace):
    u = np.zeros(3)
    for k in range(TH.size):
        z[Z_TH], z[Z_OM] = TH[k], OM[k]
        u[0], u[1], u[2] = U[k, 0], U[k, 1], U[k, 2]
        advance(z, u, u, P, g, dt, max_h, MECH_PRESCRIBED, acc)
        trace[k, :] = z


@njit(cache=False)
def _noop_loop(z, U, TH, OM, P, g, dt, max_h, acc, trace):
    u = np.zeros(3)
    for k in range(TH.size):
        z[Z_TH], z[Z_OM] = TH[k], OM[k]
        u[0], u[1], u[2] = U[k, 0], U[k, 1], U[k, 2]
        acc[0] += u[0] * dt
        trace[k, :] = z


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3, help="walk steps captured (default 3)")
    ap.add_argument("--choice", default="explicit:40")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    motion = ACC["logged_motion"](a.steps)
    z0, P, g, dt, max_h, U, _, off = ACC["_replay_setup"](motion, a.choice, "proposed", 0)
    TH = np.ascontiguousarray(motion[:, 1] - off)
    OM = np.ascontiguousarray(motion[:, 2])
    U = np.ascontiguousarray(U)
    n = TH.size
    times = {"advance": [], "noop": []}
    load0 = [round(x, 2) for x in os.getloadavg()]
    for r in range(a.repeats + 1):          # round 0: compile / warm-up, not counted
        for name, fn in (("advance", _replay), ("noop", _noop_loop)):
            z, acc, trace = z0.copy(), np.zeros(NACC), np.zeros((n, NZ))
            t0 = time.process_time()
            fn(z, U, TH, OM, P, g, dt, max_h, acc, trace)
            w = (time.process_time() - t0) / n * 1e6
            if r:
                times[name].append(w)
            if name == "advance":
                h = hashlib.sha256(trace.tobytes() + acc.tobytes()).hexdigest()[:16]
    med = {k: statistics.median(v) for k, v in times.items()}
    out = {"choice": a.choice, "steps": n, "repeats": a.repeats, "loadavg_before": load0,
           "loadavg_after": [round(x, 2) for x in os.getloadavg()],
           "circuit_us_per_step": med["advance"], "noop_loop_us_per_step": med["noop"],
           "circuit_min_us_per_step": min(times["advance"]), "trace_sha256": h}
    if a.json:
        print(json.dumps(out))
        return
    print(f"circuit {a.choice}, one hip, {n} steps of 1 ms (left hip of a {a.steps}-step walk):"
          f" median {med['advance']:.2f} us/step (min {min(times['advance']):.2f}), "
          f"no-op loop {med['noop']:.3f} us/step; trace sha256 {h}; load {load0}")


if __name__ == "__main__":
    main()
