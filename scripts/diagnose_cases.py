#!/usr/bin/env python
"""The 20-case bench-like evaluation of issue 13, one row per case.

Runs ``diagnose`` on the cases of tests/test_diagnose_bench.py (data from the
differently configured simulator: 4x finer sub-step, random rig constants,
offsets, coloured noise; the fitter never sees the truth) and prints per case
the named cause, the equivalent explanations, every true effect's main
parameter error, K fitted / true, the test-part gains (restarted forecast,
and open loop), the number of
simulations and the CPU time (this process and its workers), then the count
named right by the test's rule.  ``--json FILE`` keeps the rows.

    .venv/bin/python scripts/diagnose_cases.py [--cases 0-19] [--json rows.json]
        [--integrator explicit|implicit]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_diagnose_bench import (CASES, IDS, TOL, accepted_causes, bench_case,  # noqa: E402
                                 found_parameters)

from hydrobiped.hydraulics.circuit import with_integrator  # noqa: E402
from hydrobiped.ident.diagnose import diagnose  # noqa: E402
from hydrobiped.ident.effects import get_effect  # noqa: E402


def _cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def _parse(spec: str) -> list[int]:
    out = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def run_case(i: int, integrator: str = "explicit") -> dict:
    (sc, effects), cid = CASES[i], IDS[i]
    ds, truth, rig, _, m = bench_case(cid, sc, effects)
    m = with_integrator(m, integrator)      # the fit's forward model; the data are unchanged
    c0, w0 = _cpu(), time.perf_counter()
    d = diagnose(ds, m)
    cpu, wall = _cpu() - c0, time.perf_counter() - w0
    found = found_parameters(d, truth, sc)
    errs = {}
    for name, vals in truth.items():
        p = get_effect(name).primary.name
        errs[p] = found[p] / vals[p] - 1.0 if p in found else float("nan")
    ok = (d.cause in accepted_causes(sc, effects)
          and all(abs(e) <= TOL for e in errs.values())
          and (not effects or (d.gain >= 0.5 and d.effect_gain > 0.0)))
    return {"case": cid, "named": d.cause, "equivalent": [c.effect for c in d.equivalent],
            "right_name": d.cause in accepted_causes(sc, effects), "passes_test": ok,
            "errors": errs, "k_fit": d.best.scales.get("bulk_modulus", 1.0),
            "k_true": rig["bulk_modulus"], "gain": d.gain, "effect_gain": d.effect_gain,
            "gain_open_loop": d.open_loop.get("gain"),
            "effect_gain_open_loop": d.open_loop.get("effect_gain"),
            "simulations": sum(c.nfev for c in d.ranking), "cpu_s": cpu, "wall_s": wall,
            "ranking": [(c.effect, round(c.criterion, 1), round(c.train_rss, 1))
                        for c in d.ranking]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="0-19")
    ap.add_argument("--json", default=None)
    ap.add_argument("--integrator", choices=["explicit", "implicit"], default="explicit",
                    help="the fit's forward model (the data: always the finer explicit one)")
    args = ap.parse_args()
    rows = []
    for i in _parse(args.cases):
        r = run_case(i, args.integrator)
        rows.append(r)
        err = ", ".join(f"{k} {100 * v:+.1f}%" for k, v in r["errors"].items()) or "-"
        print(f"{r['case']}: named {r['named']} (equivalent {r['equivalent'] or '-'}); {err}; "
              f"K {r['k_fit']:.4f}/{r['k_true']:.4f}; gain {100 * r['gain']:.1f} % / "
              f"{100 * r['effect_gain']:.1f} % (open loop {100 * r['gain_open_loop']:.1f} % / "
              f"{100 * r['effect_gain_open_loop']:.1f} %); "
              f"{'PASS' if r['passes_test'] else 'MISS'}; "
              f"{r['cpu_s']:.1f} s CPU, {r['wall_s']:.1f} s wall, load "
              f"{os.getloadavg()[0]:.1f}", flush=True)
        print("   ranking: " + "; ".join(f"{e} {b} ({t})" for e, b, t in r["ranking"]),
              flush=True)
    right = sum(r["right_name"] for r in rows)
    passed = sum(r["passes_test"] for r in rows)
    cpu = sum(r["cpu_s"] for r in rows)
    print(f"named right {right} of {len(rows)}; pass the test's checks {passed} of {len(rows)}; "
          f"{cpu:.0f} s CPU in all", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
