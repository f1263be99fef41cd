"""Reference hydraulic direct-drive circuit (docs/model.md, Circuit) and its integrator.

Topology (port A feeds the rod side, port B the cap side)::

    tank -- PFCV --+-- node A -- valve 1a -- node R (rod)  -- VRV2 -- tank
                   |     ^ pump v
                   +-- node B -- valve 1b -- node C (cap)  -- VRV1 -- tank
    node A -- RV_A -- tank,  node B -- RV_B -- tank

State vector ``z`` (SI), see the ``Z_*`` indices:

====  =========================================================
 0-3  p_A, p_B, p_C, p_R  node pressures, Pa (gauge)
 4    y   PFCV poppet position, m (0: port A seated, Lx: port B seated)
 5    yd  poppet velocity, m/s
 6    n   actual pump speed, rpm (equals the command without motor lag)
 7    theta  joint angle, rad
 8    omega  joint rate, rad/s
====  =========================================================

Inputs ``u`` = (pump speed command rpm, valve 1a opening, valve 1b opening).

Numerics (docs/circuit.md, "Integrators").  Every node has a stiff orifice
path (valves 1a/1b, PFCV ports: at dp -> 0 the smoothed orifice has a
conductance ~2e-9 m^3/(s Pa), a time constant V/(K G) of about 25-50 us),
while the mechanics (poppet 0.2 s, load 2-3 Hz) are slow.  :func:`advance`
runs one of two schemes, chosen by ``integration.implicit_substep``:

* explicit (0, the default and the reference; :func:`_advance_explicit`):
  equal sub-steps of at most ``integration.max_substep`` (25 us); Heun's
  method for pressures, pump speed and joint (stable for lambda*h < 2, the
  stiffest case has lambda ~5.5e4/s, so lambda*h <~ 1.4); the pressure
  floor as a projection whose created volume is booked as cavitation; the
  poppet by semi-implicit Euler with exact zero-band Karnopp stick-slip and
  inelastic stops;
* implicit (> 0; :func:`_advance_implicit`): L-stable TR-BDF2 on pressures
  and joint with Newton and the analytic Jacobian, sub-steps up to 1 ms
  chosen by an embedded error estimate and cut at poppet seat events and
  floor contacts, a node on the floor held there as a constraint, and the
  poppet in closed form between events located inside the step.

Each sub-step books every flow into an accumulator so that mass balance can
be checked exactly (``ACC_*``).  Accuracy is checked against scipy Radau
(rtol 1e-9) with an event-driven hybrid model in ``tests/``.

Two mechanical modes: ``MECH_BENCH`` integrates the reference pendulum load
(docs/model.md, Bench); ``MECH_PRESCRIBED`` moves the joint at the given constant rate over
the step (the joint belongs to MuJoCo, which calls :func:`advance` once per
physics step and applies ``tau = F * dx/dtheta``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from hydrobiped.hydraulics.laws import (P_ATM, bulk_modulus_eff, orifice_dflow, orifice_flow_k,
                                        relief_flow)
from hydrobiped.hydraulics.linkage import geometry_array, kinematics
from hydrobiped.params import Model

__all__ = [
    "Z_PA", "Z_PB", "Z_PC", "Z_PR", "Z_Y", "Z_YD", "Z_N", "Z_TH", "Z_OM", "NZ",
    "MECH_BENCH", "MECH_PRESCRIBED", "pack", "advance", "cylinder_force",
    "Circuit", "Flows", "PARAM_NAMES", "ACC_NAMES", "NACC", "NFLOW", "INTEGRATORS", "IMPLICIT_SUBSTEP",
    "integrator_of", "with_integrator",
]

Z_PA, Z_PB, Z_PC, Z_PR, Z_Y, Z_YD, Z_N, Z_TH, Z_OM = range(9)
NZ = 9
MECH_BENCH = 0
MECH_PRESCRIBED = 1

# The packed parameter array P of the kernels: one slot per name (SI units,
# docs/architecture.md); pack() fills every slot (tests/test_circuit.py).
PARAM_NAMES = tuple(n.lower() for n in (
    "PUMP_DISPLACEMENT",
    "PUMP_SPEED_LIMIT",
    "RELIEF_SET",
    "RELIEF_OVERRIDE",
    "VARIABLE_RELIEF_SET",
    "VARIABLE_RELIEF_OVERRIDE",
    "CAP_AREA",
    "ROD_AREA",
    "CYLINDER_STROKE",
    "END_STOP_STIFFNESS",
    "END_STOP_DAMPING",
    "VOLUME_A",
    "VOLUME_B",
    "VOLUME_CAP0",
    "VOLUME_ROD0",
    "BULK_MODULUS",
    "OIL_DENSITY",
    "PRESSURE_FLOOR",
    "VALVE_CD_AREA",
    "VALVE_DP_CRITICAL",
    "POPPET_BALL_AREA",
    "POPPET_SEAT_DIAMETER",
    "POPPET_SEAT_ANNULUS",
    "POPPET_TANK_AREA",
    "POPPET_STROKE",
    "POPPET_MASS",
    "POPPET_DAMPING",
    "POPPET_FRICTION",
    "POPPET_CD",
    "LOAD_MASS",
    "LOAD_ARM",
    "LOAD_INERTIA",
    "LOAD_DAMPING",
    "GRAVITY",
    "INTERNAL_LEAKAGE",
    "PUMP_LEAKAGE",
    "ENTRAINED_AIR",
    "FRICTION_COULOMB",
    "FRICTION_VISCOUS",
    "MOTOR_LAG",
    "IMPLICIT_SUBSTEP",
))
(K_PUMP_DISPLACEMENT, K_PUMP_SPEED_LIMIT, K_RELIEF_SET, K_RELIEF_OVERRIDE,
 K_VARIABLE_RELIEF_SET, K_VARIABLE_RELIEF_OVERRIDE, K_CAP_AREA, K_ROD_AREA,
 K_CYLINDER_STROKE, K_END_STOP_STIFFNESS, K_END_STOP_DAMPING, K_VOLUME_A, K_VOLUME_B,
 K_VOLUME_CAP0, K_VOLUME_ROD0, K_BULK_MODULUS, K_OIL_DENSITY, K_PRESSURE_FLOOR,
 K_VALVE_CD_AREA, K_VALVE_DP_CRITICAL, K_POPPET_BALL_AREA, K_POPPET_SEAT_DIAMETER,
 K_POPPET_SEAT_ANNULUS, K_POPPET_TANK_AREA, K_POPPET_STROKE, K_POPPET_MASS,
 K_POPPET_DAMPING, K_POPPET_FRICTION, K_POPPET_CD, K_LOAD_MASS, K_LOAD_ARM, K_LOAD_INERTIA,
 K_LOAD_DAMPING, K_GRAVITY, K_INTERNAL_LEAKAGE, K_PUMP_LEAKAGE, K_ENTRAINED_AIR,
 K_FRICTION_COULOMB, K_FRICTION_VISCOUS, K_MOTOR_LAG, K_IMPLICIT_SUBSTEP, NPARAM) = range(len(PARAM_NAMES) + 1)

ACC_NAMES = (
    "pump",          # pump displacement flow B -> A
    "pump_leak",     # pump leakage A -> B
    "relief_a",      # RV_A out of A
    "relief_b",      # RV_B out of B
    "pfcv_a",        # PFCV port A, node A -> tank (negative: refill)
    "pfcv_b",        # PFCV port B, node B -> tank
    "valve_1a",      # A -> R
    "valve_1b",      # B -> C
    "vrv1",          # VRV1 out of C
    "vrv2",          # VRV2 out of R
    "internal_leak",  # C -> R
    "cap_swept",     # A_c * dx  (volume swept into the cap chamber)
    "rod_swept",     # A_r * dx
    "cav_a", "cav_b", "cav_c", "cav_r",  # volume created by the floor projection
    "comp_a", "comp_b", "comp_c", "comp_r",  # integral of V/K dp (compression)
)
NACC = len(ACC_NAMES)
(ACC_PUMP, ACC_PUMP_LEAK, ACC_RELIEF_A, ACC_RELIEF_B, ACC_PFCV_A, ACC_PFCV_B, ACC_VALVE_1A,
 ACC_VALVE_1B, ACC_VRV1, ACC_VRV2, ACC_INTERNAL_LEAK, ACC_CAP_SWEPT, ACC_ROD_SWEPT,
 ACC_CAV_A, ACC_CAV_B, ACC_CAV_C, ACC_CAV_R,
 ACC_COMP_A, ACC_COMP_B, ACC_COMP_C, ACC_COMP_R) = range(NACC)
NFLOW = ACC_ROD_SWEPT + 1     # the flows a derivative evaluation fills (pump .. rod_swept)

INTEGRATORS = ("explicit", "implicit")
IMPLICIT_SUBSTEP = 1e-3       # s, the implicit scheme's sub-step when none is set


def pack(model: Model) -> np.ndarray:
    """Pack a :class:`Model` into the flat SI parameter array of the kernels."""
    m = model
    P = np.full(NPARAM, np.nan)       # a slot left unfilled stays nan
    P[K_PUMP_DISPLACEMENT] = m.pump.displacement
    P[K_PUMP_SPEED_LIMIT] = m.pump.speed_limit
    P[K_RELIEF_SET] = m.pump_relief.set_pressure
    P[K_RELIEF_OVERRIDE] = m.pump_relief.override
    P[K_VARIABLE_RELIEF_SET] = m.variable_relief.set_pressure
    P[K_VARIABLE_RELIEF_OVERRIDE] = m.variable_relief.override
    P[K_CAP_AREA] = m.cylinder.cap_area
    P[K_ROD_AREA] = m.cylinder.rod_area
    P[K_CYLINDER_STROKE] = m.cylinder.stroke
    P[K_END_STOP_STIFFNESS] = m.cylinder.end_stop_stiffness
    P[K_END_STOP_DAMPING] = m.cylinder.end_stop_damping
    P[K_VOLUME_A] = m.volumes.node_a
    P[K_VOLUME_B] = m.volumes.node_b
    P[K_VOLUME_CAP0] = m.volumes.cap_hose + m.volumes.cap_dead
    P[K_VOLUME_ROD0] = m.volumes.rod_hose + m.volumes.rod_dead
    P[K_BULK_MODULUS] = m.oil.bulk_modulus
    P[K_OIL_DENSITY] = m.oil.density
    P[K_PRESSURE_FLOOR] = m.oil.pressure_floor
    P[K_VALVE_CD_AREA] = m.valves.cd_area_max
    P[K_VALVE_DP_CRITICAL] = m.valves.dp_critical
    P[K_POPPET_BALL_AREA] = m.pfcv.ball_area
    P[K_POPPET_SEAT_DIAMETER] = m.pfcv.seat_diameter
    P[K_POPPET_SEAT_ANNULUS] = m.pfcv.seat_annulus_area
    P[K_POPPET_TANK_AREA] = m.pfcv.tank_passage_area
    P[K_POPPET_STROKE] = m.pfcv.stroke
    P[K_POPPET_MASS] = m.pfcv.mass
    P[K_POPPET_DAMPING] = m.pfcv.viscous
    P[K_POPPET_FRICTION] = m.pfcv.friction
    P[K_POPPET_CD] = m.pfcv.cd
    P[K_LOAD_MASS] = m.load.mass
    P[K_LOAD_ARM] = m.load.arm
    P[K_LOAD_INERTIA] = m.load.inertia
    P[K_LOAD_DAMPING] = m.load.damping
    P[K_GRAVITY] = m.load.gravity
    P[K_INTERNAL_LEAKAGE] = m.effects.internal_leakage
    P[K_PUMP_LEAKAGE] = m.effects.pump_leakage
    P[K_ENTRAINED_AIR] = m.effects.entrained_air
    P[K_FRICTION_COULOMB] = m.effects.cylinder_friction_coulomb
    P[K_FRICTION_VISCOUS] = m.effects.cylinder_friction_viscous
    P[K_MOTOR_LAG] = m.effects.motor_lag
    P[K_IMPLICIT_SUBSTEP] = m.integration.implicit_substep
    return P


def integrator_of(model: Model) -> str:
    """The scheme :func:`advance` takes for ``model``: "explicit" or "implicit"."""
    return "implicit" if model.integration.implicit_substep > 0.0 else "explicit"


def with_integrator(model: Model, name: str) -> Model:
    """``model`` with the integrator ``name`` ("explicit": Heun sub-steps of
    ``integration.max_substep``, the reference; "implicit": TR-BDF2 with
    sub-steps of ``integration.implicit_substep``, or :data:`IMPLICIT_SUBSTEP`
    when the model sets none).  Unchanged when it already uses it."""
    if name not in INTEGRATORS:
        raise ValueError(f"unknown integrator {name!r} (known: {', '.join(INTEGRATORS)})")
    if name == integrator_of(model):
        return model
    h = 0.0 if name == "explicit" else IMPLICIT_SUBSTEP
    return model.replace(**{"integration.implicit_substep": h})


@njit(cache=True)
def pfcv_area(P, lift):
    """PFCV port flow area A(lift) = min(pi d2 lift, annulus, tank passage)."""
    if lift <= 0.0:
        return 0.0
    a = math.pi * P[K_POPPET_SEAT_DIAMETER] * lift
    if P[K_POPPET_SEAT_ANNULUS] < a:
        a = P[K_POPPET_SEAT_ANNULUS]
    if P[K_POPPET_TANK_AREA] < a:
        a = P[K_POPPET_TANK_AREA]
    return a


@njit(cache=True)
def cylinder_force(P, x, v, pc, pr):
    """Cylinder force on the linkage, N, positive extending:
    F = p_C A_c - p_R A_r - friction(v) + end-stop force."""
    f = pc * P[K_CAP_AREA] - pr * P[K_ROD_AREA]
    if P[K_FRICTION_COULOMB] != 0.0 or P[K_FRICTION_VISCOUS] != 0.0:
        f -= P[K_FRICTION_COULOMB] * math.tanh(v / 1e-3) + P[K_FRICTION_VISCOUS] * v
    if x < 0.0:
        f += -P[K_END_STOP_STIFFNESS] * x - P[K_END_STOP_DAMPING] * v
    elif x > P[K_CYLINDER_STROKE]:
        f += -P[K_END_STOP_STIFFNESS] * (x - P[K_CYLINDER_STROKE]) - P[K_END_STOP_DAMPING] * v
    return f


@njit(cache=True, inline="always")
def _derivs(P, g, pa, pb, pc, pr, y, n, th, om, ua, ub, mode, fl):
    """Pressure and joint derivatives; fills the 13 flows (``ACC_PUMP`` ..
    ``ACC_ROD_SWEPT``) into ``fl``."""
    x, dxdth, _, _, _, _, _ = kinematics(g, th)
    cta, ctb = _pfcv_cda(P, y)
    return _derivs_at(P, x, dxdth, cta, ctb, pa, pb, pc, pr, n, th, om, ua, ub, mode, fl)


@njit(cache=True, inline="always")
def _pfcv_cda(P, y):
    """The PFCV's two port CdA (to tank from node A, from node B) at poppet ``y``."""
    return (P[K_POPPET_CD] * pfcv_area(P, y),
            P[K_POPPET_CD] * pfcv_area(P, P[K_POPPET_STROKE] - y))


