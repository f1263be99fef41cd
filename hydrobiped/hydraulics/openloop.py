"""The reference bench (docs/model.md, Bench) driven open-loop: initial states,
input patterns and a compiled simulation loop over sampled inputs.

Closed-loop experiments (controllers) live in :mod:`hydrobiped.control.experiments`;
this module is the part that replay, make-data and the tests share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hydrobiped.hydraulics.circuit import (MECH_BENCH, MECH_PRESCRIBED, NACC, NZ, Z_N, Z_OM, Z_PA, Z_PB,
                      Z_PC, Z_PR, Z_TH, Z_Y, advance, cylinder_force, pack)
from hydrobiped.hydraulics.linkage import geometry_array, kinematics
from hydrobiped.params import Model

__all__ = [
    "static_state", "simulate", "Trace", "valves_closed_inputs",
    "poppet_switches", "settle", "trace_force",
]

# columns of the recorded trace
TRACE_COLUMNS = ("p_a", "p_b", "p_c", "p_r", "y", "yd", "n", "theta", "omega", "x")


@dataclass
class Trace:
    """Sampled plant signals, SI (Pa, m, rpm, rad); ``t`` in s."""
    t: np.ndarray
    data: np.ndarray          # shape (len(t), len(TRACE_COLUMNS))
    u: np.ndarray             # inputs (n_cmd rpm, valve_1a, valve_1b) per sample
    acc: np.ndarray           # flow accumulators at the end (circuit.ACC_NAMES)

    def __getattr__(self, name: str) -> np.ndarray:
        if name in TRACE_COLUMNS:
            return self.data[:, TRACE_COLUMNS.index(name)]
        raise AttributeError(name)


def static_state(model: Model, theta0: float = 0.0, y0: float | None = None) -> np.ndarray:
    """Initial state (docs/model.md, Bench): at rest, pump stopped, load held statically.

    theta0 > 0: the rod chamber and node A hold the load, poppet at 0;
    theta0 < 0: the cap chamber and node B hold it, poppet at Lx; other
    nodes at 0.  ``y0`` overrides the poppet position when given.
    """
    z = np.zeros(NZ)
    z[Z_TH] = theta0
    g = geometry_array(model.linkage)
    _, dxdth, *_ = kinematics(g, theta0)
    ld = model.load
    tau_g = ld.mass * ld.gravity * ld.arm * math.sin(theta0)   # torque to hold, N m
    # cylinder must give tau = F dx/dtheta = +tau_g  ->  F = tau_g / dxdth
    force = tau_g / dxdth
    if force < 0.0:      # retracting force: rod side
        p = -force / model.cylinder.rod_area
        z[Z_PR] = z[Z_PA] = p
        z[Z_Y] = 0.0
    elif force > 0.0:
        p = force / model.cylinder.cap_area
        z[Z_PC] = z[Z_PB] = p
        z[Z_Y] = model.pfcv.stroke
    if y0 is not None:
        z[Z_Y] = min(max(y0, 0.0), model.pfcv.stroke)
    return z


@njit(cache=True)
def _run(z, U, t, P, g, max_h, mode, acc, out):
    """Advance over the sample times ``t`` with inputs ``U`` (rows per sample,
    linearly interpolated between samples); record the state per sample."""
    n = t.shape[0]
    for k in range(n):
        if k > 0:
            advance(z, U[k - 1], U[k], P, g, t[k] - t[k - 1], max_h, mode, acc)
        x = kinematics(g, z[7])[0]
        for j in range(9):
            out[k, j] = z[j]
        out[k, 9] = x


def simulate(model: Model, t: np.ndarray, u: np.ndarray, z0: np.ndarray | None = None,
             mode: int = MECH_BENCH) -> Trace:
    """Simulate the bench open-loop over sample times ``t`` (s) with inputs
    ``u[k] = (pump speed command rpm, valve 1a, valve 1b)``.

    The commands are interpolated linearly between samples (docs/model.md, Data format).
    ``z0`` defaults to :func:`static_state` at theta = 0.
    """
    t = np.ascontiguousarray(t, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    if u.shape != (t.shape[0], 3):
        raise ValueError(f"inputs must have shape ({t.shape[0]}, 3), got {u.shape}")
    z = static_state(model) if z0 is None else np.array(z0, dtype=np.float64)
    acc = np.zeros(NACC)
    out = np.empty((t.shape[0], len(TRACE_COLUMNS)))
    _run(z, u, t, pack(model), geometry_array(model.linkage),
         model.integration.max_substep, mode, acc, out)
    return Trace(t=t, data=out, u=u, acc=acc)


def settle(model: Model, z0: np.ndarray, u0, duration: float = 0.1) -> np.ndarray:
    """Hold the joint still and run the circuit at inputs ``u0`` for
    ``duration`` s; return the settled state (joint unchanged)."""
    z = np.array(z0, dtype=np.float64)
    th = z[Z_TH]
    z[Z_OM] = 0.0
    if duration > 0.0:
        n = max(2, int(round(duration / model.integration.control_period)) + 1)
        tt = np.linspace(0.0, duration, n)
        uu = np.tile(np.asarray(u0, dtype=np.float64), (n, 1))
        tr = simulate(model, tt, uu, z, mode=MECH_PRESCRIBED)
        z = tr.data[-1, :NZ].copy()
    z[Z_TH], z[Z_OM] = th, 0.0
    z[Z_N] = float(np.clip(u0[0], -model.pump.speed_limit, model.pump.speed_limit)) \
        if model.effects.motor_lag == 0.0 else 0.0
    return z


def valves_closed_inputs(duration: float = 12.0, dt: float = 1e-3,
                         n_start: float = 300.0, n_end: float = 2000.0,
                         f_start: float = 0.2, f_end: float = 1.0):
    """The Fig. 7 pattern: valves 1a/1b closed, pump speed a sine whose
    amplitude (``n_start`` -> ``n_end`` rpm) and frequency (``f_start`` ->
    ``f_end`` Hz) rise linearly over ``duration``.  Returns (t, u)."""
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    s = t / duration
    amp = n_start + (n_end - n_start) * s
    phase = 2.0 * math.pi * (f_start * t + 0.5 * (f_end - f_start) * t * t / duration)
    u = np.zeros((t.size, 3))
    u[:, 0] = amp * np.sin(phase)
    return t, u


def poppet_switches(t: np.ndarray, y: np.ndarray, stroke: float, tol: float = 1e-9):
    """Times at which the poppet arrives on a seat it was not on before.

    Returns a list of (time s, seat) with seat "A" (y = 0, port A closed)
    or "B" (y = Lx, port B closed).
    """
    out = []
    state = None
    for ti, yi in zip(t, y):
        s = "A" if yi <= tol else ("B" if yi >= stroke - tol else None)
        if s is not None and s != state:
            if state is not None or ti > t[0]:
                out.append((float(ti), s))
            state = s
    return out


def trace_force(model: Model, tr: Trace) -> np.ndarray:
    """Cylinder force per sample of a trace, N: the plant's own law (pressure
    areas, friction and end stops; ``circuit.cylinder_force``)."""
    P = pack(model)
    g = geometry_array(model.linkage)
    out = np.empty(tr.t.size)
    for i, (x, th, om, pc, pr) in enumerate(zip(tr.x, tr.theta, tr.omega, tr.p_c, tr.p_r)):
        out[i] = cylinder_force(P, x, kinematics(g, th)[1] * om, pc, pr)
    return out
