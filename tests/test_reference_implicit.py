"""The implicit integrator (circuit._advance_implicit, TR-BDF2 at 1 ms
sub-steps; docs/circuit.md, "Integrators") against the independent Radau
reference in the scenarios the explicit scheme is checked in: valves
closed, the open-loop pendulum bench, prescribed joint motion, each effect,
and mass balance from the reference's own flow integrals.

Limits are about 10x what is achieved (stated per test), and never above
the specification's (pressure RMS < 1 % of peak, joint < 0.1 deg).  The
explicit scheme's results, 10-1000x closer, are checked in
test_circuit.py, test_reference_effects.py and test_reference_motion.py.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from hydrobiped.bench import simulate, static_state
from hydrobiped.circuit import IMPLICIT_SUBSTEP, integrator_of, with_integrator
from hydrobiped.effects import apply_effect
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
    Achieved: pressure RMS 7.5e-5 of peak, max 4.4e-4, poppet 2.1e-4 of
    the stroke (the explicit scheme: 6.6e-5, 4.2e-4, 8.8e-5).  Limits:
    2e-4, 1e-3, 5e-4."""
    tr, ref = _closed()
    assert ref.n_events >= 6
    d = deviation(tr.data, ref, LX)
    assert d["peak"] > 20e6
    assert np.all(d["p_rms"] < 2e-4), d["p_rms"]
    assert np.all(d["p_max"] < 1e-3), d["p_max"]
    assert d["y"] < 5e-4, d["y"]


def test_bench_open_loop_matches_radau():
    """Valves open, pendulum, two-tone pump drive, 4 s (the poppet stays
    seated).  Achieved: pressure RMS 1.7e-3 of peak (nodes A and R), max
    4.8e-3, joint 0.036 deg; the explicit scheme is 1e5 times closer (2.1e-8):
    with valves open the orifice time constants V/(K G) reach a few ms at
    large dp, which a 1 ms step resolves only roughly.  Limits (about 2x):
    4e-3, 1e-2, 0.08 deg."""
    T = 4.0
    t = np.arange(0.0, T + 1e-9, 1e-3)
    u = sampled_inputs(t, two_tone_speed, 1.0, 1.0)
    z0 = static_state(M)
    tr = simulate(M, t, u, z0)
    assert np.degrees(np.ptp(tr.theta)) > 20.0
    ref = reference_for(M, t, u).run(t, z0)
    d = deviation(tr.data, ref, LX)
    assert np.all(d["p_rms"] < 4e-3), d["p_rms"]
    assert np.all(d["p_max"] < 1e-2), d["p_max"]
    assert d["theta_deg"] < 0.08, d["theta_deg"]


def test_prescribed_motion_matches_radau():
    """The robot's mode (secant rate feed), the poppet crossing its stroke
    four times while the joint swings 20 deg.  Achieved: pressure RMS
    9.1e-3 of peak (node A), max 5.2e-2, poppet 7.2e-2 of the stroke, force
    RMS 6.4e-3 (explicit: 5.2e-5, 3.7e-4, 1.5e-4, 5e-5).  Limits: the
    specification's 1e-2 for the RMS (barely met), 0.1, 0.15, 1.3e-2."""
    t, ref, _, _ = mot.case()
    u = sampled_inputs(t, mot.pump_of_t, mot.OPEN, mot.OPEN)
    th = np.array([mot.theta_of_t(x) for x in t])
    z, force = mot.run_kernel(M, t, u, lambda k: (th[min(k + 1, t.size - 1)] - th[k]) / mot.DT
                              if k + 1 < t.size else mot.omega_of_t(t[k]))
    assert len(mot.seat_to_seat_travels(t, z[:, 4])) >= 4
    d = deviation(z, ref, LX)
    f_rms = np.sqrt(np.mean((force - ref.force) ** 2)) / np.abs(ref.force).max()
    assert np.all(d["p_rms"] < 1e-2), d["p_rms"]
    assert np.all(d["p_max"] < 1e-1), d["p_max"]
    assert d["y"] < 0.15, d["y"]
    assert f_rms < 1.3e-2, f_rms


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


# limits per effect, about 2x what is achieved:
#   pump leak   p_rms 2.4e-4, p_max 1.7e-3, y 2.1e-3
#   air         9.7e-5, 5.7e-4, 2.9e-4
#   motor lag   8.7e-5, 5.5e-4, 1.7e-4, pump speed 0.012 rpm
#   piston leak 5.4e-4, 2.6e-3, 1.1e-3, joint 0.013 deg
#   seal fric.  3.0e-3, 1.35e-2, 6.8e-3, joint 0.158 deg (above the 0.1 deg
#               of the specification: strict xfail below)
EFFECT_LIMITS = {
    "pump_leakage": dict(p_rms=5e-4, p_max=4e-3, y=5e-3),
    "entrained_air": dict(p_rms=2e-4, p_max=1.2e-3, y=6e-4),
    "motor_lag": dict(p_rms=2e-4, p_max=1.2e-3, y=4e-4, n=0.03),
    "internal_leakage": dict(p_rms=1.2e-3, p_max=6e-3, y=2.5e-3, theta_deg=0.03),
    "cylinder_friction": dict(p_rms=6e-3, p_max=3e-2, y=1.5e-2),
}


@pytest.mark.parametrize("name", list(EFFECT_LIMITS))
def test_effect_matches_radau(name):
    r = _effect_run(name)
    d = deviation(r.kernel.data, r.ref, LX)
    eff._check(name, d, EFFECT_LIMITS[name], "whole run, implicit")


@pytest.mark.xfail(strict=True, reason="implicit at 1 ms: joint 0.158 deg from Radau with seal "
                   "friction (tanh(v / 1 mm/s) law), the specification asks < 0.1 deg")
def test_seal_friction_joint_within_spec():
    d = deviation(_effect_run("cylinder_friction").kernel.data,
                  _effect_run("cylinder_friction").ref, LX)
    assert d["theta_deg"] < 0.1, d["theta_deg"]


def test_mass_balance_valves_closed():
    """Oil in nodes A and B from the kernel's pressures against the
    reference's flows (pump leak on).  Achieved 7.2e-5 of the gross pump
    volume (explicit 1.6e-5); limit 2e-4."""
    kern, own, gross = eff._balance(_effect_run("pump_leakage"))
    assert np.abs(kern[:, :2]).max() < 2e-4 * gross, np.abs(kern).max() / gross


def test_mass_balance_bench_moving_chambers():
    """All four nodes, V(x)(1 + p/K), piston leak on, pendulum swinging.
    Achieved 2.0e-4 of the gross pump volume (node C; explicit 3.0e-4);
    limit 5e-4."""
    kern, own, gross = eff._balance(_effect_run("internal_leakage"))
    assert np.abs(kern).max() < 5e-4 * gross, np.abs(kern).max(axis=0) / gross