@njit(cache=True, inline="always")
def _derivs_at(P, x, dxdth, cta, ctb, pa, pb, pc, pr, n, th, om, ua, ub, mode, fl):
    """:func:`_derivs` with the four-bar's ``x``, ``dx/dtheta`` at ``th`` and
    the PFCV's port CdA (:func:`_pfcv_cda`) given."""
    dpcr = P[K_VALVE_DP_CRITICAL]
    krho, dpcr2 = math.sqrt(2.0 / P[K_OIL_DENSITY]), dpcr * dpcr
    v = dxdth * om
    qp = P[K_PUMP_DISPLACEMENT] * n / 60.0
    qpl = P[K_PUMP_LEAKAGE] * (pa - pb)
    qrva = relief_flow(pa, P[K_RELIEF_SET], P[K_RELIEF_OVERRIDE])
    qrvb = relief_flow(pb, P[K_RELIEF_SET], P[K_RELIEF_OVERRIDE])
    qta = orifice_flow_k(cta, pa, krho, dpcr2)
    qtb = orifice_flow_k(ctb, pb, krho, dpcr2)
    q1a = orifice_flow_k(ua * P[K_VALVE_CD_AREA], pa - pr, krho, dpcr2)
    q1b = orifice_flow_k(ub * P[K_VALVE_CD_AREA], pb - pc, krho, dpcr2)
    qv1 = relief_flow(pc, P[K_VARIABLE_RELIEF_SET], P[K_VARIABLE_RELIEF_OVERRIDE])
    qv2 = relief_flow(pr, P[K_VARIABLE_RELIEF_SET], P[K_VARIABLE_RELIEF_OVERRIDE])
    qil = P[K_INTERNAL_LEAKAGE] * (pc - pr)
    ac, ar = P[K_CAP_AREA], P[K_ROD_AREA]
    vc = P[K_VOLUME_CAP0] + ac * x
    vr = P[K_VOLUME_ROD0] + ar * (P[K_CYLINDER_STROKE] - x)
    kb, air = P[K_BULK_MODULUS], P[K_ENTRAINED_AIR]
    dpa = bulk_modulus_eff(pa, kb, air) / P[K_VOLUME_A] * (qp - qpl - qrva - qta - q1a)
    dpb = bulk_modulus_eff(pb, kb, air) / P[K_VOLUME_B] * (-qp + qpl - qrvb - qtb - q1b)
    dpc = bulk_modulus_eff(pc, kb, air) / vc * (q1b - qv1 - qil - ac * v)
    dpr = bulk_modulus_eff(pr, kb, air) / vr * (q1a - qv2 + qil + ar * v)
    if mode == MECH_BENCH:
        f = cylinder_force(P, x, v, pc, pr)
        inertia = P[K_LOAD_INERTIA] + P[K_LOAD_MASS] * P[K_LOAD_ARM] * P[K_LOAD_ARM]
        tau = f * dxdth - P[K_LOAD_MASS] * P[K_GRAVITY] * P[K_LOAD_ARM] * math.sin(th) - P[K_LOAD_DAMPING] * om
        dom = tau / inertia
    else:
        dom = 0.0
    fl[ACC_PUMP] = qp
    fl[ACC_PUMP_LEAK] = qpl
    fl[ACC_RELIEF_A] = qrva
    fl[ACC_RELIEF_B] = qrvb
    fl[ACC_PFCV_A] = qta
    fl[ACC_PFCV_B] = qtb
    fl[ACC_VALVE_1A] = q1a
    fl[ACC_VALVE_1B] = q1b
    fl[ACC_VRV1] = qv1
    fl[ACC_VRV2] = qv2
    fl[ACC_INTERNAL_LEAK] = qil
    fl[ACC_CAP_SWEPT] = ac * v
    fl[ACC_ROD_SWEPT] = ar * v
    return dpa, dpb, dpc, dpr, dom, x


