#!/usr/bin/env python
"""How the restarted forecast's settings were chosen (issue 13), on fresh
bench-like cases that are *not* the 20 cases of tests/test_diagnose_bench.py
(the same generator, other seeds: ids ``fresh-NN``).

For each setting of :mod:`hydrobiped.ident.shooting` and each case, the data's
own true model (true effects, rig constants and offsets, the fitter's
sub-step) is scored on the held-out parts (validation + test), and so is the
same model with the bulk modulus 1 % off (a calibration error of the size
the fits leave, e.g. case 12: K x0.926 against x0.937):

* ``noise``: the true model's restarted RSS over the RSS of the noise alone
  (the true model at the data's own sub-step, open loop: the data without
  their noise); 1 = the forecast at the noise, above 1: the restarts inject
  error, or the fitter's coarser sub-step drifts;
* ``drift``: the 1 %-off model's RSS over the true model's, both restarted
  (how much a small constant error integrated over the part weighs; open
  loop this is what dominated the criterion).

Printed per setting: the medians and the worst case of both over the cases.
The setting used (docs/diagnosis.md; the rule was applied with these numbers
in view, on these fresh cases only): among the settings whose worst
``noise`` is no worse than the open loop's, the smallest median ``drift``.
Measured (``--cases 20 --open-loop-only``, 12 cases): open loop 1.01 / 4.69
noise, 5.81 / 48.7 drift (median / worst); the setting used (observer every
0.1 s, gain 0.3, joint angle only) 1.34 / 3.06 and 1.45 / 69.0.

    .venv/bin/python scripts/diagnose_shooting_truth.py [--cases 16]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_diagnose_bench import CASES, FINE_SUBSTEP, bench_case  # noqa: E402

import hydrobiped.ident.fit as fitmod  # noqa: E402
from hydrobiped.ident import shooting as S  # noqa: E402
from hydrobiped.ident.diagnose import _setup, extended_model  # noqa: E402
from hydrobiped.ident.fit import FitProblem, forecast  # noqa: E402
from hydrobiped.ident.noise_model import white_noise_model  # noqa: E402
from hydrobiped.ident.synth import rig_model  # noqa: E402

# (label, WINDOW_S, LOOKBACK_S, OBSERVE_S, OBSERVE_GAIN, RATE, pressures restarted too)
SETTINGS = [
    ("open loop (no restarts)", None, 0.05, 0.0, 1.0, True, False),
    ("restart: pressures + joint", 0.5, 0.05, 0.0, 1.0, True, True),
    ("restart: joint angle + rate", 0.5, 0.05, 0.0, 1.0, True, False),
    ("restart: joint angle only", 0.5, 0.05, 0.0, 1.0, False, False),
    ("observer 0.1 s, gain 1", 0.5, 0.05, 0.1, 1.0, True, False),
    ("observer 0.1 s, gain 0.3", 0.5, 0.05, 0.1, 0.3, True, False),
    ("observer 0.1 s, gain 0.3, angle only", 0.5, 0.05, 0.1, 0.3, False, False),
    ("observer 0.1 s, gain 1, angle only", 0.5, 0.05, 0.1, 1.0, False, False),
]


def with_substep(m, h):
    """The model at the integration sub-step ``h`` (the data's own)."""
    return rig_model(m, {}, {}, h)


def held_out_rss(prob, shot) -> float:
    a = prob.n_train
    r = (shot[a:] - prob.meas[a:]) / prob.sig
    return float(np.sum(r * r))


def case_scores(i: int, settings) -> list[tuple[float, float]]:
    sc, effects = CASES[i % len(CASES)]
    cid = f"fresh-{i:02d}-{sc}-{'+'.join(effects) or 'none'}"
    ds, truth, rig, offs, m = bench_case(cid, sc, effects)
    vals = {k: v for e in truth.values() for k, v in e.items()}
    true_m = extended_model(m, list(truth), vals, 1.0, rig, offs)
    fine_m = with_substep(true_m, FINE_SUBSTEP)
    off_m = extended_model(m, list(truth), vals, 1.0,
                           dict(rig, bulk_modulus=rig["bulk_modulus"] * 1.01), offs)
    chans, noise, _, _, dec, n_train, n_val = _setup(ds, m, None)
    out = []
    fitmod.SHOOT = False
    prob = FitProblem(ds, m, chans, [noise[c] for c in chans], n_train, n_val, dec, [],
                      white_noise_model(len(chans)))
    noise_rss = held_out_rss(prob, forecast(prob, fine_m, np.zeros(len(chans)))[0])
    allp = dict(S.STATE_OF, **S.PRESSURE_STATES)
    for _, w, lb, ob, g, rate, press in settings:
        fitmod.SHOOT = w is not None
        S.WINDOW_S, S.LOOKBACK_S, S.OBSERVE_S, S.OBSERVE_GAIN, S.RATE = (w or 0.5), lb, ob, g, rate
        S.STATE_OF.clear()
        S.STATE_OF.update({k: v for k, v in allp.items() if press or k == "joint_deg"})
        prob = FitProblem(ds, m, chans, [noise[c] for c in chans], n_train, n_val, dec, [],
                          white_noise_model(len(chans)))
        z = np.zeros(len(chans))
        _, shot_t, _ = forecast(prob, true_m, z)
        _, shot_o, _ = forecast(prob, off_m, z)
        rt = held_out_rss(prob, shot_t)
        out.append((rt / noise_rss, held_out_rss(prob, shot_o) / rt))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=16, help="fresh cases (default 16)")
    ap.add_argument("--open-loop-only", action="store_true",
                    help="only the bench-open-loop cases")
    args = ap.parse_args()
    idx = [i for i in range(args.cases)
           if not args.open_loop_only or CASES[i % len(CASES)][0] == "bench-open-loop"]
    rows = [case_scores(i, SETTINGS) for i in idx]
    for k, st in enumerate(SETTINGS):
        noise = [r[k][0] for r in rows]
        drift = [r[k][1] for r in rows]
        print(f"{st[0]:<42} noise median {statistics.median(noise):6.2f} worst "
              f"{max(noise):7.2f}; drift median {statistics.median(drift):7.2f} worst "
              f"{max(drift):8.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
