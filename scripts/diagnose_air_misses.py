#!/usr/bin/env python
"""Why the entrained-air cases with valves open were missed (issue 13).

For each bench-like test case with entrained air and valves open
(tests/test_diagnose_bench.py: 12, 16, 18, 19; 16 and 18 are named right
since the pair-search fixes, 12 and 19 remain misses) this runs the diagnosis as
the test does, then an *oracle* fit of the true candidate started at the
truth (true effect values, true rig factors) on the same problem (same
windows, channels, held nuisances), with a larger evaluation budget.  It
prints, for the true candidate, the training RSS and the validation BIC
(whitened with the diagnosis's own noise model) of the search's fit and of
the oracle's, and the winner's.

Reading: an oracle with a clearly lower training RSS *and* a validation BIC
that would have won means the search missed the optimum (a search defect);
an oracle that lands where the search did, or whose BIC still does not beat
the winner by the margin, means the data do not tell the truth from the
winner (not identifiable in that scenario).  The truth is used here only for
this diagnosis of the method, never by the method itself.

    .venv/bin/python scripts/diagnose_air_misses.py [--cases 12,16,18,19] [--nfev 40]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_diagnose_bench import CASES, IDS, bench_case  # noqa: E402

from hydrobiped.ident.calibration import NUISANCES  # noqa: E402
from hydrobiped.ident.diagnose import _setup, diagnose  # noqa: E402
from hydrobiped.ident.fit import (Candidate, FitProblem, criterion, fill,  # noqa: E402
                                     final_lsq, score)
from hydrobiped.ident.noise_model import NoiseModel, white_noise_model  # noqa: E402


def oracle(ds, m, d, effects, truth, rig, nfev: int):
    """The true candidate fitted from the truth on the diagnosis's problem."""
    chans, noise, scenario, dt, dec, n_train, n_val = _setup(ds, m, None)
    active = [nu for nu in NUISANCES if scenario in nu.scenarios and nu.name not in d.held]
    prob = FitProblem(ds, m, chans, [noise[c] for c in chans], n_train, n_val, dec, active,
                      white_noise_model(len(chans)))
    nm = NoiseModel(np.array([d.noise_model[c]["ar"] for c in chans]),
                    np.array([d.noise_model[c]["innovation_sd"] for c in chans]))
    eff = tuple(sorted(effects))
    vals = {p: v for e in truth.values() for p, v in e.items()}
    x_true = prob.x_from(eff, rig, vals)
    r0 = prob.resid(eff, x_true)
    res = final_lsq(prob, eff, x_true, nfev, refresh=0)
    c = score(prob, fill(prob, Candidate(eff), res))
    return float(r0 @ r0), c, criterion(c, nm)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="12,16,18,19")
    ap.add_argument("--nfev", type=int, default=40)
    args = ap.parse_args()
    for i in (int(s) for s in args.cases.split(",")):
        (sc, effects), cid = CASES[i], IDS[i]
        ds, truth, rig, _, m = bench_case(cid, sc, effects)
        d = diagnose(ds, m)
        want = "+".join(sorted(effects))
        print(f"\n{cid}: truth {truth}, K x{rig['bulk_modulus']:.4f}; named {d.cause} "
              f"(held {d.held or '-'})")
        for c in d.ranking:
            print(f"  search {c.effect:38s} BIC {c.criterion:9.1f}  train RSS {c.train_rss:11.1f}"
                  f"  K x{c.bulk_scale:.4f}  "
                  + ", ".join(f"{k} {v:.4g}" for k, v in c.params.items()))
        rss0, c, crit = oracle(ds, m, d, effects, truth, rig, args.nfev)
        mine = next((c for c in d.ranking if c.effect == want), None)
        print(f"  oracle {want:38s} BIC {crit:9.1f}  train RSS {c.train_rss:11.1f}  "
              f"K x{c.bulk_scale:.4f}  " + ", ".join(f"{k} {v:.4g}" for k, v in c.params.items())
              + f"  (train RSS at the truth itself {rss0:.1f}; search's fit of it: "
              + (f"BIC {mine.criterion:.1f}, train RSS {mine.train_rss:.1f})" if mine
                 else "not tried)"), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
