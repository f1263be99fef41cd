"""Each effect of the catalog against the independent Radau reference, and
mass balance computed from the reference's flows (not the kernel's books).

One comparison per effect, each in a scenario where the effect is large:
valves closed (pump sweep to the relief valves) for the pump leak, entrained
air and motor lag; the open-loop pendulum bench for the piston leak and
seal friction (they need chamber pressure across the piston, and motion).
Every test also checks that the effect moves the result by far more than
the tolerance (the nominal kernel, without the effect, fails it by a wide
margin), so a missing or wrong law cannot pass.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pytest

from hydrobiped.hydraulics.openloop import simulate, static_state
from hydrobiped.ident.effects import apply_effect
from hydrobiped.hydraulics.linkage import geometry_array, kinematics
from hydrobiped.params import Model

from reference_hybrid import (QUAD_NAMES, HybridReference, RefRun, deviation, reference_for,
                              sampled_inputs, sweep_speed, two_tone_speed)

M = Model()
LX = M.pfcv.stroke
T_CLOSED, T_BENCH = 2.0, 3.0


@dataclass
class Case:
    scenario: str          # "closed" (valves closed, sweep) or "bench" (open, pendulum)
    values: dict           # effect parameters, SI
    limits: dict           # deviation limits: p_rms, p_max, y, theta_deg, n
    achieved: str          # what the limits are 10x of (for the reader)
    early: dict | None = None   # bench: limits before the poppet first moves


# Limits are about 10x what is achieved (stated per case).  On the bench the
# poppet leaves its seat and stalls (after 1.7 s) and seats again (2.46 s)
# while the pendulum swings: the kernel's first-order stick-slip poppet step
# makes the larger deviations there (they halve with the sub-step).  Before
# the poppet first moves the bench runs are checked again with limits about
# 10x what is achieved there, which sees a few percent of the seal's viscous
# coefficient.
CASES = {
    "pump_leakage": Case("closed", {"C_pl": 1e-12},
                         dict(p_rms=5e-4, p_max=4e-3, y=9e-4),
                         "p_rms 4.9e-5, p_max 3.7e-4, y 8.8e-5"),
    "entrained_air": Case("closed", {"x0": 0.01},
                          dict(p_rms=7e-4, p_max=4e-3, y=7e-4),
                          "p_rms 6.6e-5, p_max 4.0e-4, y 7.3e-5"),
    "motor_lag": Case("closed", {"tau_m": 0.03},
                      dict(p_rms=7e-4, p_max=4e-3, y=8e-4, n=0.1),
                      "p_rms 6.7e-5, p_max 4.0e-4, y 8.1e-5, n 0.012 rpm"),
    "internal_leakage": Case("bench", {"C_il": 2e-12},
                             dict(p_rms=4e-3, p_max=3e-2, y=1e-2, theta_deg=0.2),
                             "p_rms 4.0e-4, p_max 3.1e-3, y 1.0e-3, theta 0.019 deg; "
                             "early: p_rms 3.0e-7, p_max 7.5e-7, theta 1.2e-5 deg",
                             dict(p_rms=3e-6, p_max=8e-6, theta_deg=1.2e-4)),
    "cylinder_friction": Case("bench", {"F_c": 40.0, "b_c": 300.0},
                              dict(p_rms=3e-3, p_max=2e-2, y=8e-3, theta_deg=0.2),
                              "p_rms 3.3e-4, p_max 1.6e-3, y 8.3e-4, theta 0.017 deg; "
                              "early: p_rms 3.5e-8, p_max 1.1e-7, theta 1.7e-6 deg (Radau's "
                              "own error is ~1e-7, so 10x that)",
                              dict(p_rms=1e-6, p_max=2e-6, theta_deg=4e-5)),
}
BALANCE = ("pump_leakage", "internal_leakage")   # these runs also integrate every flow


@dataclass
class Run:
    model: Model
    t: np.ndarray
    z0: np.ndarray
    kernel: object       # bench.Trace with the effect
    nominal: object      # bench.Trace without it (same inputs)
    ref: object          # reference_hybrid.RefRun with the effect


def _run(name: str) -> Run:
    case = CASES[name]
    m = apply_effect(M, name, case.values)
    T = T_CLOSED if case.scenario == "closed" else T_BENCH
    t = np.arange(0.0, T + 1e-9, 1e-3)
    z0 = static_state(m)
    if case.scenario == "closed":
        n_of_t = sweep_speed(T)
        u = sampled_inputs(t, n_of_t, 0.0, 0.0)
        ref = HybridReference(m, n_of_t, lambda s: 0.0, lambda s: 0.0)
    else:
        u = sampled_inputs(t, two_tone_speed, 1.0, 1.0)
        ref = reference_for(m, t, u)
    rr = ref.run(t, z0, quadratures=name in BALANCE)
    return Run(m, t, z0, simulate(m, t, u, z0), simulate(M, t, u, z0), rr)


@pytest.fixture(scope="module")
def runs():
    return functools.cache(_run)   # each case integrated once per module


def _check(name, d, limits, window):
    for key, limit in limits.items():
        val = np.max(d[key])
        assert val < limit, f"{name} ({window}): {key} = {val:.3g} (limit {limit:g})"


def _before_poppet_moves(r: Run):
    """Kernel rows and reference run restricted to the samples before the
    reference's poppet first leaves rest."""
    t1 = min(te for te, kind in r.ref.events if kind.startswith("start"))
    sel = r.t < t1
    assert sel.sum() > 1000          # at least 1 s of swinging before that
    ref = RefRun(r.t[sel], r.ref.z[sel], r.ref.force[sel], 0, [], None)
    return r.kernel.data[sel], ref