@njit(cache=True)
def _clip(u, lo, hi):
    return lo if u < lo else (hi if u > hi else u)


@njit(cache=True, inline="always")
def _input_at(u0, u1, k, s, lo, hi):
    """Input ``k`` interpolated linearly at the fraction ``s`` of the step, clipped."""
    return _clip(u0[k] + (u1[k] - u0[k]) * s, lo, hi)


@njit(cache=True, inline="always")
def _pump_speed(n, u0, u1, s0, s1, h, nlim, taum):
    """Pump speed at the start and end of a sub-step [s0, s1] (fractions of
    the step): the command, or with motor lag the exact first-order response
    to the command ramping linearly over the sub-step."""
    ncmd1 = _input_at(u0, u1, 0, s1, -nlim, nlim)
    if taum > 0.0:
        ncmd0 = _input_at(u0, u1, 0, s0, -nlim, nlim)
        e = math.exp(-h / taum)
        slope = (ncmd1 - ncmd0) / h
        return n, ncmd1 - slope * taum + (n - ncmd0 + slope * taum) * e
    return _input_at(u0, u1, 0, s0, -nlim, nlim), ncmd1


@njit(cache=True, inline="always")
def _poppet(P, y, yd, pa, pb, h):
    """One semi-implicit Euler sub-step of the PFCV poppet with exact
    zero-band Karnopp friction and inelastic stops. Returns (y, yd)."""
    lx, m, bf, fs0 = P[K_POPPET_STROKE], P[K_POPPET_MASS], P[K_POPPET_DAMPING], P[K_POPPET_FRICTION]
    fp = (pb - pa) * P[K_POPPET_BALL_AREA]
    if yd == 0.0:
        if fp > fs0 and y < lx:
            drive = fp - fs0
        elif fp < -fs0 and y > 0.0:
            drive = fp + fs0
        else:
            return y, 0.0
        # start from rest: friction opposes the motion that starts
        yd_new = h * drive / (m + h * bf)
    else:
        s = 1.0 if yd > 0.0 else -1.0
        yd_new = (m * yd + h * (fp - s * fs0)) / (m + h * bf)
        if yd_new * s <= 0.0:
            # would reverse within the step: friction stops it (Karnopp)
            yd_new = 0.0
    y_new = y + h * yd_new
    if y_new <= 0.0:
        return 0.0, 0.0
    if y_new >= lx:
        return lx, 0.0
    return y_new, yd_new


@njit(cache=True)
def _chamber_volumes(P, x):
    """(V_C, V_R) at piston position x."""
    return P[K_VOLUME_CAP0] + P[K_CAP_AREA] * x, P[K_VOLUME_ROD0] + P[K_ROD_AREA] * (P[K_CYLINDER_STROKE] - x)


