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

Numerics.  Every node has a stiff orifice path (valves 1a/1b, PFCV ports: at
dp -> 0 the smoothed orifice has a conductance ~2e-9 m^3/(s Pa), a time
constant V/(K G) of about 25-50 us), while the mechanics (poppet 0.2 s, load
2-3 Hz) are slow.  :func:`advance` splits a control step into equal
sub-steps of at most ``integration.max_substep`` (default 25 us) and takes
on each:

* pressures, pump speed and the joint: Heun's method (explicit trapezoid,
  2nd order; stable for lambda*h < 2; the stiffest case, node A with
  valve 1a and a PFCV port open at dp -> 0, has lambda ~5.5e4/s, so
  lambda*h <~ 1.4);
* the pressure floor (cavitation) as a projection: a node below the floor
  is put back on it, the volume that projection creates is booked as
  cavitation volume (not conserved);
* the poppet: semi-implicit Euler with exact Karnopp stick-slip in the
  zero-band limit (a resting poppet stays while |(p_B - p_A) A_p| <= fs0,
  a moving one that would reverse within a sub-step stops), inelastic stops.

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

from .laws import bulk_modulus_eff, orifice_flow, relief_flow
from .linkage import geometry_array, kinematics
from .params import Model

__all__ = [
    "Z_PA", "Z_PB", "Z_PC", "Z_PR", "Z_Y", "Z_YD", "Z_N", "Z_TH", "Z_OM", "NZ",
    "MECH_BENCH", "MECH_PRESCRIBED", "pack", "advance", "cylinder_force",
    "Circuit", "Flows", "ACC_NAMES", "NACC",
]

Z_PA, Z_PB, Z_PC, Z_PR, Z_Y, Z_YD, Z_N, Z_TH, Z_OM = range(9)
NZ = 9
MECH_BENCH = 0
MECH_PRESCRIBED = 1

# packed parameter indices
(K_DISP, K_NLIM, K_RV_SET, K_RV_G, K_VRV_SET, K_VRV_G, K_AC, K_AR, K_STROKE,
 K_ES_K, K_ES_D, K_VA, K_VB, K_VC0, K_VR0, K_BULK, K_RHO, K_PFLOOR, K_CDAV,
 K_DPCR, K_AP, K_D2, K_ANN, K_AT, K_LX, K_PM, K_PB, K_FS0, K_PCD, K_LM, K_LL,
 K_LI, K_LD, K_G, K_CIL, K_CPL, K_AIR, K_FC, K_BC, K_TAUM, NPARAM) = range(41)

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


def pack(model: Model) -> np.ndarray:
    """Pack a :class:`Model` into the flat SI parameter array of the kernels."""
    m = model
    P = np.zeros(NPARAM)
    P[K_DISP] = m.pump.displacement
    P[K_NLIM] = m.pump.speed_limit
    P[K_RV_SET] = m.pump_relief.set_pressure
    P[K_RV_G] = m.pump_relief.override
    P[K_VRV_SET] = m.variable_relief.set_pressure
    P[K_VRV_G] = m.variable_relief.override
    P[K_AC] = m.cylinder.cap_area
    P[K_AR] = m.cylinder.rod_area
    P[K_STROKE] = m.cylinder.stroke
    P[K_ES_K] = m.cylinder.end_stop_stiffness
    P[K_ES_D] = m.cylinder.end_stop_damping
    P[K_VA] = m.volumes.node_a
    P[K_VB] = m.volumes.node_b
    P[K_VC0] = m.volumes.cap_hose + m.volumes.cap_dead
    P[K_VR0] = m.volumes.rod_hose + m.volumes.rod_dead
    P[K_BULK] = m.oil.bulk_modulus
    P[K_RHO] = m.oil.density
    P[K_PFLOOR] = m.oil.pressure_floor
    P[K_CDAV] = m.valves.cd_area_max
    P[K_DPCR] = m.valves.dp_critical
    P[K_AP] = m.pfcv.ball_area
    P[K_D2] = m.pfcv.seat_diameter
    P[K_ANN] = m.pfcv.seat_annulus_area
    P[K_AT] = m.pfcv.tank_passage_area
    P[K_LX] = m.pfcv.stroke
    P[K_PM] = m.pfcv.mass
    P[K_PB] = m.pfcv.viscous
    P[K_FS0] = m.pfcv.friction
    P[K_PCD] = m.pfcv.cd
    P[K_LM] = m.load.mass
    P[K_LL] = m.load.arm
    P[K_LI] = m.load.inertia
    P[K_LD] = m.load.damping
    P[K_G] = m.load.gravity
    P[K_CIL] = m.effects.internal_leakage
    P[K_CPL] = m.effects.pump_leakage
    P[K_AIR] = m.effects.entrained_air
    P[K_FC] = m.effects.cylinder_friction_coulomb
    P[K_BC] = m.effects.cylinder_friction_viscous
    P[K_TAUM] = m.effects.motor_lag
    return P


