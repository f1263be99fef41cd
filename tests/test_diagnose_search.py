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