@njit(cache=True, inline="always")
def _heun(P, g, pa, pb, pc, pr, y, n0, n1, th, om, xa, dxa, ua0, ub0, ua1, ub1, h, mode, fl1,
          fl2):
    """Heun's method (explicit trapezoid) for pressures and joint over one
    sub-step from the four-bar's ``xa``, ``dxa`` (x, dx/dtheta at ``th``);
    the stage-1 pressures are held on the floor.  Fills the flows at both
    stages; returns the new (pa, pb, pc, pr, theta, omega) and the four-bar
    at the second stage's angle ``th + h om`` (x, dx/dtheta)."""
    floor = P[K_PRESSURE_FLOOR]
    cta, ctb = _pfcv_cda(P, y)        # the poppet moves after the sub-step
    dpa1, dpb1, dpc1, dpr1, dom1, _ = _derivs_at(P, xa, dxa, cta, ctb, pa, pb, pc, pr, n0, th,
                                                 om, ua0, ub0, mode, fl1)
    pa_s = max(pa + h * dpa1, floor)
    pb_s = max(pb + h * dpb1, floor)
    pc_s = max(pc + h * dpc1, floor)
    pr_s = max(pr + h * dpr1, floor)
    th_s = th + h * om
    om_s = om + h * dom1
    xs, dxs, _, _, _, _, _ = kinematics(g, th_s)
    dpa2, dpb2, dpc2, dpr2, dom2, _ = _derivs_at(P, xs, dxs, cta, ctb, pa_s, pb_s, pc_s, pr_s,
                                                 n1, th_s, om_s, ua1, ub1, mode, fl2)
    return (pa + 0.5 * h * (dpa1 + dpa2), pb + 0.5 * h * (dpb1 + dpb2),
            pc + 0.5 * h * (dpc1 + dpc2), pr + 0.5 * h * (dpr1 + dpr2),
            th + 0.5 * h * (om + om_s), om + 0.5 * h * (dom1 + dom2), xs, dxs)


@njit(cache=True, inline="always")
def _node_books(P, acc, pa, pb, pc, pr, npa, npb, npc, npr, xa):
    """Pressure floor and compression books of the four nodes (both schemes):
    each new pressure projected on the floor, the volume that creates booked
    as cavitation (:func:`_floored`, ``ACC_CAV_*``), then the compression
    ``V/K (p_new - p_old)`` at the sub-step's start volumes and moduli
    (``ACC_COMP_*``).  Returns the new pressures."""
    kb, air, floor = P[K_BULK_MODULUS], P[K_ENTRAINED_AIR], P[K_PRESSURE_FLOOR]
    vc, vr = _chamber_volumes(P, xa)
    # the floor of all four nodes first, then the compressions (booking order)
    ka0 = bulk_modulus_eff(pa, kb, air)
    kb0 = bulk_modulus_eff(pb, kb, air)
    kc0 = bulk_modulus_eff(pc, kb, air)
    kr0 = bulk_modulus_eff(pr, kb, air)
    npa = _floored(acc, 0, npa, P[K_VOLUME_A], ka0, floor)
    npb = _floored(acc, 1, npb, P[K_VOLUME_B], kb0, floor)
    npc = _floored(acc, 2, npc, vc, kc0, floor)
    npr = _floored(acc, 3, npr, vr, kr0, floor)
    acc[ACC_COMP_A] += (npa - pa) * P[K_VOLUME_A] / ka0
    acc[ACC_COMP_A + 1] += (npb - pb) * P[K_VOLUME_B] / kb0
    acc[ACC_COMP_A + 2] += (npc - pc) * vc / kc0
    acc[ACC_COMP_A + 3] += (npr - pr) * vr / kr0
    return npa, npb, npc, npr


@njit(cache=True, inline="always")
def _floored(acc, i, p1, vol, k0, floor):
    """``p1`` projected on the pressure floor; the volume it creates is booked
    as cavitation of node ``i`` (``ACC_CAV_*``)."""
    if p1 < floor:
        acc[ACC_CAV_A + i] += (floor - p1) * vol / k0
        return floor
    return p1


@njit(cache=True)
def _advance_explicit(z, u0, u1, P, g, dt, max_h, mode, acc):
    """The explicit scheme (docs/circuit.md, "Integrators"): equal sub-steps
    of at most ``max_h``, Heun for pressures and joint, semi-implicit Euler
    for the poppet (with the pressures at the sub-step start).  Scalars
    throughout: the state stays in registers."""
    nsub = max(int(math.ceil(dt / max_h - 1e-9)), 1)
    h = dt / nsub
    fl1 = np.empty(NFLOW)
    fl2 = np.empty(NFLOW)
    nlim, taum = P[K_PUMP_SPEED_LIMIT], P[K_MOTOR_LAG]
    pa, pb, pc, pr = z[Z_PA], z[Z_PB], z[Z_PC], z[Z_PR]
    y, yd, n, th, om = z[Z_Y], z[Z_YD], z[Z_N], z[Z_TH], z[Z_OM]
    xa = dxa = ua1 = ub1 = 0.0
    s1 = 0.0
    for i in range(nsub):
        if i == 0 or mode == MECH_BENCH:
            xa, dxa, _, _, _, _, _ = kinematics(g, th)
        s0 = s1                 # i / nsub, the previous sub-step's end
        s1 = (i + 1) / nsub
        n0, n1 = _pump_speed(n, u0, u1, s0, s1, h, nlim, taum)
        if i == 0:              # later: the previous sub-step's end (the same s)
            ua1 = _input_at(u0, u1, 1, s0, 0.0, 1.0)
            ub1 = _input_at(u0, u1, 2, s0, 0.0, 1.0)
        ua0, ub0 = ua1, ub1
        ua1 = _input_at(u0, u1, 1, s1, 0.0, 1.0)
        ub1 = _input_at(u0, u1, 2, s1, 0.0, 1.0)
        npa, npb, npc, npr, th_new, om_new, xs, dxs = _heun(P, g, pa, pb, pc, pr, y, n0, n1, th,
                                                            om, xa, dxa, ua0, ub0, ua1, ub1, h,
                                                            mode, fl1, fl2)
        for k in range(NFLOW):
            acc[k] += 0.5 * h * (fl1[k] + fl2[k])
        npa, npb, npc, npr = _node_books(P, acc, pa, pb, pc, pr, npa, npb, npc, npr, xa)
        # poppet with the pressures at the start of the sub-step
        y, yd = _poppet(P, y, yd, pa, pb, h)
        pa, pb, pc, pr = npa, npb, npc, npr
        n = n1
        if mode == MECH_BENCH:
            th, om = th_new, om_new
        else:
            # prescribed: the new angle is the second stage's, th + h om, so
            # its four-bar is the one _heun evaluated (the same arithmetic)
            th = th + h * om
            xa, dxa = xs, dxs
    z[Z_PA], z[Z_PB], z[Z_PC], z[Z_PR] = pa, pb, pc, pr
    z[Z_Y], z[Z_YD], z[Z_N], z[Z_TH], z[Z_OM] = y, yd, n, th, om
    return nsub


# --------------------------------------------------------------------------
# The implicit scheme (docs/circuit.md, "Integrators"): TR-BDF2 with Newton
# on (p_A, p_B, p_C, p_R, theta, omega), the analytic Jacobian, and the
# poppet in closed form between located events.
# --------------------------------------------------------------------------
TB_GAMMA = 2.0 - math.sqrt(2.0)     # the trapezoid stage ends at gamma h
TB_D = 0.5 * TB_GAMMA               # diagonal weight of both implicit stages
TB_W = math.sqrt(2.0) / 4.0         # BDF2 stage weight of f0 and f_gamma
NW = 6                              # unknowns: p_A, p_B, p_C, p_R, theta, omega
NEWTON_MAX = 12
# Newton stops when every update is below these (Pa, rad, rad/s)
NEWTON_TOL = (1e-2, 1e-2, 1e-2, 1e-2, 1e-11, 1e-9)
# local error tolerance of the step control: abs (Pa, rad, rad/s) + rel * |value|
ERR_ATOL = (1e3, 1e3, 1e3, 1e3, 1e-6, 1e-4)
ERR_RTOL = 1e-4
# embedded estimate (Hosea & Shampine 1996): the 3rd-order quadrature
# weights ((1 - w)/3, (3w + 1)/3, d/3) minus TR-BDF2's (w, w, d)
TB_E0 = (1.0 - 4.0 * TB_W) / 3.0
TB_EG = 1.0 / 3.0
TB_E1 = -2.0 * TB_D / 3.0
H_MIN = 1e-3       # the step control does not go below this fraction of the sub-step