@njit(cache=True)
def pfcv_area(P, lift):
    """PFCV port flow area A(lift) = min(pi d2 lift, annulus, tank passage)."""
    if lift <= 0.0:
        return 0.0
    a = math.pi * P[K_D2] * lift
    if P[K_ANN] < a:
        a = P[K_ANN]
    if P[K_AT] < a:
        a = P[K_AT]
    return a


@njit(cache=True)
def cylinder_force(P, x, v, pc, pr):
    """Cylinder force on the linkage, N, positive extending:
    F = p_C A_c - p_R A_r - friction(v) + end-stop force."""
    f = pc * P[K_AC] - pr * P[K_AR]
    if P[K_FC] != 0.0 or P[K_BC] != 0.0:
        f -= P[K_FC] * math.tanh(v / 1e-3) + P[K_BC] * v
    if x < 0.0:
        f += -P[K_ES_K] * x - P[K_ES_D] * v
    elif x > P[K_STROKE]:
        f += -P[K_ES_K] * (x - P[K_STROKE]) - P[K_ES_D] * v
    return f


@njit(cache=True)
def _derivs(P, g, pa, pb, pc, pr, y, n, th, om, ua, ub, mode, fl):
    """Pressure and joint derivatives; fills the 13 flows into ``fl``."""
    rho, dpcr = P[K_RHO], P[K_DPCR]
    x, dxdth, _, _, _, _, _ = kinematics(g, th)
    v = dxdth * om
    qp = P[K_DISP] * n / 60.0
    qpl = P[K_CPL] * (pa - pb)
    qrva = relief_flow(pa, P[K_RV_SET], P[K_RV_G])
    qrvb = relief_flow(pb, P[K_RV_SET], P[K_RV_G])
    lx = P[K_LX]
    qta = orifice_flow(P[K_PCD] * pfcv_area(P, y), pa, rho, dpcr)
    qtb = orifice_flow(P[K_PCD] * pfcv_area(P, lx - y), pb, rho, dpcr)
    q1a = orifice_flow(ua * P[K_CDAV], pa - pr, rho, dpcr)
    q1b = orifice_flow(ub * P[K_CDAV], pb - pc, rho, dpcr)
    qv1 = relief_flow(pc, P[K_VRV_SET], P[K_VRV_G])
    qv2 = relief_flow(pr, P[K_VRV_SET], P[K_VRV_G])
    qil = P[K_CIL] * (pc - pr)
    ac, ar = P[K_AC], P[K_AR]
    vc = P[K_VC0] + ac * x
    vr = P[K_VR0] + ar * (P[K_STROKE] - x)
    kb, air = P[K_BULK], P[K_AIR]
    dpa = bulk_modulus_eff(pa, kb, air) / P[K_VA] * (qp - qpl - qrva - qta - q1a)
    dpb = bulk_modulus_eff(pb, kb, air) / P[K_VB] * (-qp + qpl - qrvb - qtb - q1b)
    dpc = bulk_modulus_eff(pc, kb, air) / vc * (q1b - qv1 - qil - ac * v)
    dpr = bulk_modulus_eff(pr, kb, air) / vr * (q1a - qv2 + qil + ar * v)
    if mode == MECH_BENCH:
        f = cylinder_force(P, x, v, pc, pr)
        inertia = P[K_LI] + P[K_LM] * P[K_LL] * P[K_LL]
        tau = f * dxdth - P[K_LM] * P[K_G] * P[K_LL] * math.sin(th) - P[K_LD] * om
        dom = tau / inertia
    else:
        dom = 0.0
    fl[0] = qp
    fl[1] = qpl
    fl[2] = qrva
    fl[3] = qrvb
    fl[4] = qta
    fl[5] = qtb
    fl[6] = q1a
    fl[7] = q1b
    fl[8] = qv1
    fl[9] = qv2
    fl[10] = qil
    fl[11] = ac * v
    fl[12] = ar * v
    return dpa, dpb, dpc, dpr, dom, x


@njit(cache=True)
def _clip(u, lo, hi):
    return lo if u < lo else (hi if u > hi else u)


