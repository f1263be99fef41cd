"""Joint controllers of the reference bench: flow control (the paper's [14]),
poppet-predicting pressure control (the paper's Section II-C, eq. 6-11,
Fig. 5) and an improvement of our own.

Every controller is an object with one method
``step(sensors, demand, dt) -> Command``.  It sees only a
:class:`hydrobiped.sensors.Sensors` record (pressures p_A, p_B, p_cap, p_rod,
joint angle, pump speed) and the demand; it never reads the plant.  Its
physical knowledge (linkage, areas, load, valve size, PFCV) comes from its
own :class:`~hydrobiped.params.Model` instance, by default the same file as
the plant, so plant/controller mismatch can be studied.  Gains come from
``models/controller.toml`` (:func:`load_controller_params`).

Sign conventions (SPEC 1-2): v > 0 extends the cylinder (lowers theta);
the cap (node B side) is then the meter-in chamber and the pump runs at
n < 0.  v < 0 retracts (theta rises), the rod side (node A) is meter-in,
n > 0.

Common outer loop (identical in all three controllers, same gains)::

    e      = theta_d - theta
    w_c    = omega_d + kp e + ki int(e)                  joint-rate command
    F      = p_cap A_c - p_rod A_r                       measured cylinder force
    F_ff   = (J alpha_d + M g l sin(theta) + b omega_d) / (dx/dtheta)
    dF     = highpass(F - F_ff)                          force-error (active damping)
    v      = dx/dtheta * w_c - kf dF                     demanded piston velocity
    Q_in   = A_in |v|,  A_in = A_c (v > 0) or A_r (v < 0)  meter-in flow

The force-error term makes the pump a Maxwell element (a dashpot of 1/kf in
series with the oil spring): it damps the 2-3 Hz oil-column resonance that
limits a position-only loop to a very low gain.

Valve law (all controllers): the meter-in valve opens with the demanded
flow, ``u_in = meter_in_opening + Q_in / (CdA_max sqrt(2 meter_in_dp / rho))``
(clipped to 1; eq. 10 uses this known opening as A_PV); the meter-out valve is throttled so that, at the
demanded meter-out flow ``Q_out = A_out |v|``, it drops ``meter_out_dp``:
``u_out = u_min + Q_out / (CdA_max sqrt(2 dp / rho))``, clipped to
``[u_min, meter_in_opening]``.  The pump therefore always pushes the load
against a back-pressure of about ``meter_out_dp`` and its suction side stays
the low-pressure side also under an overrunning (gravity-assisted) load, so
the PFCV switches at velocity reversals, where flows are small, and not at
the load's zero crossings, where they are largest.  Which valve is meter-in
follows the sign of v with a hysteresis of ``direction_band``.

Flow mode: ``n = -/+ Q_in / D_p`` (all of the pump flow is assumed to reach
the meter-in chamber).

Pressure mode (our reading of eq. 10-11, see :class:`PoppetPressureControl`):
``P_d = rho/2 (Q_in / (Cd A_PV))^2 + p_meter-in chamber``,
``Q_pump = Q_in + (V0/K) (P_d - P_port) / T_p``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from .circuit import (pack, K_AC, K_AR, K_CDAV, K_DISP, K_NLIM, K_RHO, K_LX, K_BULK,
                      K_VC0, K_VR0, K_STROKE)
from .linkage import geometry_array, kinematics
from .params import UNIT, Model, ModelFileError, models_dir, q, section_from
from .runlog import MODE_FLOW, MODE_PRESSURE
from .poppet import PoppetPredictor, port_flows, predict

__all__ = [
    "Demand", "Command", "ControllerParams", "load_controller_params",
    "default_controller_path", "FlowControl", "PoppetPressureControl",
    "LeakFeedforwardControl", "CONTROLLERS", "make_controller", "control_step",
    "controller_arrays",
]

# -- parameters ---------------------------------------------------------------

_UNIT = dict(UNIT)
_UNIT.update({
    "per_s": 1.0,
    "per_s2": 1.0,
    "mm_per_s_per_kn": 1e-6,        # (m/s)/N
    "mm_per_s": 1e-3,
    "mm3_per_mpa": 1e-9 / 1e6,      # m^3/Pa
    "nm_per_rad": 1.0,
    "nms_per_rad": 1.0,
})


def cq(default: float, unit: str, lo: float = -math.inf, hi: float = math.inf,
       doc: str = "", lo_open: bool = False):
    """A controller parameter field (:func:`params.q` with the controller's units)."""
    return q(default, unit, lo, hi, doc, lo_open, units=_UNIT)


@dataclass(frozen=True)
class Feedback:
    kp: float = cq(12.0, "per_s", 0, doc="position gain on the joint-rate command")
    ki: float = cq(20.0, "per_s2", 0, doc="integral gain")
    force_gain: float = cq(60.0, "mm_per_s_per_kn", 0,
                           doc="kf: piston velocity per N of force error (active damping)")
    force_highpass: float = cq(0.0, "s", 0,
                               doc="time constant of the force-error high-pass; 0 = none")
    load_model: float = cq(1.0, "", 0, 1, doc="1: force error against the model's load force")
    # robot additions (all default OFF: the bench results do not change)
    servo_kp: float = cq(0.0, "nm_per_rad", 0,
                         doc="torque reference tau_r = servo_kp e + servo_kd (omega_d - omega_est); "
                             "the force error is taken against tau_r / (dx/dtheta); 0 = off")
    servo_kd: float = cq(0.0, "nms_per_rad", 0, doc="damping of the torque reference")
    rate_lowpass: float = cq(0.0, "s", 0,
                             doc="low-pass time constant of the finite-difference joint rate")
    compression_ff: float = cq(0.0, "", 0, 2,
                               doc="fraction of the compression flow (V/K) dF_r/dt of the torque "
                                   "reference's change fed forward to the piston velocity")


@dataclass(frozen=True)
class ValveLaw:
    meter_in_opening: float = cq(1.0, "", 0, 1, lo_open=True,
                                 doc="meter-in opening at zero flow (the least)")
    meter_in_dp: float = cq(0.0, "mpa", 0,
                            doc="meter-in opening grows to drop this at the demanded flow; 0 = fixed")
    meter_out_dp: float = cq(1.0, "mpa", 0, doc="meter-out drop at the demanded flow")
    meter_out_min_opening: float = cq(0.01, "", 0, 1, doc="u_min")
    direction_band: float = cq(0.5, "mm_per_s", 0, doc="hysteresis of the meter-in side choice")
    force_side: float = cq(0.0, "", 0, 1,
                           doc="1: the pressurised side follows the force reference, not "
                               "the velocity sign (robot; needs servo_kp/servo_kd)")
    force_band: float = cq(0.0, "n", 0, doc="hysteresis of the force-side choice")


@dataclass(frozen=True)
class PressureMode:
    v0_over_k: float = cq(86.7, "mm3_per_mpa", 0, lo_open=True, doc="eq. 11 V0/K")
    period: float = cq(0.001, "s", 0, lo_open=True, doc="T_p of eq. 11 (dP/dt ~ (P_d-P)/T_p)")
    lift_on: float = cq(0.05, "mm", 0, doc="enter pressure mode above this discharge-port lift")
    lift_off: float = cq(0.001, "mm", 0, doc="back to flow mode below this lift")
    predictor_substep: float = cq(2e-5, "s", 0, 1e-3, lo_open=True,
                                  doc="PFCV predictor sub-step")


@dataclass(frozen=True)
class Improved:
    leak_gain: float = cq(1.0, "", 0, doc="fraction of the predicted PFCV leak fed forward")
    leak_at_measured: float = cq(0.0, "", 0, 1,
                                 doc="1: the leak is predicted at the measured discharge-port "
                                     "pressure (the flow leaving now), 0: at P_d (bench)")
    load_compression_ff: float = cq(0.0, "", 0, 2,
                                    doc="gain of the feed-forward of the oil-compression flow "
                                        "of the demanded load force (bench load model); 0 = off")


CONTROLLER_SECTIONS = {"feedback": Feedback, "valves": ValveLaw,
                       "pressure_mode": PressureMode, "improved": Improved}


@dataclass(frozen=True)
class ControllerParams:
    feedback: Feedback = field(default_factory=Feedback)
    valves: ValveLaw = field(default_factory=ValveLaw)
    pressure_mode: PressureMode = field(default_factory=PressureMode)
    improved: Improved = field(default_factory=Improved)

    def replace(self, **kw) -> "ControllerParams":
        """``p.replace(**{"pressure_mode.v0_over_k": 1e-13})`` (SI values)."""
        out = self
        for key, val in kw.items():
            sec, _, fld = key.partition(".")
            cur = dataclasses.replace(getattr(out, sec), **{fld: val})
            out = dataclasses.replace(out, **{sec: cur})
        return out


def default_controller_path() -> Path:
    return models_dir() / "controller.toml"


def load_controller_params(path: str | Path | None = None) -> ControllerParams:
    """Read ``models/controller.toml`` (or ``path``); missing keys keep defaults."""
    p = Path(path) if path is not None else default_controller_path()
    where = str(p)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ModelFileError(f"{where}: cannot read controller file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{where}: not valid TOML ({exc})") from None
    out = ControllerParams()
    for sec, table in data.items():
        if sec == "name":
            continue
        if sec not in CONTROLLER_SECTIONS or not isinstance(table, dict):
            raise ModelFileError(f"{where}: [{sec}]: unknown section "
                                 f"(known: {', '.join(CONTROLLER_SECTIONS)})")
        out = dataclasses.replace(out, **{sec: section_from(
            f"{where}: [{sec}]", CONTROLLER_SECTIONS[sec], table, getattr(out, sec))})
    return out


# -- signals ----------------------------------------------------------------------

@dataclass(slots=True)
class Demand:
    """Joint demand: angle (rad), rate (rad/s), acceleration (rad/s^2)."""
    theta: float
    omega: float = 0.0
    alpha: float = 0.0


@dataclass(slots=True)
class Command:
    """Controller output for one control period."""
    n_cmd: float           # pump speed command, rpm
    valve_1a: float        # opening 0..1 (rod side)
    valve_1b: float        # opening 0..1 (cap side)
    mode: int = MODE_FLOW  # runlog.MODE_FLOW / MODE_PRESSURE
    y_pred: float = math.nan   # predicted poppet position, m (nan: no predictor)
    p_demand: float = math.nan  # pressure-mode demand P_d, Pa (nan in flow mode)


# -- controller kernel --------------------------------------------------------------
#
# The three controllers share one compiled step, :func:`control_step`, on a
# parameter array ``CP`` (``C_*`` indices, built once from the model and the
# gains) and a state array ``CS`` (``S_*``).  The classes below keep the
# ``step(sensors, demand, dt) -> Command`` API (the bench) and call the kernel;
# the robot's hip (hydraulic_hip.py) calls :func:`control_step` directly from
# its own fused kernel.  The kernel reproduces the former pure-Python
# implementation operation by operation (bit-identical commands, see
# tests/test_hydraulic_hip.py and the bench figures).

KIND_FLOW, KIND_PROPOSED, KIND_IMPROVED = 0, 1, 2
(C_KIND, C_AC, C_AR, C_DISP_RPM, C_NLIM, C_RHO, C_CDAV, C_LX, C_KAR2, C_KAC2, C_VC0, C_VR0,
 C_STROKE, C_INERTIA, C_MGL, C_BJ, C_KP, C_KI, C_KF, C_TAU_HP, C_USE_LOAD, C_SKP, C_SKD,
 C_USE_SERVO, C_TAU_W, C_CFF, C_U_IN, C_IN_SCALE, C_U_MIN, C_OUT_SCALE, C_VBAND, C_CGAIN,
 C_LIFT_ON, C_LIFT_OFF, C_PRED_H, C_LEAK_GAIN, C_LEAK_MEAS, C_FSIDE, C_FBAND, C_LCFF, NCP) = range(41)
(S_IE, S_F_LP, S_F_INIT, S_DIR, S_V, S_TH_PREV, S_W_EST, S_F_REF_PREV, S_U_IN_NOW, S_MODE,
 S_Y, S_YD, NCS) = range(13)
# kernel output: n_cmd, valve_1a, valve_1b, mode, y_pred, p_demand
NCOUT = 6


@njit(cache=True)
def _rpm(CP, q):
    """Pump speed for a flow (m^3/s), + = discharge at A (n > 0), clipped."""
    n = q / CP[C_DISP_RPM]
    nlim = CP[C_NLIM]
    return nlim if n > nlim else (-nlim if n < -nlim else n)


@njit(cache=True)
def _flow_command(CP, v):
    # extending (v > 0): discharge at B into the cap, n < 0
    return _rpm(CP, -CP[C_AC] * v) if v > 0.0 else _rpm(CP, -CP[C_AR] * v)


@njit(cache=True)
def control_step(CP, CS, g, PP, pa, pb, pc, pr, th, th_d, om_d, al_d, dt, out):
    """One control period of any of the three controllers (``CP[C_KIND]``)
    from the sensor values (pa, pb, pc, pr, th) and the demand; updates the
    state ``CS`` and writes (n_cmd, valve_1a, valve_1b, mode, y_pred, p_d)
    into ``out``.  ``PP``: the predictor's packed circuit parameters."""
    kind = int(CP[C_KIND])
    ac, ar = CP[C_AC], CP[C_AR]
    # PFCV predictor (eq. 6) on the measured port pressures
    y = math.nan
    if kind != KIND_FLOW:
        yy, yd = predict(PP, CS[S_Y], CS[S_YD], pa, pb, dt, CP[C_PRED_H])
        CS[S_Y], CS[S_YD] = yy, yd
        y = yy
    # ---- common outer loop: demanded piston velocity (m/s, + extends)
    x_now, dxdth, _, _, _, _, _ = kinematics(g, th)
    e = th_d - th
    CS[S_IE] += e * dt
    wc = om_d + CP[C_KP] * e + CP[C_KI] * CS[S_IE]
    f = pc * ac - pr * ar
    if CP[C_USE_LOAD] > 0.5:
        f -= (CP[C_INERTIA] * al_d + CP[C_MGL] * math.sin(th) + CP[C_BJ] * om_d) / dxdth
    f_ref = 0.0
    if CP[C_USE_SERVO] > 0.5:
        th_prev = CS[S_TH_PREV]
        if th_prev == th_prev:      # not nan
            w = (th - th_prev) / dt
            tau_w = CP[C_TAU_W]
            if tau_w <= 0.0:
                CS[S_W_EST] = w
            else:
                CS[S_W_EST] = CS[S_W_EST] + (w - CS[S_W_EST]) * dt / (tau_w + dt)
        CS[S_TH_PREV] = th
        f_ref = (CP[C_SKP] * e + CP[C_SKD] * (om_d - CS[S_W_EST])) / dxdth
        f -= f_ref
    tau_hp = CP[C_TAU_HP]
    if tau_hp > 0.0:
        if CS[S_F_INIT] == 0.0:
            CS[S_F_LP] = f
            CS[S_F_INIT] = 1.0
        CS[S_F_LP] += (f - CS[S_F_LP]) * dt / (tau_hp + dt)
        f -= CS[S_F_LP]
    v = dxdth * wc - CP[C_KF] * f
    cff = CP[C_CFF]
    if kind == KIND_IMPROVED and CP[C_LCFF] > 0.0 and CP[C_USE_LOAD] > 0.5:
        # improved (bench): compression flow of the demanded load force's
        # change, by the same law as the robot's compression feed-forward
        cff = CP[C_LCFF]
        f_ref = (CP[C_INERTIA] * al_d + CP[C_MGL] * math.sin(th_d) + CP[C_BJ] * om_d) / dxdth
    if cff > 0.0:
        # compression flow of the reference's change: dF/dt = (K A^2 / V) * dv
        frp = CS[S_F_REF_PREV]
        if frp == frp:
            if pr * ar > pc * ac:   # loaded chamber's piston stiffness K A^2 / V
                kx = CP[C_KAR2] / (CP[C_VR0] + ar * (CP[C_STROKE] - x_now))
            else:
                kx = CP[C_KAC2] / (CP[C_VC0] + ac * x_now)
            v += cff * (f_ref - frp) / dt / kx
        CS[S_F_REF_PREV] = f_ref
    fside = CP[C_FSIDE] > 0.5 and CP[C_USE_SERVO] > 0.5
    if fside:
        # force-side law: the side that must hold the force reference is the
        # pressurised (meter-in) side; the pump then moves oil in or out of it
        # without switching the PFCV, which only switches when the force
        # reference changes sign (the loaded side really changes)
        fband = CP[C_FBAND]
        if f_ref > fband:
            CS[S_DIR] = 1.0
        elif f_ref < -fband:
            CS[S_DIR] = -1.0
    else:
        vband = CP[C_VBAND]
        if v > vband:
            CS[S_DIR] = 1.0
        elif v < -vband:
            CS[S_DIR] = -1.0
    CS[S_V] = v
    direction = CS[S_DIR]
    # ---- valve law: meter-in opened with the flow, meter-out throttled
    if direction > 0.0:     # extending: cap meters in through 1b, rod out through 1a
        if v > 0.0:
            q_in, q_out = ac * v, ar * v
        else:
            q_in, q_out = 0.0, 0.0
    else:
        if v < 0.0:
            q_in, q_out = -ar * v, -ac * v
        else:
            q_in, q_out = 0.0, 0.0
    if fside:
        # flow in or out of the pressurised chamber sets the piston velocity
        a_p = ac if direction > 0.0 else ar
        q_in = a_p * abs(v)
    u_in = CP[C_U_IN] + q_in * CP[C_IN_SCALE]
    u_in = 1.0 if u_in > 1.0 else u_in
    CS[S_U_IN_NOW] = u_in
    u_out = CP[C_U_MIN] + q_out * CP[C_OUT_SCALE]
    u_out = u_in if u_out > u_in else u_out
    if fside:
        ua, ub = u_in, u_in         # no meter-out throttling: no overrun to restrain
    elif direction > 0.0:
        ua, ub = u_out, u_in
    else:
        ua, ub = u_in, u_out
    out[1], out[2], out[4], out[5] = ua, ub, y, math.nan
    if fside:
        n_flow = _rpm(CP, -a_p * v)
    else:
        n_flow = _flow_command(CP, v)
    if kind == KIND_FLOW:
        out[0], out[3] = n_flow, MODE_FLOW
        return
    # ---- mode selection (Fig. 5): pressure mode while the discharge port is open
    lx = CP[C_LX]
    if direction > 0.0:     # discharge at B, meter-in cap
        lift, p_in, p_act = lx - y, pc, pb
    else:
        lift, p_in, p_act = y, pr, pa
    if CS[S_MODE] == MODE_FLOW:
        if lift > CP[C_LIFT_ON]:
            CS[S_MODE] = MODE_PRESSURE
    elif lift < CP[C_LIFT_OFF]:
        CS[S_MODE] = MODE_FLOW
    if CS[S_MODE] == MODE_FLOW:
        out[0], out[3] = n_flow, MODE_FLOW
        return
    # ---- pressure mode, eq. 10-11
    a_in = ac if direction > 0.0 else ar
    vv = v * direction
    q_in = a_in * vv if vv > 0.0 else 0.0
    r = q_in / (CP[C_CDAV] * u_in)
    p_d = 0.5 * CP[C_RHO] * r * r + p_in
    q = q_in + CP[C_CGAIN] * (p_d - p_act)
    if kind == KIND_IMPROVED:
        # PFCV leak feed-forward: predicted flow of the open discharge port
        p_l = p_act if CP[C_LEAK_MEAS] > 0.5 else p_d
        qa, qb = port_flows(PP, y, p_l, p_l)
        q = q + CP[C_LEAK_GAIN] * (qb if direction > 0.0 else qa)
    if q < 0.0:
        q = 0.0
    out[0] = _rpm(CP, -q if direction > 0.0 else q)
    out[3] = MODE_PRESSURE
    out[5] = p_d


def controller_arrays(kind: int, model: Model, params: ControllerParams):
    """(CP, PP, g): the kernel's parameter arrays for a controller."""
    P = pack(model)
    g = geometry_array(model.linkage)
    fb, vl, pm, im = params.feedback, params.valves, params.pressure_mode, params.improved
    ld = model.load
    CP = np.zeros(NCP)
    CP[C_KIND] = kind
    CP[C_AC], CP[C_AR] = P[K_AC], P[K_AR]
    CP[C_DISP_RPM] = P[K_DISP] / 60.0          # m^3/s per rpm
    CP[C_NLIM], CP[C_RHO], CP[C_CDAV], CP[C_LX] = P[K_NLIM], P[K_RHO], P[K_CDAV], P[K_LX]
    CP[C_KAR2] = P[K_BULK] * P[K_AR] ** 2
    CP[C_KAC2] = P[K_BULK] * P[K_AC] ** 2
    CP[C_VC0], CP[C_VR0], CP[C_STROKE] = P[K_VC0], P[K_VR0], P[K_STROKE]
    CP[C_INERTIA] = ld.inertia + ld.mass * ld.arm ** 2
    CP[C_MGL] = ld.mass * ld.gravity * ld.arm
    CP[C_BJ] = ld.damping
    CP[C_KP], CP[C_KI], CP[C_KF] = fb.kp, fb.ki, fb.force_gain
    CP[C_TAU_HP] = fb.force_highpass
    CP[C_USE_LOAD] = 1.0 if fb.load_model > 0.5 else 0.0
    CP[C_SKP], CP[C_SKD] = fb.servo_kp, fb.servo_kd
    CP[C_USE_SERVO] = 1.0 if (fb.servo_kp > 0.0 or fb.servo_kd > 0.0) else 0.0
    CP[C_TAU_W], CP[C_CFF] = fb.rate_lowpass, fb.compression_ff
    CP[C_U_IN] = vl.meter_in_opening
    CP[C_IN_SCALE] = (1.0 / (P[K_CDAV] * math.sqrt(2.0 / P[K_RHO] * vl.meter_in_dp))
                      if vl.meter_in_dp > 0.0 else 0.0)
    CP[C_U_MIN] = min(vl.meter_out_min_opening, vl.meter_in_opening)
    CP[C_OUT_SCALE] = 1.0 / (P[K_CDAV] * math.sqrt(2.0 / P[K_RHO] * max(vl.meter_out_dp, 1.0)))
    CP[C_VBAND] = vl.direction_band
    CP[C_CGAIN] = pm.v0_over_k / pm.period
    CP[C_LIFT_ON], CP[C_LIFT_OFF] = pm.lift_on, pm.lift_off
    CP[C_PRED_H] = pm.predictor_substep
    CP[C_LEAK_GAIN] = im.leak_gain
    CP[C_LEAK_MEAS] = 1.0 if im.leak_at_measured > 0.5 else 0.0
    CP[C_FSIDE] = 1.0 if vl.force_side > 0.5 else 0.0
    CP[C_FBAND] = vl.force_band
    CP[C_LCFF] = im.load_compression_ff
    return CP, P, g


# -- controllers ------------------------------------------------------------------

class FlowControl:
    """Baseline: flow control (the paper's reference [14]) with the common
    outer loop and valve law.  ``FlowControl(model, params)``.

    The arithmetic is :func:`control_step` (compiled); the object holds the
    parameter array ``CP``, the state array ``CS`` and the predictor's packed
    parameters ``PP``."""

    name = "baseline"
    label = "flow control [14]"
    kind = KIND_FLOW

    def __init__(self, model: Model, params: ControllerParams | None = None):
        self.model = model
        self.params = params or load_controller_params()
        self.CP, self.PP, self.g = controller_arrays(self.kind, model, self.params)
        self.CS = np.zeros(NCS)
        self._out = np.zeros(NCOUT)
        self.lx = self.CP[C_LX]
        self.pred = PoppetPredictor(model, self.params.pressure_mode.predictor_substep,
                                    state=self.CS[S_Y:S_YD + 1])
        self.reset()

    def reset(self, y0: float = 0.0) -> None:
        """Start of a run; ``y0`` is the known initial poppet position (used
        only by predicting controllers)."""
        cs = self.CS
        cs[:] = 0.0
        cs[S_DIR] = 1.0             # +1 extending (cap meter-in), -1 retracting
        cs[S_TH_PREV] = math.nan    # robot additions: finite-difference rate, torque reference
        cs[S_F_REF_PREV] = math.nan
        cs[S_U_IN_NOW] = self.CP[C_U_IN]
        cs[S_MODE] = MODE_FLOW
        self.pred.reset(y0)

    # read-only views of the state (diagnostics)
    @property
    def direction(self) -> int:
        return int(self.CS[S_DIR])

    @property
    def mode(self) -> int:
        return int(self.CS[S_MODE])

    @property
    def v(self) -> float:
        return float(self.CS[S_V])

    def step(self, s, d, dt: float) -> Command:
        o = self._out
        control_step(self.CP, self.CS, self.g, self.PP, s.p_a, s.p_b, s.p_cap, s.p_rod,
                     s.theta, d.theta, d.omega, d.alpha, dt, o)
        return Command(float(o[0]), float(o[1]), float(o[2]), int(o[3]), float(o[4]),
                       float(o[5]))


class PoppetPressureControl(FlowControl):
    """The paper's proposed controller: flow control plus a PFCV predictor
    (eq. 6, driven by the measured p_A, p_B) and mode selection (Fig. 5).

    Mode selection: the discharge port is B when extending (direction +1),
    A when retracting.  If the predicted poppet leaves that port open to
    tank (lift above ``lift_on``), the controller enters pressure mode and
    stays there until the predicted lift falls below ``lift_off`` (the port
    is seated); otherwise flow mode.

    Pressure mode, our reading of eq. 10-11:

    * eq. 10, the orifice law of the meter-in valve inverted:
      ``P_d = rho/2 (Q_in / (Cd A_PV))^2 + p_in`` with ``Cd A_PV`` the
      meter-in valve's Cd A at its present opening and ``p_in`` the measured
      meter-in chamber pressure;
    * eq. 11, ``Q = (V0/K) d/dt (P_d - P_act)`` read as the flow that brings
      the discharge node from its measured pressure ``P_act`` to ``P_d``
      within one period ``T_p`` plus the flow that leaves the node for the
      cylinder: ``Q_pump = Q_in + (V0/K)(P_d - P_act)/T_p``, never reversed
      against the discharge direction.  With T_p = 1 ms and V0/K = 86.7
      mm^3/MPa, 1 MPa of pressure deficit asks for 5.2 L/min (3250 rpm).
    """

    name = "proposed"
    label = "poppet-predicting pressure control"
    kind = KIND_PROPOSED


class LeakFeedforwardControl(PoppetPressureControl):
    """Our improvement, "PFCV leak feed-forward" (LFF): the proposed
    controller, plus, in pressure mode, the predicted flow that the still
    open discharge port passes to tank (orifice law with the predicted lift;
    ``leak_gain`` times it) is added to the pump flow.  Eq. 11 alone only
    replaces the leak after the pressure has fallen short; the feed-forward
    supplies it before.

    The port pressure of the leak: the bench (``leak_at_measured = 0``) takes
    the demanded P_d; the robot (``leak_at_measured = 1``) the measured
    discharge-port pressure, the flow that actually leaves now.  With the
    robot's force loop P_d (meter-in chamber pressure plus the valve drop)
    is several MPa while the open port holds the node near tank pressure:
    the leak at P_d (up to ~14 L/min, more than the pump's 9.6) saturated
    the pump for the whole transit and overshot the torque at every PFCV
    switch; the leak at the measured pressure is what eq. 11's balance
    misses and does not overshoot."""

    name = "improved"
    label = "pressure control + PFCV leak feed-forward"
    kind = KIND_IMPROVED

    @property
    def leak_gain(self) -> float:
        return float(self.CP[C_LEAK_GAIN])


CONTROLLERS = {c.name: c for c in (FlowControl, PoppetPressureControl, LeakFeedforwardControl)}


def make_controller(name: str, model: Model, params: ControllerParams | None = None):
    """Controller by name ("baseline", "proposed", "improved")."""
    try:
        return CONTROLLERS[name](model, params)
    except KeyError:
        raise ValueError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})") from None