@njit(cache=True)
def _dbulk(p, k_oil, x0):
    """d K_eff / d p of :func:`bulk_modulus_eff` (0 without air)."""
    if x0 <= 0.0:
        return 0.0
    pabs = p + P_ATM
    a = x0 * P_ATM / pabs
    num = (1.0 - x0) + a
    den = (1.0 - x0) / k_oil + a / pabs
    dnum = -a / pabs
    dden = -2.0 * a / (pabs * pabs)
    return (dnum * den - num * dden) / (den * den)


@njit(cache=True)
def _rhs(P, g, w, y, n, ua, ub, mode, fl, f):
    """f(w) of the implicit unknowns into ``f``; the flows into ``fl``."""
    dpa, dpb, dpc, dpr, dom, x = _derivs(P, g, w[0], w[1], w[2], w[3], y, n, w[4], w[5],
                                         ua, ub, mode, fl)
    f[0], f[1], f[2], f[3], f[4], f[5] = dpa, dpb, dpc, dpr, w[5], dom
    return x


@njit(cache=True)
def _node_sums(P, g, w, y, n, ua, ub, mode, fl):
    """Net inflows S_A..S_R (m^3/s) from the flows of :func:`_derivs`."""
    _derivs(P, g, w[0], w[1], w[2], w[3], y, n, w[4], w[5], ua, ub, mode, fl)
    sa = fl[ACC_PUMP] - fl[ACC_PUMP_LEAK] - fl[ACC_RELIEF_A] - fl[ACC_PFCV_A] - fl[ACC_VALVE_1A]
    sb = -fl[ACC_PUMP] + fl[ACC_PUMP_LEAK] - fl[ACC_RELIEF_B] - fl[ACC_PFCV_B] - fl[ACC_VALVE_1B]
    sc = fl[ACC_VALVE_1B] - fl[ACC_VRV1] - fl[ACC_INTERNAL_LEAK] - fl[ACC_CAP_SWEPT]
    sr = fl[ACC_VALVE_1A] - fl[ACC_VRV2] + fl[ACC_INTERNAL_LEAK] + fl[ACC_ROD_SWEPT]
    return sa, sb, sc, sr


@njit(cache=True)
def _drelief(p, p_set, gain):
    return gain if p > p_set else 0.0


@njit(cache=True)
def _jac_pressures(P, w, y, ua, ub, sums, vol, J):
    """Rows 0-3 of the Jacobian, columns p_A..p_R: K/V dS/dp + dK/dp S/V."""
    rho, dpcr, kb, air = P[K_OIL_DENSITY], P[K_VALVE_DP_CRITICAL], P[K_BULK_MODULUS], P[K_ENTRAINED_AIR]
    pa, pb, pc, pr = w[0], w[1], w[2], w[3]
    cpl, cil = P[K_PUMP_LEAKAGE], P[K_INTERNAL_LEAKAGE]
    gta = orifice_dflow(P[K_POPPET_CD] * pfcv_area(P, y), pa, rho, dpcr)
    gtb = orifice_dflow(P[K_POPPET_CD] * pfcv_area(P, P[K_POPPET_STROKE] - y), pb, rho, dpcr)
    g1a = orifice_dflow(ua * P[K_VALVE_CD_AREA], pa - pr, rho, dpcr)
    g1b = orifice_dflow(ub * P[K_VALVE_CD_AREA], pb - pc, rho, dpcr)
    dS = J            # dS_i/dp_j first, then scaled by K/V in place
    dS[0, 0] = -cpl - _drelief(pa, P[K_RELIEF_SET], P[K_RELIEF_OVERRIDE]) - gta - g1a
    dS[0, 1] = cpl
    dS[0, 3] = g1a
    dS[1, 0] = cpl
    dS[1, 1] = -cpl - _drelief(pb, P[K_RELIEF_SET], P[K_RELIEF_OVERRIDE]) - gtb - g1b
    dS[1, 2] = g1b
    dS[2, 1] = g1b
    dS[2, 2] = -g1b - _drelief(pc, P[K_VARIABLE_RELIEF_SET], P[K_VARIABLE_RELIEF_OVERRIDE]) - cil
    dS[2, 3] = cil
    dS[3, 0] = g1a
    dS[3, 2] = cil
    dS[3, 3] = -g1a - _drelief(pr, P[K_VARIABLE_RELIEF_SET], P[K_VARIABLE_RELIEF_OVERRIDE]) - cil
    for i in range(4):
        k = bulk_modulus_eff(w[i], kb, air)
        for j in range(4):
            J[i, j] = k / vol[i] * J[i, j]
        J[i, i] += _dbulk(w[i], kb, air) * sums[i] / vol[i]


@njit(cache=True)
def _jacobian(P, g, w, y, n, ua, ub, mode, fl, J):
    """Analytic Jacobian of :func:`_rhs` (orifice, relief, leak and bulk
    modulus laws differentiated in closed form; the four-bar's d2x/dtheta2
    by a central difference of its exact dx/dtheta)."""
    J[:, :] = 0.0
    th, om = w[4], w[5]
    x, dxdth, _, _, _, _, _ = kinematics(g, th)
    e = 1e-6
    d2x = (kinematics(g, th + e)[1] - kinematics(g, th - e)[1]) / (2.0 * e)
    vc, vr = _chamber_volumes(P, x)
    sa, sb, sc, sr = _node_sums(P, g, w, y, n, ua, ub, mode, fl)
    _jac_pressures(P, w, y, ua, ub, (sa, sb, sc, sr), (P[K_VOLUME_A], P[K_VOLUME_B], vc, vr), J)
    ac, ar, kb, air = P[K_CAP_AREA], P[K_ROD_AREA], P[K_BULK_MODULUS], P[K_ENTRAINED_AIR]
    kc, kr = bulk_modulus_eff(w[2], kb, air), bulk_modulus_eff(w[3], kb, air)
    # chambers: V(x(theta)) and the swept flow A v, v = dx/dtheta omega
    J[2, 4] = kc * (-ac * dxdth * sc / (vc * vc) - ac * d2x * om / vc)
    J[2, 5] = -kc * ac * dxdth / vc
    J[3, 4] = kr * (ar * dxdth * sr / (vr * vr) + ar * d2x * om / vr)
    J[3, 5] = kr * ar * dxdth / vr
    J[4, 5] = 1.0
    if mode == MECH_BENCH:
        _jac_joint(P, x, dxdth, d2x, w, J)


@njit(cache=True)
def _jac_joint(P, x, dxdth, d2x, w, J):
    """Row 5 (the pendulum): d(tau/I)/d(p_C, p_R, theta, omega)."""
    th, om = w[4], w[5]
    v = dxdth * om
    f = cylinder_force(P, x, v, w[2], w[3])
    dfdv = 0.0
    if P[K_FRICTION_COULOMB] != 0.0 or P[K_FRICTION_VISCOUS] != 0.0:
        t = math.tanh(v / 1e-3)
        dfdv -= P[K_FRICTION_COULOMB] * (1.0 - t * t) / 1e-3 + P[K_FRICTION_VISCOUS]
    dfdx = 0.0
    if x < 0.0 or x > P[K_CYLINDER_STROKE]:
        dfdx = -P[K_END_STOP_STIFFNESS]
        dfdv -= P[K_END_STOP_DAMPING]
    inertia = P[K_LOAD_INERTIA] + P[K_LOAD_MASS] * P[K_LOAD_ARM] * P[K_LOAD_ARM]
    J[5, 2] = P[K_CAP_AREA] * dxdth / inertia
    J[5, 3] = -P[K_ROD_AREA] * dxdth / inertia
    dfdth = dfdx * dxdth + dfdv * d2x * om
    J[5, 4] = (dfdth * dxdth + f * d2x - P[K_LOAD_MASS] * P[K_GRAVITY] * P[K_LOAD_ARM] * math.cos(th)) / inertia
    J[5, 5] = (dfdv * dxdth * dxdth - P[K_LOAD_DAMPING]) / inertia


