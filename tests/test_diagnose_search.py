"""The pair search's candidate lists (issue 13): the best single paired with
every other single (never with its equivalent law), and the equivalent-leak
swap of a winning pair.  No simulation: candidates are built by hand."""

from __future__ import annotations

import numpy as np

from hydrobiped.ident.fit import Candidate
from hydrobiped.ident.search import pair_list, swap_tasks

OL, VC = "bench-open-loop", "valves-closed"
OPEN = ("internal_leakage", "pump_leakage", "entrained_air", "cylinder_friction", "motor_lag")


def _singles(order, scenario_names=OPEN):
    """Singles whose criterion ranks them in ``order`` (best first)."""
    return [Candidate((n,), criterion=float(order.index(n))) for n in scenario_names]


def test_best_single_with_every_other_single():
    order = ["entrained_air", "motor_lag", "cylinder_friction", "pump_leakage",
             "internal_leakage"]
    pairs = pair_list(_singles(order), OL)
    assert pairs == [("entrained_air", "motor_lag"), ("cylinder_friction", "entrained_air"),
                     ("entrained_air", "pump_leakage"), ("entrained_air", "internal_leakage")]


def test_a_leak_is_never_paired_with_the_other_leak_with_valves_open():
    order = ["internal_leakage", "pump_leakage", "entrained_air", "cylinder_friction",
             "motor_lag"]
    pairs = pair_list(_singles(order), OL)
    assert ("internal_leakage", "pump_leakage") not in pairs
    assert len(pairs) == 3 and all("internal_leakage" in p for p in pairs)
    # valves closed: no equivalent law, every other single
    vc = ("pump_leakage", "entrained_air", "motor_lag")
    assert len(pair_list(_singles(list(vc), vc), VC)) == 2


def test_swap_of_a_winning_pair_with_a_leak():
    win = Candidate(("entrained_air", "pump_leakage"), x=np.zeros(3),
                    params={"x0": 0.01, "C_pl": 1e-12}, scales={"bulk_modulus": 1.03},
                    train_rss=100.0)
    tasks = swap_tasks(win, {win.effects}, OL, 12, (10, 20))
    assert len(tasks) == 1
    pair, base, added = tasks[0][:3]
    assert pair == ("entrained_air", "internal_leakage") and added == "internal_leakage"
    assert base.effects == ("entrained_air",) and base.params == {"x0": 0.01}
    assert base.scales == {"bulk_modulus": 1.03}
    # already fitted, no leak, a single, or valves closed: nothing to do
    assert swap_tasks(win, {win.effects, pair}, OL, 12, (10, 20)) == []
    assert swap_tasks(win, {win.effects}, VC, 12, (10, 20)) == []
    other = Candidate(("entrained_air", "motor_lag"), params={"x0": 0.01, "tau_m": 0.02})
    assert swap_tasks(other, {other.effects}, OL, 12, (10, 20)) == []
    single = Candidate(("pump_leakage",), params={"C_pl": 1e-12})
    assert swap_tasks(single, set(), OL, 12, (10, 20)) == []


def test_swap_fit_reaches_the_pair_search_optimum():
    """End to end: with valves open and a piston leak + motor lag in the
    data (the fitter's own simulator, K off by 3 %), the swap of the winning
    pair fitted from the winner alone reaches the same training optimum as
    the pair search's own fit of that pair (an independent start)."""
    from pathlib import Path

    from hydrobiped.ident.calibration import NUISANCES
    from hydrobiped.ident.dataset import Dataset
    from hydrobiped.ident.diagnose import HORIZONS, _setup, diagnose
    from hydrobiped.ident.fit import FitProblem
    from hydrobiped.ident.noise_model import white_noise_model
    from hydrobiped.ident.search import Workers, fit_swaps
    from hydrobiped.ident.synth import make_dataset
    from hydrobiped.params import load_model

    m = load_model()
    cols, side, _ = make_dataset(m, OL, {"internal_leakage": {"C_il": 3e-12},
                                         "motor_lag": {"tau_m": 0.012}}, 0.02, seed=7,
                                 duration=3.0, bulk_scale=1.03)
    ds = Dataset(Path("swap.csv"), cols, side)
    d = diagnose(ds, m, effects=["internal_leakage", "pump_leakage", "motor_lag"], workers=1)
    assert len(d.best.effects) == 2
    fitted = {c.effect: c for c in d.ranking}
    swap = [n for n in ("internal_leakage+motor_lag", "motor_lag+pump_leakage")
            if n != d.cause][0]
    chans, noise, sc, _, dec, n_train, n_val = _setup(ds, m, None)
    active = [nu for nu in NUISANCES if sc in nu.scenarios and nu.name not in d.held]
    prob = FitProblem(ds, m, chans, [noise[c] for c in chans], n_train, n_val, dec, active,
                      white_noise_model(len(chans)))
    horizons = sorted({max(20 * dec, int(round(n_train * f))) for f in HORIZONS})
    pool = Workers(prob, 1)
    got, rejected = fit_swaps(prob, d.best, {d.best.effects}, 12, horizons, pool, OL)
    assert rejected == [] and [c.effect for c in got] == [swap]
    rss, ref = got[0].train_rss, fitted[swap].train_rss
    assert abs(rss - ref) < 0.5, (rss, ref)     # noise units; measured 6e-6
