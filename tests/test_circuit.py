"""The reference circuit against independent truths (issue 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrobiped.hydraulics.openloop import poppet_switches, simulate, static_state, valves_closed_inputs
from hydrobiped.hydraulics.circuit import (ACC_NAMES, K_POPPET_CD, MECH_PRESCRIBED, Circuit, Z_PA, Z_PB,
                                Z_PC, Z_Y, cylinder_force, pfcv_area)
from hydrobiped.params import Model

from reference_hybrid import (HybridReference, deviation, reference_for, sampled_inputs,
                              sweep_speed, two_tone_speed)

M = Model()
LX = M.pfcv.stroke


def acc(tr, name):
    return tr.acc[ACC_NAMES.index(name)]


# --------------------------------------------------------------- Radau truth
def test_valves_closed_matches_radau():
    """Valves closed, pump sweep 500 -> 2000 rpm over 3 s: the relief valves,
    the pressure floor and six or more poppet switches are reached.

    The reference sees the analytic speed, the kernel its 1 ms samples
    (interpolated linearly): feeding the reference the samples instead
    changes the result by 2e-6 of peak, far below the integration error.
    Achieved: pressure RMS 5.6e-5 / 6.6e-5 of peak (nodes A / B), max
    3.8e-4 / 4.2e-4, poppet 8.8e-5 of the stroke.  Limits (about 10x):
    7e-4, 4e-3, 1e-3."""
    T = 3.0
    n_of_t = sweep_speed(T)
    t = np.arange(0.0, T + 1e-9, 1e-3)
    u = sampled_inputs(t, n_of_t, 0.0, 0.0)
    z0 = static_state(M)
    tr = simulate(M, t, u, z0)
    ref = HybridReference(M, n_of_t, lambda t: 0.0, lambda t: 0.0).run(t, z0)
    assert np.allclose(ref.t, t)
    assert ref.n_events >= 6, "the run must exercise poppet switches and the floor"
    d = deviation(tr.data, ref, LX)
    assert d["peak"] > 20e6   # the relief valves were reached
    assert np.all(d["p_rms"] < 7e-4), d["p_rms"]
    assert np.all(d["p_max"] < 4e-3), d["p_max"]
    assert d["y"] < 1e-3, d["y"]


def test_bench_open_loop_matches_radau():
    """Valves open, pendulum load, two-tone pump drive for 4 s (the joint
    swings over 20 deg).  The reference sees the kernel's inputs exactly (the
    linear interpolant of the samples).

    Achieved: pressure RMS 2.1e-8 of peak, max 5.2e-8, joint 6.8e-7 deg.
    Radau's own error at rtol 1e-9 is of the same order (1.2e-7 of peak on
    a 2 s run against rtol 1e-10), so the limits (about 10x the larger of
    the two) are 1e-6, 2e-6 and 4e-5 deg."""
    T = 4.0
    t = np.arange(0.0, T + 1e-9, 1e-3)
    u = sampled_inputs(t, two_tone_speed, 1.0, 1.0)
    z0 = static_state(M)
    tr = simulate(M, t, u, z0)
    assert np.degrees(np.ptp(tr.theta)) > 20.0   # the joint really moved
    ref = reference_for(M, t, u).run(t, z0)
    d = deviation(tr.data, ref, LX)
    assert np.all(d["p_rms"] < 1e-6), d["p_rms"]
    assert np.all(d["p_max"] < 2e-6), d["p_max"]
    assert d["theta_deg"] < 4e-5, d["theta_deg"]


def test_finer_substep_converges():
    """A 5x finer sub-step changes the valves-closed run by 3.6e-5 of peak
    (RMS), about the deviation from Radau above; limit 4e-4."""
    t, u = valves_closed_inputs(duration=4.0)
    a = simulate(M, t, u)
    b = simulate(M.replace(**{"integration.max_substep": 5e-6}), t, u)
    peak = np.abs(b.data[:, :4]).max()
    rms = np.sqrt(np.mean((a.data[:, :4] - b.data[:, :4]) ** 2, axis=0))
    assert np.all(rms < 4e-4 * peak), rms / peak


# Mass balance: tests/test_reference_effects.py checks the kernel's pressures
# and volumes against the flows the independent reference integrates.


# --------------------------------------------------------------- components
@pytest.mark.parametrize("n", [600.0, 1500.0, -600.0, -1500.0])
def test_pump_relief_holds_set_plus_override(n):
    """Steady relief: the kernel's fixed point is the law itself (achieved
    5e-8 Pa); limit 1 Pa."""
    c = Circuit(M)
    c.reset()
    for _ in range(1500):
        c.step(n, 0.0, 0.0)
    q = M.pump.displacement * abs(n) / 60.0
    expect = M.pump_relief.set_pressure + q / M.pump_relief.override
    p = c.z[Z_PA] if n > 0 else c.z[Z_PB]
    assert p == pytest.approx(expect, abs=1.0)


@pytest.mark.parametrize("n", [8000.0, -8000.0])
def test_pump_speed_limit_clips_the_command(n):
    """A command beyond the speed limit runs the pump at the limit: the
    discharging port holds the relief setting plus the override of the
    limited flow D * 6000 rpm (achieved 5e-8 Pa; limit 1 Pa)."""
    c = Circuit(M)
    c.reset()
    for _ in range(800):
        c.step(n, 0.0, 0.0)
    q = M.pump.displacement * 6000.0 / 60.0
    expect = M.pump_relief.set_pressure + q / M.pump_relief.override
    p = c.z[Z_PA] if n > 0 else c.z[Z_PB]
    assert p == pytest.approx(expect, abs=1.0)


@pytest.mark.parametrize("x_mm,v", [(-1.5, -0.02), (-0.5, 0.03), (20.0, 0.05), (66.0, -0.1),
                                    (132.8, 0.04), (134.0, -0.01)])
def test_cylinder_force_law_with_end_stops_and_friction(x_mm, v):
    """The kernel's cylinder force against the reference's own law (written
    from the specification): pressure force, seal friction and the end stops
    (spring 1e7 N/m, damper 1e4 N s/m outside [0, 132] mm), which no bench
    motion reaches (the four-bar keeps x in 38.8 .. 102.5 mm)."""
    m = M.replace(effects={"cylinder_friction_coulomb": 40.0, "cylinder_friction_viscous": 300.0})
    pc, pr = 3.1e6, 1.7e6
    ref = HybridReference(m, lambda t: 0.0, lambda t: 0.0, lambda t: 0.0)
    expect = ref.cylinder_force(pc, pr, x_mm * 1e-3, v)
    got = cylinder_force(Circuit(m).P, x_mm * 1e-3, v, pc, pr)
    assert got == pytest.approx(expect, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("drilling_mm", [2.0, 5.0])
def test_pfcv_port_area_law(drilling_mm):
    """The kernel's PFCV port flow area against the reference's law,
    min(pi d2 lift, seat annulus, tank drilling), at lifts where each term is
    the smallest.  With the nominal 2 mm drilling (3.14 mm^2) the seat
    annulus (12.6 mm^2) is never the smallest, so no run depends on the rod
    diameter; a 5 mm drilling (19.6 mm^2) makes it the limit."""
    m = M.replace(**{"pfcv.tank_passage_diameter": drilling_mm * 1e-3})
    ref = HybridReference(m, lambda t: 0.0, lambda t: 0.0, lambda t: 0.0)
    P = Circuit(m).P
    for lift_mm in (0.0, 0.03, 0.15, 0.4, 0.8, 1.5, 2.0):
        lift = lift_mm * 1e-3
        got = P[K_POPPET_CD] * pfcv_area(P, lift)
        assert got == pytest.approx(ref.pfcv_cda(lift), rel=1e-12, abs=0.0), lift_mm
    annulus = math.pi / 4 * (m.pfcv.seat_diameter ** 2 - m.pfcv.rod_diameter ** 2)
    at_full = ref.pfcv_cda(2e-3) / m.pfcv.cd
    assert (at_full == pytest.approx(annulus)) == (drilling_mm == 5.0)


def test_variable_relief_holds_set_plus_override():
    """Joint held still, valve 1b open, pump discharging at B: node C rises to
    the VRV1 set pressure plus override while VRV1 takes the pump flow."""
    c = Circuit(M, mode=MECH_PRESCRIBED)
    c.reset(y=LX)
    n = -800.0
    for _ in range(3000):
        c.set_joint(0.0, 0.0)
        c.step(n, 0.0, 1.0)
    q = M.pump.displacement * abs(n) / 60.0
    expect = M.variable_relief.set_pressure + q / M.variable_relief.override
    assert c.z[Z_PC] == pytest.approx(expect, abs=1.0)


def test_pfcv_connects_low_pressure_port_and_switches_after_reversal():
    c = Circuit(M)
    c.reset(y=LX / 2)
    for _ in range(500):
        c.step(1000.0, 0.0, 0.0)
    # discharge at A: A high, poppet seated on A (y = 0), B open to tank
    assert c.z[Z_PA] > 20e6 and abs(c.z[Z_PB]) < 0.1e6
    assert c.z[Z_Y] == 0.0
    for _ in range(600):
        c.step(-1000.0, 0.0, 0.0)
    assert c.z[Z_Y] == LX and c.z[Z_PB] > 20e6


@pytest.mark.parametrize("n,expect_ms", [(500, 340), (1000, 170), (2000, 90)])
def test_pfcv_switch_times_of_spec(n, expect_ms):
    """SPEC 1: pump at +n for 0.5 s, then -n: poppet reaches Lx ~340/170/90 ms
    after the step (including the decompression of node A)."""
    dt = 1e-3
    t = np.arange(0.0, 1.5, dt)
    u = np.zeros((t.size, 3))
    u[:, 0] = np.where(t < 0.5, n, -n)
    u[t.size // 3, 0] = n   # exact step at 0.5 s (sample 500 still +n)
    tr = simulate(M, t, u, static_state(M))
    sw = [s for s in poppet_switches(t, tr.y, LX) if s[1] == "B"]
    assert sw, "poppet never reached Lx"
    ms = (sw[0][0] - 0.5) * 1e3
    assert ms == pytest.approx(expect_ms, rel=0.1)


def test_pfcv_stalls_at_200_rpm():
    t = np.arange(0.0, 2.5, 1e-3)
    u = np.zeros((t.size, 3))
    u[:, 0] = np.where(t <= 0.5, 200.0, -200.0)
    tr = simulate(M, t, u, static_state(M))
    y_end = tr.y[-1]
    assert 0.05 * LX < y_end < 0.95 * LX
    assert np.all(np.abs(np.diff(tr.y[-300:])) == 0.0)   # at rest, both ports open


@pytest.mark.parametrize("direction", ["extend", "retract"])
def test_pfcv_takes_the_rod_area_imbalance(direction):
    """Steady motion: the PFCV supplies (extension) or takes (retraction)
    (1 - alpha) of the cap flow A_c*|dx|.

    A viscous load (no gravity, 20 N m s/rad) makes the motion steady and
    always resisted, so the poppet stays seated on the loaded side."""
    m = M.replace(load={"mass": 0.0, "damping": 20.0})
    n = -300.0 if direction == "extend" else 300.0
    th0, y0 = (math.radians(10.0), LX) if direction == "extend" else (math.radians(-35.0), 0.0)
    t = np.arange(0.0, 1.0, 1e-3)
    u = np.ones((t.size, 3))
    u[:, 0] = n
    tr = simulate(m, t, u, static_state(m, th0, y0))
    i0 = 400                                   # 0.4 s .. 1.0 s: steady motion
    win = simulate(m, t[i0:] - t[i0], u[i0:], tr.data[i0, :9])
    assert np.ptp(win.y) == 0.0 and win.y[0] == (LX if direction == "extend" else 0.0)
    dx = win.x[-1] - win.x[0]
    assert abs(dx) > 5e-3
    pfcv = acc(win, "pfcv_a") + acc(win, "pfcv_b")    # out of the circuit to tank
    expected = -(1 - m.cylinder.alpha) * m.cylinder.cap_area * dx   # dx>0: refill
    comp = sum(acc(win, f"comp_{k}") for k in "abcr")   # oil stored by compression
    assert sum(acc(win, k) for k in ("relief_a", "relief_b", "vrv1", "vrv2")) == 0.0
    assert pfcv == pytest.approx(expected - comp, rel=1e-6)
    assert pfcv == pytest.approx(expected, rel=0.03)


def test_determinism():
    t, u = valves_closed_inputs(duration=2.0)
    a = simulate(M, t, u)
    b = simulate(M, t, u)
    assert np.array_equal(a.data, b.data)


def test_circuit_step_equals_simulate():
    """The stateful Circuit.step (held inputs) is the same kernel as simulate."""
    c = Circuit(M)
    c.reset()
    t = np.arange(0, 0.5, 1e-3)
    u = np.zeros((t.size, 3))
    u[:, 0] = 800.0
    u[:, 1:] = 0.3
    for _ in range(t.size - 1):
        c.step(800.0, 0.3, 0.3)
    tr = simulate(M, t, u)
    assert np.allclose(c.z, tr.data[-1, :9], rtol=1e-9, atol=1e-12)


def test_pressure_floor_is_held():
    t, u = valves_closed_inputs(duration=12.0)
    tr = simulate(M, t, u)
    floor = M.oil.pressure_floor
    assert tr.p_a.min() >= floor and tr.p_b.min() >= floor
    assert np.isclose(tr.p_a.min(), floor)       # the floor was reached (cavitation)
    assert acc(tr, "cav_a") > 0 and acc(tr, "cav_b") > 0


# --------------------------------------------------------- implicit scheme
@pytest.mark.parametrize("effects", [{}, {"entrained_air": 0.01, "pump_leakage": 1e-12,
                                         "internal_leakage": 2e-12,
                                         "cylinder_friction_coulomb": 40.0,
                                         "cylinder_friction_viscous": 300.0}])
def test_implicit_jacobian_against_finite_differences(effects):
    """The implicit scheme's analytic Jacobian of (p_A, p_B, p_C, p_R, theta,
    omega)' against central differences of the kernel's own derivatives, at
    random states (orifices near and far from dp_cr, reliefs open, the
    poppet mid-stroke, valves part open).  Achieved: 6e-8 of each column's
    largest entry (the FD's own error); limit about 1e-4."""
    from hydrobiped.hydraulics.circuit import NFLOW, NW, _jacobian, _rhs
    m = M.replace(effects=effects)
    c = Circuit(m)
    rng = np.random.default_rng(3)
    fl, f1, f2 = np.empty(NFLOW), np.empty(NW), np.empty(NW)
    J = np.empty((NW, NW))
    scale = np.array([1e3, 1e3, 1e3, 1e3, 1e-4, 1e-3])  # FD steps: Pa, rad, rad/s
    for trial in range(20):
        w = np.array([*rng.uniform(-5e4, 2.3e7, 4), rng.uniform(-0.9, 0.7), rng.uniform(-3, 3)])
        if trial % 3 == 0:
            w[1] = w[0] + rng.uniform(-3e3, 3e3)     # an orifice near dp -> 0
            w[3] = w[0] + rng.uniform(-3e3, 3e3)
        y, n, ua, ub = rng.uniform(0, LX), rng.uniform(-3000, 3000), rng.uniform(), rng.uniform()
        _jacobian(c.P, c.g, w, y, n, ua, ub, 0, fl, J)
        for j in range(NW):
            e = np.zeros(NW)
            e[j] = scale[j] * (1e-3 if j < 4 and abs(w[1] - w[0]) < 5e3 else 1.0)
            _rhs(c.P, c.g, w + e, y, n, ua, ub, 0, fl, f1)
            _rhs(c.P, c.g, w - e, y, n, ua, ub, 0, fl, f2)
            fd = (f1 - f2) / (2 * e[j])
            tol = 1e-4 * (np.abs(fd) + np.abs(J[:, j]).max() * 1e-3 + 1e-30)
            assert np.all(np.abs(J[:, j] - fd) <= tol + 1e-4 * np.abs(fd).max()), (trial, j)


def _poppet_fine(P, y, yd, f0, f1, h, nsub=200000):
    """The explicit kernel's own semi-implicit poppet step at h / nsub (its
    error halves with the step) under the linearly varying force."""
    from hydrobiped.hydraulics.circuit import K_POPPET_BALL_AREA, _poppet
    ap = P[K_POPPET_BALL_AREA]
    for i in range(nsub):
        f = f0 + (f1 - f0) * (i + 0.5) / nsub
        y, yd = _poppet(P, y, yd, 0.0, f / ap, h / nsub)
    return y, yd


@pytest.mark.parametrize("y0,yd0,f0,f1", [
    (0.0, 0.0, 0.0, 30.0),          # breaks away inside the step
    (1e-3, 0.02, 25.0, 25.0),       # slides, constant force
    (1.9e-3, 0.05, 20.0, 10.0),     # arrives on seat B inside the step
    (1e-3, 0.004, -30.0, -30.0),    # stops (Karnopp) then reverses
    (1e-3, 0.0, 0.5, -0.5),         # stays stuck inside the friction band
])
def test_implicit_poppet_closed_form_against_fine_integration(y0, yd0, f0, f1):
    """The closed-form poppet with located events over a 5 ms step against
    200,000 sub-steps of the explicit kernel's poppet.  Achieved: 8e-11 m,
    6e-9 m/s (the fine run's own first-order error); limits 1e-9 m, 1e-6 m/s (of a 2 mm stroke, ~50 mm/s)."""
    from hydrobiped.hydraulics.circuit import _poppet_exact
    P = Circuit(M).P
    h = 5e-3
    y, yd, _ = _poppet_exact(P, y0, yd0, f0, f1, h)
    yr, ydr = _poppet_fine(P, y0, yd0, f0, f1, h)
    assert y == pytest.approx(yr, abs=1e-9)
    assert yd == pytest.approx(ydr, abs=1e-6)


def test_implicit_takes_one_substep_per_control_step():
    """The valves-closed sweep with the implicit scheme: one TR-BDF2 sub-step
    per 1 ms step except where a poppet seat event or a floor contact cuts
    it, or the error control shortens it (measured: 12,115 sub-steps for
    12,000 steps)."""
    from hydrobiped.hydraulics.circuit import NACC, advance, with_integrator
    m = with_integrator(M, "implicit")
    c = Circuit(m)
    t, u = valves_closed_inputs(duration=12.0)
    z = static_state(m)
    accs = np.zeros(NACC)
    total = sum(advance(z, u[k - 1], u[k], c.P, c.g, 1e-3, c.max_h, 0, accs)
                for k in range(1, t.size))
    assert t.size - 1 <= total < 1.02 * (t.size - 1), total


def test_pack_fills_every_named_slot():
    """One name per slot of the packed parameter array, every slot filled
    (pack starts from nan), and each K_ constant indexes its own name."""
    from hydrobiped.hydraulics import circuit as C
    from hydrobiped.params import load_model
    assert len(C.PARAM_NAMES) == C.NPARAM
    P = C.pack(load_model())
    missing = [C.PARAM_NAMES[i] for i in np.flatnonzero(~np.isfinite(P))]
    assert not missing, missing
    for i, name in enumerate(C.PARAM_NAMES):
        assert getattr(C, "K_" + name.upper()) == i