@njit(cache=True)
def _lu(A, piv):
    """In-place LU factorisation with partial pivoting; False if singular."""
    nn = A.shape[0]
    for k in range(nn):
        m = k
        for i in range(k + 1, nn):
            if abs(A[i, k]) > abs(A[m, k]):
                m = i
        piv[k] = m
        if A[m, k] == 0.0:
            return False
        if m != k:
            for j in range(nn):
                A[k, j], A[m, j] = A[m, j], A[k, j]
        for i in range(k + 1, nn):
            A[i, k] /= A[k, k]
            for j in range(k + 1, nn):
                A[i, j] -= A[i, k] * A[k, j]
    return True


@njit(cache=True)
def _lu_solve(A, piv, b):
    """Solve with the factors of :func:`_lu`, ``b`` overwritten."""
    nn = A.shape[0]
    for k in range(nn):
        m = piv[k]
        if m != k:
            b[k], b[m] = b[m], b[k]
    for i in range(nn):
        for j in range(i):
            b[i] -= A[i, j] * b[j]
    for i in range(nn - 1, -1, -1):
        for j in range(i + 1, nn):
            b[i] -= A[i, j] * b[j]
        b[i] /= A[i, i]


@njit(cache=True)
def _iteration_matrix(P, g, w, y, n, ua, ub, mode, fl, dh, A, piv, fix):
    """A = I - dh J(w) (a unit row for a node held on the floor, ``fix``),
    factorised; False if singular."""
    _jacobian(P, g, w, y, n, ua, ub, mode, fl, A)
    for i in range(NW):
        for j in range(NW):
            A[i, j] = 0.0 if fix[i] else -dh * A[i, j]
        A[i, i] += 1.0
    return _lu(A, piv)


@njit(cache=True)
def _newton(P, g, c, w, y, n, ua, ub, mode, dh, A, piv, fl, f, r, fix):
    """Solve w = c + dh f(w) from the guess ``w`` (in place; the nodes in
    ``fix`` stay where they are, on the floor).  The iteration matrix ``A``
    is refreshed at the iterate when convergence is slow.  On success ``w``
    is set to exactly c + dh f(w_last), so the state and the flows left in
    ``fl`` agree to the last bit.  False on failure."""
    prev = np.inf
    vac = 0.5 * (P[K_PRESSURE_FLOOR] - P_ATM)
    for it in range(NEWTON_MAX):
        if P[K_ENTRAINED_AIR] > 0.0:
            for i in range(4):
                if w[i] < vac:
                    w[i] = vac        # keep iterates off vacuum (the air law's pole)
        _rhs(P, g, w, y, n, ua, ub, mode, fl, f)
        for i in range(NW):
            r[i] = 0.0 if fix[i] else c[i] + dh * f[i] - w[i]
        _lu_solve(A, piv, r)
        big = 0.0
        for i in range(NW):
            q = abs(r[i]) / NEWTON_TOL[i]
            if not q < 1e300:
                return False
            big = max(big, q)
        if big < 1.0:
            for i in range(NW):
                if not fix[i]:
                    w[i] = c[i] + dh * f[i]
            return True
        for i in range(NW):
            w[i] += r[i]
        if big > 0.25 * prev and it < NEWTON_MAX - 1:
            if not _iteration_matrix(P, g, w, y, n, ua, ub, mode, fl, dh, A, piv, fix):
                return False
        prev = big
    return False


@njit(cache=True)
def _phis(x):
    """phi1 = (1-e^-x)/x, psi = (x-1+e^-x)/x^2, chi = (x^2/2-x+1-e^-x)/x^3
    (series below 0.01), for the poppet's closed-form motion."""
    if x < 1e-2:
        p1 = 1.0 - x / 2.0 + x * x / 6.0 - x ** 3 / 24.0 + x ** 4 / 120.0 - x ** 5 / 720.0
        ps = 0.5 - x / 6.0 + x * x / 24.0 - x ** 3 / 120.0 + x ** 4 / 720.0 - x ** 5 / 5040.0
        ch = 1.0 / 6.0 - x / 24.0 + x * x / 120.0 - x ** 3 / 720.0 + x ** 4 / 5040.0
        return p1, ps, ch
    em = math.expm1(-x)
    return -em / x, (x + em) / (x * x), (0.5 * x * x - x - em) / (x * x * x)


@njit(cache=True)
def _slide(y, yd, a, c, m, k, tau):
    """Sliding motion m yd' = a + c t - m k yd from (y, yd) after ``tau``:
    returns (y, yd) in closed form."""
    p1, ps, ch = _phis(k * tau)
    e = math.exp(-k * tau)
    yd1 = yd * e + a / m * tau * p1 + c / m * tau * tau * ps
    y1 = y + yd * tau * p1 + a / m * tau * tau * ps + c / m * tau ** 3 * ch
    return y1, yd1


@njit(cache=True)
def _first_event(y, yd, a, c, m, k, tau_max, s, seat):
    """Earliest time in (0, tau_max] at which a poppet sliding in direction
    ``s`` stops (velocity zero) or reaches ``seat``: (time, kind) with kind 0
    none, 1 stop, 2 seat.  The velocity has at most two zeros (its
    derivative is monotone), so 8 samples then bisection locate the first."""
    lo, kind, hi = 0.0, 0, tau_max
    for j in range(1, 9):
        tj = tau_max * j / 8.0
        yj, ydj = _slide(y, yd, a, c, m, k, tj)
        if ydj * s <= 0.0:
            kind, hi = 1, tj
            break
        if (yj - seat) * s >= 0.0:
            kind, hi = 2, tj
            break
        lo = tj
    if kind == 0:
        return tau_max, 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        yj, ydj = _slide(y, yd, a, c, m, k, mid)
        if ydj * s <= 0.0 or (yj - seat) * s >= 0.0:
            hi = mid
        else:
            lo = mid
    yj, ydj = _slide(y, yd, a, c, m, k, hi)
    return hi, (2 if (yj - seat) * s >= 0.0 else 1)


@njit(cache=True)
def _breakaway(y, f, c, fs0, lx, tau_max):
    """A resting poppet under the force f + c t: (time, direction) at which
    it starts to slide within tau_max (zero-band Karnopp), or (tau_max, 0)."""
    if f > fs0 and y < lx:
        return 0.0, 1.0
    if f < -fs0 and y > 0.0:
        return 0.0, -1.0
    if c > 0.0 and y < lx and f + c * tau_max > fs0:
        return (fs0 - f) / c, 1.0
    if c < 0.0 and y > 0.0 and f + c * tau_max < -fs0:
        return (-fs0 - f) / c, -1.0
    return tau_max, 0.0