@njit(cache=True)
def _poppet(P, y, yd, pa, pb, h):
    """One semi-implicit Euler sub-step of the PFCV poppet with exact
    zero-band Karnopp friction and inelastic stops. Returns (y, yd)."""
    lx, m, bf, fs0 = P[K_LX], P[K_PM], P[K_PB], P[K_FS0]
    fp = (pb - pa) * P[K_AP]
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
def advance(z, u0, u1, P, g, dt, max_h, mode, acc):
    """Advance the circuit state ``z`` in place by ``dt`` seconds.

    ``u0``/``u1``: inputs (pump speed command rpm, valve 1a, valve 1b) at the
    start and end of the step, interpolated linearly (pass the same array
    twice for a zero-order hold).  ``acc``: flow accumulators (``ACC_*``),
    incremented.  Returns the number of sub-steps taken.
    """
    nsub = int(math.ceil(dt / max_h - 1e-9))
    if nsub < 1:
        nsub = 1
    h = dt / nsub
    fl1 = np.empty(13)
    fl2 = np.empty(13)
    nlim = P[K_NLIM]
    taum = P[K_TAUM]
    floor = P[K_PFLOOR]
    kb, air = P[K_BULK], P[K_AIR]
    ac, ar = P[K_AC], P[K_AR]
    pa, pb, pc, pr = z[0], z[1], z[2], z[3]
    y, yd, n, th, om = z[4], z[5], z[6], z[7], z[8]
    for i in range(nsub):
        s0 = i / nsub
        s1 = (i + 1) / nsub
        ncmd1 = _clip(u0[0] + (u1[0] - u0[0]) * s1, -nlim, nlim)
        ua0 = _clip(u0[1] + (u1[1] - u0[1]) * s0, 0.0, 1.0)
        ub0 = _clip(u0[2] + (u1[2] - u0[2]) * s0, 0.0, 1.0)
        ua1 = _clip(u0[1] + (u1[1] - u0[1]) * s1, 0.0, 1.0)
        ub1 = _clip(u0[2] + (u1[2] - u0[2]) * s1, 0.0, 1.0)
        # pump speed over the sub-step
        n0 = n
        if taum > 0.0:
            ncmd0 = _clip(u0[0] + (u1[0] - u0[0]) * s0, -nlim, nlim)
            # exact for a command ramping linearly over the sub-step
            e = math.exp(-h / taum)
            slope = (ncmd1 - ncmd0) / h
            n1 = ncmd1 - slope * taum + (n0 - ncmd0 + slope * taum) * e
        else:
            n0 = _clip(u0[0] + (u1[0] - u0[0]) * s0, -nlim, nlim)
            n1 = ncmd1
        # Heun stage 1
        dpa1, dpb1, dpc1, dpr1, dom1, xa = _derivs(P, g, pa, pb, pc, pr, y, n0, th, om,
                                               ua0, ub0, mode, fl1)
        pa_s = max(pa + h * dpa1, floor)
        pb_s = max(pb + h * dpb1, floor)
        pc_s = max(pc + h * dpc1, floor)
        pr_s = max(pr + h * dpr1, floor)
        th_s = th + h * om
        om_s = om + h * dom1
        # Heun stage 2
        dpa2, dpb2, dpc2, dpr2, dom2, _ = _derivs(P, g, pa_s, pb_s, pc_s, pr_s, y, n1,
                                               th_s, om_s, ua1, ub1, mode, fl2)
        vc_0 = P[K_VC0] + ac * xa
        vr_0 = P[K_VR0] + ar * (P[K_STROKE] - xa)
        ka0 = bulk_modulus_eff(pa, kb, air)
        kb0 = bulk_modulus_eff(pb, kb, air)
        kc0 = bulk_modulus_eff(pc, kb, air)
        kr0 = bulk_modulus_eff(pr, kb, air)
        npa = pa + 0.5 * h * (dpa1 + dpa2)
        npb = pb + 0.5 * h * (dpb1 + dpb2)
        npc = pc + 0.5 * h * (dpc1 + dpc2)
        npr = pr + 0.5 * h * (dpr1 + dpr2)
        th_new = th + 0.5 * h * (om + om_s)
        om_new = om + 0.5 * h * (dom1 + dom2)
        for k in range(13):
            acc[k] += 0.5 * h * (fl1[k] + fl2[k])
        # cavitation floor: project, book the created volume
        if npa < floor:
            acc[13] += (floor - npa) * P[K_VA] / ka0
            npa = floor
        if npb < floor:
            acc[14] += (floor - npb) * P[K_VB] / kb0
            npb = floor
        if npc < floor:
            acc[15] += (floor - npc) * vc_0 / kc0
            npc = floor
        if npr < floor:
            acc[16] += (floor - npr) * vr_0 / kr0
            npr = floor
        acc[17] += (npa - pa) * P[K_VA] / ka0
        acc[18] += (npb - pb) * P[K_VB] / kb0
        acc[19] += (npc - pc) * vc_0 / kc0
        acc[20] += (npr - pr) * vr_0 / kr0
        # poppet with the pressures at the start of the sub-step
        y, yd = _poppet(P, y, yd, pa, pb, h)
        pa, pb, pc, pr = npa, npb, npc, npr
        n = n1
        if mode == MECH_BENCH:
            th, om = th_new, om_new
        else:
            th = th + h * om
    z[0], z[1], z[2], z[3] = pa, pb, pc, pr
    z[4], z[5], z[6], z[7], z[8] = y, yd, n, th, om
    return nsub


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
