"""The implicit integrator (circuit._advance_implicit, TR-BDF2 at 1 ms
sub-steps; docs/circuit.md, "Integrators") against the independent Radau
reference in the scenarios the explicit scheme is checked in: valves
closed, the open-loop pendulum bench, prescribed joint motion, each effect,
and mass balance from the reference's own flow integrals.

Limits are about 10x what is achieved (stated per test), as for the
explicit scheme (test_circuit.py, test_reference_effects.py,
test_reference_motion.py), and far inside the specification's (pressure
RMS < 1 % of peak, joint < 0.1 deg).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from hydrobiped.hydraulics.openloop import simulate, static_state
from hydrobiped.hydraulics.circuit import IMPLICIT_SUBSTEP, integrator_of, with_integrator
from hydrobiped.ident.effects import apply_effect
from hydrobiped.params import Model

import test_reference_effects as eff
import test_reference_motion as mot
from reference_hybrid import (HybridReference, deviation, reference_for, sampled_inputs,
                              sweep_speed, two_tone_speed)

M = with_integrator(Model(), "implicit")
LX = M.pfcv.stroke


def test_the_implicit_model_selects_the_implicit_scheme():
    assert integrator_of(M) == "implicit" and integrator_of(Model()) == "explicit"
    assert M.integration.implicit_substep == IMPLICIT_SUBSTEP == 1e-3
    with pytest.raises(ValueError):
        with_integrator(M, "rk4")


@functools.cache
def _closed():
    T = 3.0
    n_of_t = sweep_speed(T)
    t = np.arange(0.0, T + 1e-9, 1e-3)
    u = sampled_inputs(t, n_of_t, 0.0, 0.0)
    z0 = static_state(M)
    ref = HybridReference(M, n_of_t, lambda t: 0.0, lambda t: 0.0).run(t, z0)
    return simulate(M, t, u, z0), ref


def test_valves_closed_matches_radau():
    """Pump sweep 500 -> 2000 rpm, 3 s (relief, floor, >= 6 poppet events).
    Achieved: pressure RMS 3.6e-5 of peak, max 2.5e-4, poppet 2.0e-4 of
    the stroke (the explicit scheme: 6.6e-5, 4.2e-4, 8.8e-5).  Limits:
    4e-4, 2.5e-3, 2e-3."""
    tr, ref = _closed()
    assert ref.n_events >= 6
    d = deviation(tr.data, ref, LX)
    assert d["peak"] > 20e6
    assert np.all(d["p_rms"] < 4e-4), d["p_rms"]
    assert np.all(d["p_max"] < 2.5e-3), d["p_max"]
    assert d["y"] < 2e-3, d["y"]


def test_bench_open_loop_matches_radau():
    """Valves open, pendulum, two-tone pump drive, 4 s (the poppet stays
    seated; the cap chamber reaches the floor).  Achieved: pressure RMS
    8.7e-6 of peak, max 1.5e-5, joint 1.3e-4 deg (the explicit scheme,
    25 us sub-steps: 2.1e-8, 5.2e-8, 6.8e-7 deg).  Limits: 9e-5, 1.5e-4,
    1.3e-3 deg."""
    T = 4.0
    t = np.arange(0.0, T + 1e-9, 1e-3)
    u = sampled_inputs(t, two_tone_speed, 1.0, 1.0)
    z0 = static_state(M)
    tr = simulate(M, t, u, z0)
    assert np.degrees(np.ptp(tr.theta)) > 20.0
    ref = reference_for(M, t, u).run(t, z0)
    d = deviation(tr.data, ref, LX)
    assert np.all(d["p_rms"] < 9e-5), d["p_rms"]
    assert np.all(d["p_max"] < 1.5e-4), d["p_max"]
    assert d["theta_deg"] < 1.3e-3, d["theta_deg"]


def test_prescribed_motion_matches_radau():
    """The robot's mode (secant rate feed), the poppet crossing its stroke
    four times while the joint swings 20 deg.  Achieved: pressure RMS
    1.2e-4 of peak, max 2.7e-3, poppet 1.2e-3 of the stroke, force RMS
    9.2e-5 (explicit: 5.2e-5, 3.7e-4, 1.5e-4, 5e-5).  Limits: 1.2e-3,
    2.7e-2, 1.2e-2, 1e-3."""
    t, ref, _, _ = mot.case()
    u = sampled_inputs(t, mot.pump_of_t, mot.OPEN, mot.OPEN)
    th = np.array([mot.theta_of_t(x) for x in t])
    z, force = mot.run_kernel(M, t, u, lambda k: (th[min(k + 1, t.size - 1)] - th[k]) / mot.DT
                              if k + 1 < t.size else mot.omega_of_t(t[k]))
    assert len(mot.seat_to_seat_travels(t, z[:, 4])) >= 4
    d = deviation(z, ref, LX)
    f_rms = np.sqrt(np.mean((force - ref.force) ** 2)) / np.abs(ref.force).max()
    assert np.all(d["p_rms"] < 1.2e-3), d["p_rms"]
    assert np.all(d["p_max"] < 2.7e-2), d["p_max"]
    assert d["y"] < 1.2e-2, d["y"]
    assert f_rms < 1e-3, f_rms


@functools.cache
def _effect_run(name):
    """The explicit module's run of the effect case, redone with the
    implicit kernel (same inputs, same reference)."""
    r = eff._run(name)
    m = with_integrator(r.model, "implicit")
    case = eff.CASES[name]
    if case.scenario == "closed":
        u = sampled_inputs(r.t, sweep_speed(eff.T_CLOSED), 0.0, 0.0)
    else:
        u = sampled_inputs(r.t, two_tone_speed, 1.0, 1.0)
    return eff.Run(m, r.t, r.z0, simulate(m, r.t, u, r.z0), r.nominal, r.ref)


# limits per effect, about 10x what is achieved:
#   pump leak   p_rms 3.7e-5, p_max 2.4e-4, y 1.9e-4
#   air         5.6e-5, 3.5e-4, 2.8e-4
#   motor lag   4.2e-5, 2.4e-4, 1.7e-4, pump speed 0.012 rpm
#   piston leak 2.9e-5, 2.9e-4, 6.9e-5, joint 0.0014 deg
#   seal fric.  4.1e-5, 2.0e-4, 1.0e-4, joint 0.0021 deg
EFFECT_LIMITS = {
    "pump_leakage": dict(p_rms=4e-4, p_max=2.5e-3, y=2e-3),
    "entrained_air": dict(p_rms=6e-4, p_max=3.5e-3, y=3e-3),
    "motor_lag": dict(p_rms=4e-4, p_max=2.5e-3, y=2e-3, n=0.12),
    "internal_leakage": dict(p_rms=3e-4, p_max=3e-3, y=7e-4, theta_deg=0.014),
    "cylinder_friction": dict(p_rms=4e-4, p_max=2e-3, y=1e-3, theta_deg=0.021),
}


@pytest.mark.parametrize("name", list(EFFECT_LIMITS))
def test_effect_matches_radau(name):
    r = _effect_run(name)
    lim = EFFECT_LIMITS[name]
    eff._check(name, deviation(r.kernel.data, r.ref, LX), lim, "whole run, implicit")
    # the effect is far above the tolerance: the kernel without it fails it
    d0 = deviation(r.nominal.data, r.ref, LX)
    assert np.max(d0["p_rms"]) > 20 * lim["p_rms"], (name, d0["p_rms"])


def test_mass_balance_valves_closed():
    """Oil in nodes A and B from the kernel's pressures against the
    reference's flows (pump leak on).  Achieved 1.05e-5 of the gross pump
    volume (explicit 1.6e-5); limit 1e-4."""
    kern, own, gross = eff._balance(_effect_run("pump_leakage"))
    assert np.abs(kern[:, :2]).max() < 1e-4 * gross, np.abs(kern).max() / gross


def test_mass_balance_bench_moving_chambers():
    """All four nodes, V(x)(1 + p/K), piston leak on, pendulum swinging.
    Achieved 2.2e-5 of the gross pump volume (node C; explicit 3.0e-4);
    limit 2.2e-4."""
    kern, own, gross = eff._balance(_effect_run("internal_leakage"))
    assert np.abs(kern).max() < 2.2e-4 * gross, np.abs(kern).max(axis=0) / gross
