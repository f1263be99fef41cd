"""Hash of bench traces: shows that a refactor of the circuit kernel keeps
its arithmetic bit-identical (issue 10).

Runs the compiled bench loop on the valves-closed pattern, on an open-loop
pendulum run with valves open, in prescribed motion and with each effect on,
and prints one sha256 over the traces and accumulators of all of them (and
one per run).  Same code -> same hash; any change in the arithmetic of the
explicit path changes it.

    python scripts/trace_hash.py [--model FILE] [--integrator explicit|implicit]
"""

from __future__ import annotations

import argparse
import hashlib

import numpy as np

from hydrobiped.hydraulics.openloop import simulate, static_state, valves_closed_inputs
from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED
from hydrobiped.params import load_model


def runs(model):
    t, u = valves_closed_inputs(duration=4.0)
    yield "valves_closed", simulate(model, t, u)
    t = np.arange(0.0, 3.0 + 1e-9, 1e-3)
    u = np.zeros((t.size, 3))
    u[:, 0] = 900.0 * np.sin(2 * np.pi * 0.7 * t) + 300.0 * np.sin(2 * np.pi * 2.3 * t)
    u[:, 1:] = 1.0
    yield "bench_open", simulate(model, t, u, static_state(model))
    z0 = static_state(model)
    z0[8] = 0.5
    yield "prescribed", simulate(model, t, u, z0, mode=MECH_PRESCRIBED)
    for k, v in (("internal_leakage", 2e-12), ("pump_leakage", 1e-12), ("entrained_air", 0.01),
                 ("motor_lag", 0.03), ("cylinder_friction_coulomb", 40.0)):
        m = model.replace(**{f"effects.{k}": v})
        yield k, simulate(m, t, u, static_state(m))


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", help="model file")
    ap.add_argument("--integrator", choices=("explicit", "implicit"), default=None)
    a = ap.parse_args()
    model = load_model(a.model)
    if a.integrator is not None:
        from hydrobiped.hydraulics.circuit import with_integrator
        model = with_integrator(model, a.integrator)
    total = hashlib.sha256()
    for name, tr in runs(model):
        h = hashlib.sha256(tr.data.tobytes() + tr.acc.tobytes()).hexdigest()
        total.update(h.encode())
        print(f"{name:<28} {h[:16]}")
    print(f"all {total.hexdigest()}")


if __name__ == "__main__":
    main()
