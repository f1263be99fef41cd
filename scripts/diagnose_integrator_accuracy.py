#!/usr/bin/env python
"""How far the cheap implicit scheme (used by diagnose for the start scans
and shorter horizons, ``fit.COARSE_CHEAP``) is from the explicit one.

For bench-like test cases (tests/test_diagnose_bench.py) it replays the
data's inputs with the true effects switched on, with the fitter's explicit
25 us scheme, the implicit 1 ms one and the data's own finer explicit
6.25 us one, and prints the per-channel RMS differences (file units: MPa,
deg) and the CPU time of a replay, next to the noise the case carries.

    .venv/bin/python scripts/diagnose_integrator_accuracy.py [--cases 3,12,15,16]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_diagnose_bench import CASES, FINE_SUBSTEP, IDS, bench_case  # noqa: E402

from hydrobiped.hydraulics.circuit import with_integrator  # noqa: E402
from hydrobiped.ident.effects import apply_effect  # noqa: E402
from hydrobiped.ident.fit import CHANNELS, sim_columns  # noqa: E402
from hydrobiped.ident.replay import replay  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="3,12,15,16")
    args = ap.parse_args()
    for i in (int(a) for a in args.cases.split(",")):
        sc, eff = CASES[i]
        ds, truth, _, _, m = bench_case(IDS[i], sc, eff)
        for name, v in truth.items():
            m = apply_effect(m, name, v)
        chans = [c for c in CHANNELS if c in ds.columns]

        def sim(mm):
            replay(ds, mm)
            t0 = time.process_time()
            out = sim_columns(replay(ds, mm), chans, mm)
            return out, time.process_time() - t0

        exp, t_exp = sim(m)
        imp, t_imp = sim(with_integrator(m, "implicit"))
        fine, _ = sim(m.replace(**{"integration.max_substep": FINE_SUBSTEP}))

        def rms(d):
            return ", ".join(f"{c} {np.sqrt(np.mean(d[:, j] ** 2)):.4f}"
                             for j, c in enumerate(chans))

        print(f"{IDS[i]} (replay {t_exp:.3f} s CPU explicit, {t_imp:.3f} s implicit, "
              f"{t_exp / t_imp:.2f}x)")
        print(f"  implicit 1 ms - explicit 25 us: {rms(imp - exp)}")
        print(f"  explicit 25 us - explicit {FINE_SUBSTEP * 1e6:.2f} us (the data's): "
              f"{rms(exp - fine)}")
        print(f"  implicit 1 ms - explicit {FINE_SUBSTEP * 1e6:.2f} us: {rms(imp - fine)}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
