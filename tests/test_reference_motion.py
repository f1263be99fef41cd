"""Prescribed joint motion (the robot's mode: MuJoCo owns the joint, the
circuit sees theta and omega per step) against the independent Radau
reference, in a run where the PFCV poppet travels from seat to seat while
the joint moves.

The joint swings 20 deg at 1 Hz; the pump runs an 800 rpm sine at 0.7 Hz
with valves 1a/1b open.  The pressures reach the variable relief valves and
the floor; the poppet crosses its full stroke four times in 2 s.

The kernel's prescribed mode holds omega over each step (theta moves
linearly).  Two ways to feed it:

* the secant rate (theta(t_k+1) - theta(t_k)) / dt: the kernel's joint path
  is then the linear interpolant of the true one, so what remains is the
  integration error (it halves with the sub-step);
* the joint rate at the step start, as the hips do with MuJoCo's state: the
  chamber volumes then lag the true motion by about half a step, which is a
  coupling error of the interface, not of the integrator.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from hydrobiped.hydraulics.openloop import poppet_switches
from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED, Circuit
from hydrobiped.hydraulics.linkage import geometry_array, kinematics
from hydrobiped.params import Model

from reference_hybrid import HybridReference, deviation, piecewise_linear, sampled_inputs

M = Model()
LX = M.pfcv.stroke
T, DT = 2.0, 1e-3
AMP, F_JOINT = math.radians(20.0), 1.0
OPEN = 1.0


def theta_of_t(t):
    return AMP * math.sin(2 * math.pi * F_JOINT * t)


def omega_of_t(t):
    return AMP * 2 * math.pi * F_JOINT * math.cos(2 * math.pi * F_JOINT * t)


def pump_of_t(t):
    return 800.0 * math.sin(2 * math.pi * 0.7 * t)


def run_kernel(model, t, u, rate):
    """The kernel in prescribed mode, joint set before every step; returns
    the state and the cylinder force sampled at the step starts."""
    c = Circuit(model, mode=MECH_PRESCRIBED)
    c.reset()
    z = np.empty((t.size, 9))
    force = np.empty(t.size)
    for k, tk in enumerate(t):
        c.set_joint(theta_of_t(tk), rate(k))
        z[k] = c.z
        force[k] = c.force()
        if k + 1 < t.size:
            c.step(u[k, 0], u[k, 1], u[k, 2], dt=t[k + 1] - tk, u_end=u[k + 1])
    return z, force


@functools.cache
def case():
    t = np.arange(0.0, T + 1e-9, DT)
    u = sampled_inputs(t, pump_of_t, OPEN, OPEN)
    ref = HybridReference(M, piecewise_linear(t, u[:, 0]), lambda s: OPEN, lambda s: OPEN,
                          mode="prescribed", theta_of_t=theta_of_t,
                          omega_of_t=omega_of_t).run(t, np.zeros(9))
    th = np.array([theta_of_t(x) for x in t])
    secant = run_kernel(M, t, u, lambda k: (th[min(k + 1, t.size - 1)] - th[k]) / DT
                        if k + 1 < t.size else omega_of_t(t[k]))
    start = run_kernel(M, t, u, lambda k: omega_of_t(t[k]))
    return t, ref, secant, start


def seat_to_seat_travels(t, y):
    """Arrival times of the poppet on the seat opposite the one it left."""
    sw = poppet_switches(t, y, LX)
    out, last = [], "A" if y[0] <= 0.0 else ("B" if y[0] >= LX else None)
    for ts, seat in sw:
        if last is not None and seat != last:
            out.append(ts)
        last = seat
    return out


def test_poppet_travels_seat_to_seat_while_the_joint_moves():
    t, ref, (z, _), _ = case()
    for y in (ref.z[:, 4], z[:, 4]):
        arrivals = seat_to_seat_travels(t, y)
        assert len(arrivals) >= 4, arrivals
        for ta in arrivals:
            assert abs(omega_of_t(ta)) > 1.0      # rad/s: the joint is moving fast
    # each travel takes a while (the poppet is not teleported by an event)
    y = ref.z[:, 4]
    moving = (y > 0.05 * LX) & (y < 0.95 * LX)
    assert moving.sum() * DT > 0.1
    assert np.ptp(ref.z[:, 7]) > math.radians(35.0)


def test_prescribed_motion_matches_radau():
    """Secant feed.  Achieved: pressure RMS 5.2e-5 of peak (worst node), max
    3.7e-4, poppet 1.5e-4 of the stroke, force RMS 5.2e-5 of its peak.
    Limits (about 10x): 5e-4, 4e-3, 2e-3, 5e-4."""
    t, ref, (z, force), _ = case()
    d = deviation(z, ref, LX)
    assert d["peak"] > 4e6              # the variable relief valves were reached
    assert np.all(d["p_rms"] < 5e-4), d["p_rms"]
    assert np.all(d["p_max"] < 4e-3), d["p_max"]
    assert d["y"] < 2e-3, d["y"]
    f_rms = np.sqrt(np.mean((force - ref.force) ** 2)) / np.abs(ref.force).max()
    assert f_rms < 5e-4, f_rms


def test_prescribed_torque_matches_radau():
    """The joint torque the robot applies, F dx/dtheta, with the secant feed.
    Achieved: RMS 5.0e-5 of its peak.  Limit 5e-4."""
    t, ref, (z, force), _ = case()
    g = geometry_array(M.linkage)
    arm = np.array([kinematics(g, th)[1] for th in ref.z[:, 7]])
    tau_ref = ref.force * arm
    tau = force * np.array([kinematics(g, th)[1] for th in z[:, 7]])
    rms = np.sqrt(np.mean((tau - tau_ref) ** 2)) / np.abs(tau_ref).max()
    assert rms < 5e-4, rms


def test_prescribed_motion_rate_at_step_start():
    """The hips' feed (rate at the step start): the chamber volumes lag by
    about half a step.  Measured: pressure RMS 2.0e-3 of peak, max 1.3e-2;
    limits 2e-2 and 0.1 (a bound on the coupling error, not an integrator
    tolerance; the secant feed above is 40x closer)."""
    t, ref, _, (z, _) = case()
    d = deviation(z, ref, LX)
    assert np.all(d["p_rms"] < 2e-2), d["p_rms"]
    assert np.all(d["p_max"] < 0.1), d["p_max"]