@njit(cache=True)
def _poppet_exact(P, y, yd, f0, f1, h):
    """The poppet over a sub-step h under a pressure force varying linearly
    from f0 to f1: closed-form motion between events (stop, break-away,
    seat arrival, all located inside the step); exact zero-band Karnopp
    friction and inelastic seats.  Returns (y, yd, t_seat): t_seat the
    first time after 0 at which it arrives on or leaves a seat (h if none)."""
    lx, m, b, fs0 = P[K_POPPET_STROKE], P[K_POPPET_MASS], P[K_POPPET_DAMPING], P[K_POPPET_FRICTION]
    k = b / m
    c = (f1 - f0) / h
    t, t_seat = 0.0, h
    for _ in range(16):
        if t >= h:
            break
        f = f0 + c * t
        if yd == 0.0:
            tb, s = _breakaway(y, f, c, fs0, lx, h - t)
            if s == 0.0:
                break
            t += tb
            if t > 0.0 and (y == 0.0 or y == lx):
                t_seat = min(t_seat, t)
            f = f0 + c * t
        else:
            s = 1.0 if yd > 0.0 else -1.0
        seat = lx if s > 0.0 else 0.0
        te, kind = _first_event(y, yd, f - s * fs0, c, m, k, h - t, s, seat)
        y, yd = _slide(y, yd, f - s * fs0, c, m, k, te)
        t += te
        if kind == 2:
            y, yd = seat, 0.0
            t_seat = min(t_seat, t)
        elif kind == 1:
            yd = 0.0
    return min(max(y, 0.0), lx), yd, t_seat


@njit(cache=True)
def _event_cut(P, g, w0, y, yd, n0, ua0, ub0, mode, fl, f, h):
    """The sub-step shortened to end where the poppet is predicted to arrive
    on or leave a seat (the port areas have a kink there): the force
    (p_B - p_A) A_p extrapolated linearly from its rate at the start."""
    _rhs(P, g, w0, y, n0, ua0, ub0, mode, fl, f)
    fp = (w0[1] - w0[0]) * P[K_POPPET_BALL_AREA]
    fp1 = fp + (f[1] - f[0]) * P[K_POPPET_BALL_AREA] * h
    _, _, t_seat = _poppet_exact(P, y, yd, fp, fp1, h)
    if t_seat < h and t_seat > 1e-3 * h:
        return t_seat
    return h


@njit(cache=True)
def _stage_inputs(u0, u1, s):
    """(valve 1a, valve 1b) at the fraction s of the control step."""
    return _input_at(u0, u1, 1, s, 0.0, 1.0), _input_at(u0, u1, 2, s, 0.0, 1.0)


@njit(cache=True)
def _trbdf2(P, g, w0, y0, yd0, n, u0, u1, s0, s1, h, mode, ws, fl3, books, fix, A, piv, vec,
            f_start, fl_start):
    """One TR-BDF2 sub-step of pressures and joint over the fractions
    [s0, s1] of the control step (h seconds) from (w0, poppet y0, yd0, pump
    speed n); the port areas follow the poppet predicted under the start
    force.  ``ws`` (3 x NW) returns the stage states (end state unprojected),
    ``fl3`` (3 x NFLOW) the stage flows, ``books`` their volumes.  A node
    in ``fix`` is held on the floor through the stages (its flows see the
    floor pressure); its end value is left unprojected, p0 + h sum b f, so
    that the projection books the cavitation volume.  ``f_start``,
    ``fl_start``: f(w0) and its flows (:func:`_event_cut` computed them);
    ``A``, ``piv``, ``vec`` (5 x NW): work space.  Returns (ok, pump speed at the end, local error norm)."""
    nlim, taum = P[K_PUMP_SPEED_LIMIT], P[K_MOTOR_LAG]
    sg = s0 + TB_GAMMA * (s1 - s0)
    n0, ng = _pump_speed(n, u0, u1, s0, sg, TB_GAMMA * h, nlim, taum)
    n0, n1 = _pump_speed(n, u0, u1, s0, s1, h, nlim, taum)
    ua0, ub0 = _stage_inputs(u0, u1, s0)
    uag, ubg = _stage_inputs(u0, u1, sg)
    ua1, ub1 = _stage_inputs(u0, u1, s1)
    f0p = (w0[1] - w0[0]) * P[K_POPPET_BALL_AREA]
    yg, _, _ = _poppet_exact(P, y0, yd0, f0p, f0p, TB_GAMMA * h)
    y1, _, _ = _poppet_exact(P, y0, yd0, f0p, f0p, h)
    f0, fg, f, r, c = vec[0], vec[1], vec[2], vec[3], vec[4]
    f0[:] = f_start
    fl3[0, :] = fl_start
    dh = TB_D * h
    if not _iteration_matrix(P, g, w0, y0, n0, ua0, ub0, mode, fl3[1], dh, A, piv, fix):
        return False, n, 0.0
    wg, w1 = ws[1], ws[2]
    for i in range(NW):       # the first Newton iterate from w0, with f(w0) known
        c[i] = w0[i] + dh * f0[i]
        r[i] = 0.0 if fix[i] else 2.0 * dh * f0[i]
    _lu_solve(A, piv, r)
    for i in range(NW):
        wg[i] = w0[i] + r[i]
    if not _newton(P, g, c, wg, yg, ng, uag, ubg, mode, dh, A, piv, fl3[1], fg, r, fix):
        return False, n, 0.0
    for i in range(NW):
        c[i] = w0[i] + TB_W * h * (f0[i] + fg[i])
        w1[i] = wg[i] + (wg[i] - w0[i]) * (1.0 - TB_GAMMA) / TB_GAMMA
    if not _newton(P, g, c, w1, y1, n1, ua1, ub1, mode, dh, A, piv, fl3[2], f, r, fix):
        return False, n, 0.0
    for i in range(4):
        if fix[i]:
            w1[i] = w0[i] + h * (TB_W * (f0[i] + fg[i]) + TB_D * f[i])
    for k in range(NFLOW):
        books[k] = h * (TB_W * (fl3[0, k] + fl3[1, k]) + TB_D * fl3[2, k])
    return True, n1, _error_norm(w1, f0, fg, f, h, A, piv, r, fix)


@njit(cache=True)
def _error_norm(w1, f0, fg, f1, h, A, piv, e, fix):
    """Local error of the sub-step over the tolerances (<= 1: accept): the
    embedded estimate h (E0 f0 + Eg fg + E1 f1) filtered through
    (I - d h J)^-1 so that it stays bounded on the stiff modes."""
    for i in range(NW):
        e[i] = 0.0 if fix[i] else h * (TB_E0 * f0[i] + TB_EG * fg[i] + TB_E1 * f1[i])
    _lu_solve(A, piv, e)
    big = 0.0
    for i in range(NW):
        if not fix[i]:
            big = max(big, abs(e[i]) / (ERR_ATOL[i] + ERR_RTOL * abs(w1[i])))
    return big


@njit(cache=True)
def _floor_cut(P, w0, w1, h, fix):
    """Where a node that starts above the floor ends below it: the time its
    pressure, interpolated linearly, reaches the floor (h if none).  A node
    that starts on the floor and ends below it is put in ``fix`` (held on the
    floor); returns (time, whether ``fix`` changed)."""
    floor = P[K_PRESSURE_FLOOR]
    t, changed = h, False
    for i in range(4):
        if w0[i] > floor + 10.0 and w1[i] < floor:
            t = min(t, h * (w0[i] - floor) / (w0[i] - w1[i]))
        elif w1[i] < floor and not fix[i]:
            fix[i] = True
            changed = True
    return t, changed