@pytest.mark.parametrize("name", list(CASES))
def test_effect_matches_radau(runs, name):
    r = runs(name)
    case = CASES[name]
    lim = case.limits
    _check(name, deviation(r.kernel.data, r.ref, LX), lim, "whole run")
    if case.early is not None:
        z, ref = _before_poppet_moves(r)
        _check(name, deviation(z, ref, LX), case.early, "poppet at rest")
    # the effect is far above the tolerance: leaving it out fails by >= 20x
    # (measured: 34x for entrained air .. 500x for the pump leak)
    d0 = deviation(r.nominal.data, r.ref, LX)
    assert np.max(d0["p_rms"]) > 20 * lim["p_rms"], (name, d0["p_rms"])


# ---------------------------------------------------------------- mass balance
def _chamber_volumes(m: Model, x):
    """Node volumes (A, B, C, R) at piston position x, from the model file."""
    v, c = m.volumes, m.cylinder
    ac = math.pi / 4 * c.bore ** 2
    ar = math.pi / 4 * (c.bore ** 2 - c.rod ** 2)
    x = np.asarray(x, dtype=float)
    one = np.ones_like(x)
    return np.stack([v.node_a * one, v.node_b * one, v.cap_hose + v.cap_dead + ac * x,
                     v.rod_hose + v.rod_dead + ar * (c.stroke - x)], axis=-1)


def _oil_content(m: Model, p, x):
    """Oil in each node as volume at tank pressure, V (1 + p/K), m^3."""
    return _chamber_volumes(m, x) * (1.0 + np.asarray(p) / m.oil.bulk_modulus)


def _booked_inflow(ref):
    """Net oil into each node (A, B, C, R) from the reference's flow integrals,
    including the compression term of a moving chamber and the volume the
    pressure floor creates."""
    q = {k: ref.q(k) for k in QUAD_NAMES}
    return np.stack([
        q["pump"] - q["pump_leak"] - q["relief_a"] - q["pfcv_a"] - q["valve_1a"] + q["cav_a"],
        -q["pump"] + q["pump_leak"] - q["relief_b"] - q["pfcv_b"] - q["valve_1b"] + q["cav_b"],
        q["valve_1b"] - q["vrv1"] - q["internal_leak"] + q["pdv_c"] + q["cav_c"],
        q["valve_1a"] - q["vrv2"] + q["internal_leak"] + q["pdv_r"] + q["cav_r"]], axis=-1)


def _balance(r: Run):
    """Residual per node and sample (m^3) of the kernel's and of the
    reference's own state against the reference's flows, and the gross pump
    volume that scales them."""
    g = geometry_array(r.model.linkage)
    flow = _booked_inflow(r.ref)
    start = _oil_content(r.model, r.z0[:4], r.kernel.x[0])
    kern = _oil_content(r.model, r.kernel.data[:, :4], r.kernel.x) - start - flow
    x_ref = np.array([kinematics(g, th)[0] for th in r.ref.z[:, 7]])
    own = _oil_content(r.model, r.ref.z[:, :4], x_ref) - start - flow
    gross = np.sum(np.abs(np.diff(r.ref.q("pump"))))
    return kern, own, gross


def test_mass_balance_valves_closed(runs):
    """Valves closed, pump leak on: at every sample, the oil in nodes A and B
    (V (p - p0)/K from the kernel's pressures) equals what the reference's
    pump, pump-leak, relief and PFCV flows (and floor volume) brought in.

    Achieved: kernel 1.6e-5 of the gross pump volume at worst (the reference
    against its own flows: 7e-16).  Limit 2e-4."""
    r = runs("pump_leakage")
    q = {k: r.ref.q(k)[-1] for k in QUAD_NAMES}
    for k in ("relief_a", "relief_b", "pump_leak", "cav_a", "cav_b"):
        assert q[k] > 0.0, k       # each flow really carried oil
    assert abs(q["pfcv_a"]) > 1e-7 and abs(q["pfcv_b"]) > 1e-7   # both ports passed oil
    kern, own, gross = _balance(r)
    assert np.abs(own).max() < 1e-12 * gross
    assert np.abs(kern[:, :2]).max() < 2e-4 * gross, np.abs(kern).max() / gross
    assert np.all(kern[:, 2:] == 0.0)      # C and R are cut off and still


def test_mass_balance_bench_moving_chambers(runs):
    """Valves open, pendulum swinging, piston leak on: at every sample the oil
    in each node, V(x) (1 + p/K) from the kernel's pressures and piston
    position, equals the reference's pump, valve, PFCV, leak and floor flows
    plus the compression term integral of p/K dV.

    Achieved: kernel 3.0e-4 of the gross pump volume at worst (node C, at
    the poppet's seat arrival; the reference against its own flows: 3e-12).
    Limit 3e-3."""
    r = runs("internal_leakage")
    q = {k: r.ref.q(k)[-1] for k in QUAD_NAMES}
    assert abs(q["internal_leak"]) > 1e-6 and abs(q["pfcv_b"]) > 1e-6
    assert np.ptp(r.kernel.x) > 0.01           # the chambers' volumes really changed
    kern, own, gross = _balance(r)
    assert np.abs(own).max() < 1e-10 * gross
    assert np.abs(kern).max() < 3e-3 * gross, np.abs(kern).max(axis=0) / gross