@njit(cache=True)
def _finish_substep(P, g, books, w0, w1, y0, yd0, h):
    """Floor projection, compression books and the poppet over the
    sub-step under the force interpolated between start and end pressures."""
    x0 = kinematics(g, w0[4])[0]
    w1[0], w1[1], w1[2], w1[3] = _node_books(P, books, w0[0], w0[1], w0[2], w0[3],
                                             w1[0], w1[1], w1[2], w1[3], x0)
    f0p = (w0[1] - w0[0]) * P[K_POPPET_BALL_AREA]
    f1p = (w1[1] - w1[0]) * P[K_POPPET_BALL_AREA]
    y, yd, _ = _poppet_exact(P, y0, yd0, f0p, f1p, h)
    return y, yd


@njit(cache=True)
def _advance_implicit(z, u0, u1, P, g, dt, max_h, mode, acc):
    """The implicit scheme: sub-steps of at most ``max_h``, cut where the
    poppet is predicted to reach or leave a seat and where a node reaches
    the floor; a sub-step whose Newton iteration fails is halved (and grows
    back after successes).  Returns the number of sub-steps taken."""
    nsub = max(1, int(math.ceil(dt / max_h - 1e-9)))
    h_nom = dt / nsub
    w0 = np.empty(NW)
    w0[:4] = z[Z_PA:Z_PR + 1]
    w0[4], w0[5] = z[Z_TH], z[Z_OM]
    ws, fl3 = np.empty((3, NW)), np.empty((3, NFLOW))
    books = np.zeros(NACC)
    fl, f = np.empty(NFLOW), np.empty(NW)
    fix = np.zeros(NW, dtype=np.bool_)
    A, piv, vec = np.empty((NW, NW)), np.empty(NW, dtype=np.int64), np.empty((5, NW))
    nlim, taum = P[K_PUMP_SPEED_LIMIT], P[K_MOTOR_LAG]
    y, yd, n = z[Z_Y], z[Z_YD], z[Z_N]
    t, h, taken = 0.0, h_nom, 0
    while t < dt * (1.0 - 1e-12):
        h = min(h, dt - t)
        n0 = n if taum > 0.0 else _input_at(u0, u1, 0, t / dt, -nlim, nlim)
        ua0, ub0 = _stage_inputs(u0, u1, t / dt)
        hs = _event_cut(P, g, w0, y, yd, n0, ua0, ub0, mode, fl, f, h)
        fix[:] = False
        for _ in range(8):
            books[:] = 0.0
            ok, n1, err = _trbdf2(P, g, w0, y, yd, n, u0, u1, t / dt, (t + hs) / dt, hs,
                                  mode, ws, fl3, books, fix, A, piv, vec, f, fl)
            if not ok:
                break
            tc, changed = _floor_cut(P, w0, ws[2], hs, fix)
            if tc < 0.999 * hs and tc >= 1e-3 * h_nom:
                hs = tc
            elif not changed:
                break
        if not ok or (err > 1.0 and hs > H_MIN * h_nom):
            if hs < 1e-4 * h_nom:
                raise RuntimeError("circuit: the implicit sub-step failed to converge")
            h = hs * (0.5 if not ok else max(0.2, 0.9 * err ** (-1.0 / 3.0)))
            continue
        y, yd = _finish_substep(P, g, books, w0, ws[2], y, yd, hs)
        for k in range(NACC):
            acc[k] += books[k]
        w0[:] = ws[2]
        n = n1
        t += hs
        taken += 1
        if hs == h:        # a step the error control chose (not cut by an event)
            h = min(h_nom, hs * min(4.0, 0.9 * max(err, 1e-6) ** (-1.0 / 3.0)))
    z[Z_PA:Z_PR + 1] = w0[:4]
    z[Z_TH], z[Z_OM] = w0[4], w0[5]
    z[Z_Y], z[Z_YD], z[Z_N] = y, yd, n
    return taken


@njit(cache=True)
def advance(z, u0, u1, P, g, dt, max_h, mode, acc):
    """Advance the circuit state ``z`` in place by ``dt`` seconds.

    ``u0``/``u1``: inputs (pump speed command rpm, valve 1a, valve 1b) at the
    start and end of the step, interpolated linearly (pass the same array
    twice for a zero-order hold).  ``acc``: flow accumulators (``ACC_*``),
    incremented.  The scheme is the model's ``integration.implicit_substep``:
    0 the explicit one with sub-steps of ``max_h``, > 0 the implicit one
    with sub-steps of at most that (docs/circuit.md, "Integrators").
    Returns the number of sub-steps taken.
    """
    if P[K_IMPLICIT_SUBSTEP] > 0.0:
        return _advance_implicit(z, u0, u1, P, g, dt, P[K_IMPLICIT_SUBSTEP], mode, acc)
    return _advance_explicit(z, u0, u1, P, g, dt, max_h, mode, acc)


@dataclass
class Flows:
    """Named view of the accumulator array (m^3 since the last reset)."""
    acc: np.ndarray

    def __getattr__(self, name: str) -> float:
        try:
            return float(self.acc[ACC_NAMES.index(name)])
        except ValueError:
            raise AttributeError(name) from None


@dataclass
class Circuit:
    """A stateful plant: the circuit with its joint, stepped at a fixed dt.

    The plant never sees a controller: it takes inputs (pump speed command,
    valve openings) and, in prescribed mode, the joint motion.
    """
    model: Model
    mode: int = MECH_BENCH
    z: np.ndarray = field(init=False)
    acc: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.P = pack(self.model)
        self.g = geometry_array(self.model.linkage)
        self.max_h = self.model.integration.max_substep
        self.z = np.zeros(NZ)
        self.acc = np.zeros(NACC)
        self._u = np.zeros(3)

    # -- state ---------------------------------------------------------------
    def reset(self, theta: float = 0.0, y: float = 0.0, pressures=(0.0, 0.0, 0.0, 0.0),
              omega: float = 0.0, n: float = 0.0) -> None:
        self.z[:] = 0.0
        self.z[0:4] = pressures
        self.z[Z_Y] = y
        self.z[Z_N] = n
        self.z[Z_TH] = theta
        self.z[Z_OM] = omega
        self.acc[:] = 0.0

    def step(self, n_cmd: float, valve_1a: float = 1.0, valve_1b: float = 1.0,
             dt: float | None = None, u_end=None) -> None:
        """Advance by ``dt`` (default: the model's control period), inputs held
        (or ramped to ``u_end`` = (n, u1a, u1b))."""
        u = self._u
        u[0], u[1], u[2] = n_cmd, valve_1a, valve_1b
        ue = u if u_end is None else np.asarray(u_end, dtype=np.float64)
        advance(self.z, u, ue, self.P, self.g,
                self.model.integration.control_period if dt is None else dt,
                self.max_h, self.mode, self.acc)

    def set_joint(self, theta: float, omega: float) -> None:
        """Prescribed mode: the joint state at the start of the next step."""
        self.z[Z_TH] = theta
        self.z[Z_OM] = omega

    @property
    def flows(self) -> Flows:
        return Flows(self.acc)

    def piston(self) -> tuple[float, float, float]:
        """(x m, v m/s, dx/dtheta m/rad) at the current joint state."""
        x, dxdth, *_ = kinematics(self.g, self.z[Z_TH])
        return x, dxdth * self.z[Z_OM], dxdth

    def force(self) -> float:
        """Cylinder force (N, positive extending) at the current state."""
        x, v, _ = self.piston()
        return cylinder_force(self.P, x, v, self.z[Z_PC], self.z[Z_PR])

    def joint_torque(self) -> float:
        """tau = F * dx/dtheta (N m) at the current state."""
        x, v, dxdth = self.piston()
        return cylinder_force(self.P, x, v, self.z[Z_PC], self.z[Z_PR]) * dxdth

    @property
    def pressures(self) -> np.ndarray:
        return self.z[0:4].copy()
