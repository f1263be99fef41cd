"""Joint controllers of the hydraulic joint: flow control (the paper's
reference [14]), the paper's poppet-predicting pressure control (eq. 6-11,
Fig. 5) and an improvement of our own.  The laws are written down in
``docs/control.md``; this docstring is the short version.

Every controller is an object with one method
``step(sensors, demand, dt) -> Command``.  It sees only a
:class:`hydrobiped.hydraulics.sensors.Sensors` record (pressures p_A, p_B, p_cap, p_rod,
joint angle, pump speed) and the demand; it never reads the plant.  Its
physical knowledge (linkage, areas, load, valve size, PFCV) comes from its
own :class:`~hydrobiped.params.Model` instance, by default the same file as
the plant, so plant/controller mismatch can be studied.  Gains come from
``models/controller.toml`` (:func:`load_controller_params`).

Sign conventions: v > 0 extends the cylinder (lowers theta); the cap (node B
side) is then the meter-in chamber and the pump runs at n < 0.  v < 0
retracts (theta rises), the rod side (node A) is meter-in, n > 0.

Outer loop (the same structure in all three controllers; each has its own
gains, chosen by one rule, ``[own.NAME.*]`` tables of the controller file)::

    e    = theta_d - theta
    w_c  = omega_d + kp e + ki int(e)        joint-rate command (integrator held
                                             while in pressure mode)
    F    = p_cap A_c - p_rod A_r             measured cylinder force
    v    = dx/dtheta w_c - kf HP(F)          demanded piston velocity
    Q_in = A_in |v|                          meter-in flow (A_c or A_r)

``HP`` is a first-order high-pass (time constant ``force_highpass``): the
static load is not fed back, only its changes, so the term is the small
active damping the lightly damped oil-column/pendulum mode needs (a
dashpot 1/kf in series with the oil spring) and not a force servo.

Valve law: the meter-in valve opens with the demanded flow (flow mode) or
stays at the fixed opening ``pressure_mode.valve_opening`` (pressure mode,
eq. 10's A_PV); the meter-out valve is throttled to drop ``meter_out_dp``
at the demanded meter-out flow, so the pump's suction side stays the
low-pressure side also under an overrunning load.  Which side is meter-in
follows the sign of v with a hysteresis of ``direction_band``.

Flow mode: ``n = -/+ Q_in / D_p``.

Pressure mode (proposed and improved; Fig. 5): entered when the predicted
poppet leaves the port that must discharge open to tank; the discharge side
is then latched until the predicted poppet seats that port.  Eq. 10-11:
``P_d = max(rho/2 (Q_in / (Cd A_PV))^2 + p_meter-in, p_suction + dp_switch)``,
``Q_pump = Q_in + (V0/K) (P_d - P_port) / T_p`` (never reversed).

Drive: every controller's pump command is slew-limited (``drive.max_slew``,
rpm/s) before the speed-limit clip: a real servo motor cannot reverse a
pump faster.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from hydrobiped.hydraulics.circuit import (pack, pfcv_area, K_CAP_AREA, K_ROD_AREA, K_VALVE_CD_AREA, K_PUMP_DISPLACEMENT, K_PUMP_SPEED_LIMIT, K_OIL_DENSITY, K_POPPET_STROKE,
                      K_BULK_MODULUS, K_VOLUME_CAP0, K_VOLUME_ROD0, K_CYLINDER_STROKE, K_POPPET_CD, K_VALVE_DP_CRITICAL)
from hydrobiped.hydraulics.laws import orifice_flow
from hydrobiped.hydraulics.linkage import geometry_array, kinematics
from hydrobiped.params import (UNIT, Model, ModelFileError, field_key, models_dir, q, read_toml,
                     section_from)
from hydrobiped.runlog import MODE_FLOW, MODE_PRESSURE
from hydrobiped.control.poppet import PoppetPredictor, port_flows, predict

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
    "rpm_per_s": 1.0,               # pump speeds stay in rpm
})


def cq(default: float, unit: str, lo: float = -math.inf, hi: float = math.inf,
       doc: str = "", lo_open: bool = False):
    """A controller parameter field (:func:`params.q` with the controller's units)."""
    return q(default, unit, lo, hi, doc, lo_open, units=_UNIT)


@dataclass(frozen=True)
class Feedback:
    kp: float = cq(30.0, "per_s", 0, doc="position gain on the joint-rate command")
    ki: float = cq(20.0, "per_s2", 0, doc="integral gain (held in pressure mode)")
    rate_gain: float = cq(0.0, "", 0,
                          doc="kd: joint-rate command per rad/s of rate error "
                              "(omega_d - omega_est)")
    force_gain: float = cq(300.0, "mm_per_s_per_kn", 0,
                           doc="kf: piston velocity per N of high-passed force (active damping)")
    force_highpass: float = cq(0.2, "s", 0,
                               doc="time constant of the force high-pass; 0 = no high-pass")
    load_model: float = cq(0.0, "", 0, 1,
                           doc="1: the force is taken against the model's load force")
    rate_lowpass: float = cq(0.0, "s", 0,
                             doc="low-pass time constant of the finite-difference joint rate "
                                 "omega_est (rate_gain only)")
    # robot additions (default OFF)
    servo_kp: float = cq(0.0, "nm_per_rad", 0,
                         doc="torque reference tau_r = servo_kp e + servo_kd (omega_d - "
                             "omega_est) added to the expected force (robot); 0 = off")
    servo_kd: float = cq(0.0, "nms_per_rad", 0, doc="damping of the torque reference")
    torque_feedforward: float = cq(0.0, "", 0, 1,
                                   doc="1: the force is taken against the demand's torque "
                                       "feed-forward (the robot's planned hip torque)")
    compression_ff: float = cq(0.0, "", 0, 2,
                               doc="fraction of the compression flow (V/K) dF/dt of the "
                                   "torque feed-forward's change fed forward")


@dataclass(frozen=True)
class ValveLaw:
    meter_in_opening: float = cq(0.2, "", 0, 1, lo_open=True,
                                 doc="meter-in opening at zero flow (the least)")
    meter_in_dp: float = cq(0.3, "mpa", 0,
                            doc="meter-in opening grows to drop this at the demanded flow; 0 = fixed")
    meter_out_dp: float = cq(2.0, "mpa", 0, doc="meter-out drop at the demanded flow")
    meter_out_min_opening: float = cq(0.01, "", 0, 1, doc="u_min")
    direction_band: float = cq(0.5, "mm_per_s", 0, doc="hysteresis of the meter-in side choice")


@dataclass(frozen=True)
class PressureMode:
    v0_over_k: float = cq(86.7, "mm3_per_mpa", 0, lo_open=True, doc="eq. 11 V0/K")
    period: float = cq(0.001, "s", 0, lo_open=True, doc="T_p of eq. 11 (dP/dt ~ (P_d-P)/T_p)")
    lift_on: float = cq(0.05, "mm", 0, doc="enter pressure mode above this discharge-port lift")
    lift_off: float = cq(0.001, "mm", 0, doc="back to flow mode below this lift (seated)")
    valve_opening: float = cq(0.2, "", 0, 1,
                              doc="meter-in opening held in pressure mode (eq. 10's A_PV); "
                                  "0: the flow law's opening (robot, legacy)")
    switch_dp: float = cq(0.3, "mpa", 0,
                          doc="least discharge pressure above the suction port in pressure "
                              "mode, so the poppet crosses promptly; 0: none and no flow cap")
    rest_side: float = cq(0.0, "", -1, 1,
                          doc="the demand's side before the demand first moves: 0 unknown, "
                              "no pressure mode (bench); +1 assumed extending (robot, the "
                              "former default for every controller)")
    side_from_demand: float = cq(1.0, "", 0, 1,
                                 doc="1: the discharge side of the mode selection is the "
                                     "demand's, one pressure-mode cycle per demand reversal "
                                     "(Fig. 5); 0: the command velocity's, every reversal "
                                     "(robot, legacy)")
    rest_hold: float = cq(0.0, "s", 0,
                          doc="once the demanded piston speed has stayed within the direction "
                              "band this long, the demand is at rest and the side is the "
                              "command's: a reversal that only the feedback asks for (a load "
                              "reversal of the standing robot) gets its pressure-mode cycle; "
                              "0: never (bench)")
    predictor_substep: float = cq(2e-5, "s", 0, 1e-3, lo_open=True,
                                  doc="PFCV predictor sub-step")


@dataclass(frozen=True)
class Drive:
    max_slew: float = cq(50000.0, "rpm_per_s", 0, lo_open=True,
                         doc="largest change of the pump command per second (servo drive)")


@dataclass(frozen=True)
class Improved:
    leak_gain: float = cq(1.0, "", 0, doc="fraction of the predicted PFCV leak fed forward")
    leak_at_measured: float = cq(0.0, "", 0, 1,
                                 doc="1: the leak is predicted at the measured discharge-port "
                                     "pressure (the flow leaving now), 0: at P_d (bench)")
    load_compression_ff: float = cq(0.0, "", 0, 2,
                                    doc="gain of the feed-forward of the oil-compression flow "
                                        "of the demanded load force (bench load model); 0 = off")
    expected_load_damping: float = cq(0.0, "", 0, 1,
                                      doc="1: the damping force feedback is taken against the "
                                          "bench load model's force (no droop under load)")
    seat_anticipation: float = cq(0.0, "", 0, 1,
                                  doc="1: the pressure-mode flow beyond Q_in is no more than "
                                      "the drive can take back before the predicted seat; 0 = off")
    seat_reaction: float = cq(0.0, "s", 0, 0.1,
                              doc="with seat_anticipation: time the drive needs before it "
                                  "starts taking the surplus back (a lagging motor); 0 = none")


CONTROLLER_SECTIONS = {"feedback": Feedback, "valves": ValveLaw,
                       "pressure_mode": PressureMode, "drive": Drive, "improved": Improved}


# the controllers that may have their own tables ([own.NAME.feedback], .valves, .pressure_mode)
OWN_NAMES = ("baseline", "proposed", "improved")
OWN_SECTIONS = ("feedback", "valves", "pressure_mode")


@dataclass(frozen=True)
class ControllerParams:
    """The gains of the three controllers.  The sections hold the shared
    values; ``own`` holds (controller, section, field, SI value, shared value)
    entries of a controller's own outer loop (file tables
    ``[own.proposed.feedback]``, ...), applied by :meth:`for_controller` as long as
    the shared value is still the one the entry was made against: a study
    that sets a shared key (``feedback.kp_per_s``) sets it for every
    controller."""
    feedback: Feedback = field(default_factory=Feedback)
    valves: ValveLaw = field(default_factory=ValveLaw)
    pressure_mode: PressureMode = field(default_factory=PressureMode)
    drive: Drive = field(default_factory=Drive)
    improved: Improved = field(default_factory=Improved)
    own: tuple = ()

    def replace(self, **kw) -> "ControllerParams":
        """``p.replace(**{"pressure_mode.v0_over_k": 1e-13})`` (SI values): a
        shared value; ``p.replace(**{"proposed.feedback.kp": 20.0})``: that
        controller's own value."""
        out = self
        for key, val in kw.items():
            parts = key.split(".")
            if len(parts) == 3:
                name, sec, fld = parts
                if name not in OWN_NAMES or sec not in OWN_SECTIONS:
                    raise KeyError(f"{key}: not a controller's own key")
                keep = tuple(o for o in out.own if o[:3] != (name, sec, fld))
                shared = float(getattr(getattr(out, sec), fld))
                out = dataclasses.replace(out, own=keep + ((name, sec, fld, float(val), shared),))
                continue
            sec, _, fld = key.partition(".")
            cur = dataclasses.replace(getattr(out, sec), **{fld: val})
            out = dataclasses.replace(out, **{sec: cur})
        return out

    def for_controller(self, name: str) -> "ControllerParams":
        """The gains controller ``name`` runs with: the shared values with its
        own entries applied (and no ``own`` left)."""
        out = dataclasses.replace(self, own=())
        for who, sec, fld, val, shared in self.own:
            if who == name and getattr(getattr(self, sec), fld) == shared:
                out = dataclasses.replace(
                    out, **{sec: dataclasses.replace(getattr(out, sec), **{fld: val})})
        return out


def default_controller_path() -> Path:
    return models_dir() / "controller.toml"


def load_controller_params(path: str | Path | None = None) -> ControllerParams:
    """Read ``models/controller.toml`` (or ``path``); missing keys keep defaults."""
    p = Path(path) if path is not None else default_controller_path()
    where = str(p)
    data, _ = read_toml(p, "controller file")
    out = ControllerParams()
    for sec, table in data.items():
        if sec in ("name", "own"):
            continue
        if sec not in CONTROLLER_SECTIONS or not isinstance(table, dict):
            raise ModelFileError(f"{where}: [{sec}]: unknown section "
                                 f"(known: {', '.join((*CONTROLLER_SECTIONS, 'own'))})")
        out = dataclasses.replace(out, **{sec: section_from(
            f"{where}: [{sec}]", CONTROLLER_SECTIONS[sec], table, getattr(out, sec))})
    return dataclasses.replace(out, own=_own_entries(where, data, out))


def _own_entries(where: str, data: dict, shared: ControllerParams) -> tuple:
    """The (controller, section, field, SI value, shared value) entries of the tables
    ``[own.NAME.feedback]`` / ``[own.NAME.valves]`` (a controller's own outer loop)."""
    own = []
    tables_of = data.get("own", {})
    for name, tables in tables_of.items() if isinstance(tables_of, dict) else ():
        if name not in OWN_NAMES or not isinstance(tables, dict):
            raise ModelFileError(f"{where}: [own.{name}]: unknown controller "
                                 f"(known: {', '.join(OWN_NAMES)})")
        for sec, table in tables.items():
            if sec not in OWN_SECTIONS:
                raise ModelFileError(f"{where}: [own.{name}.{sec}]: unknown section "
                                     f"(known: {', '.join(OWN_SECTIONS)})")
            mine = section_from(f"{where}: [own.{name}.{sec}]", CONTROLLER_SECTIONS[sec], table,
                                getattr(shared, sec))
            own += [(name, sec, f.name, float(getattr(mine, f.name)),
                     float(getattr(getattr(shared, sec), f.name)))
                    for f in dataclasses.fields(mine) if field_key(f) in table]
    return tuple(own)


# -- signals ----------------------------------------------------------------------

@dataclass(slots=True)
class Demand:
    """Joint demand: angle (rad), rate (rad/s), acceleration (rad/s^2) and the
    torque the motion is expected to need (N m, the robot's plan)."""
    theta: float
    omega: float = 0.0
    alpha: float = 0.0
    torque: float = 0.0     # torque feed-forward, N m (used with feedback.torque_feedforward)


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
# gains by :func:`controller_arrays`) and a state array ``CS`` (``S_*``).
# The classes below keep the ``step(sensors, demand, dt) -> Command`` API
# (the bench); the robot's hip calls :func:`control_step` from its own fused
# kernel.  The step is split into small compiled stages, one per block of
# the control law (outer loop, side choice, valves, mode, pressure mode,
# drive).

KIND_FLOW, KIND_PROPOSED, KIND_IMPROVED = 0, 1, 2

# CP: the packed parameter layout (one name per slot)
CP_NAMES = (
    "kind", "cap_area", "rod_area", "displacement_per_rpm", "speed_limit", "density",
    "valve_cda_max", "pfcv_stroke", "bulk_rod_area2", "bulk_cap_area2", "cap_volume0",
    "rod_volume0", "stroke", "load_inertia", "load_mgl", "load_damping", "kp", "ki",
    "force_gain", "force_highpass", "use_load_model", "use_torque_ff", "servo_kp", "servo_kd",
    "rate_lowpass", "compression_ff", "meter_in_opening", "meter_in_scale",
    "meter_out_min", "meter_out_scale", "direction_band", "eq11_gain", "lift_on",
    "lift_off", "predictor_substep", "leak_gain", "leak_at_measured",
    "load_compression_ff", "pm_opening", "switch_dp", "max_slew", "rate_gain",
    "switch_flow", "seat_anticipation", "expected_load_damping", "side_from_demand",
    "rest_side", "rest_hold", "seat_reaction",
)
(C_KIND, C_AC, C_AR, C_DISP_RPM, C_NLIM, C_RHO, C_CDAV, C_LX, C_KAR2, C_KAC2, C_VC0, C_VR0,
 C_STROKE, C_INERTIA, C_MGL, C_BJ, C_KP, C_KI, C_KF, C_TAU_HP, C_USE_LOAD, C_USE_TFF, C_SKP, C_SKD,
 C_TAU_W, C_CFF, C_U_IN, C_IN_SCALE, C_U_MIN, C_OUT_SCALE, C_VBAND, C_CGAIN,
 C_LIFT_ON, C_LIFT_OFF, C_PRED_H, C_LEAK_GAIN, C_LEAK_MEAS, C_LCFF,
 C_PM_OPEN, C_SWITCH_DP, C_SLEW, C_KD, C_Q_SWITCH, C_SEAT_ANT, C_IMP_LOAD,
 C_SIDE_DEMAND, C_REST_SIDE, C_REST_CMD, C_SEAT_T) = range(len(CP_NAMES))
NCP = len(CP_NAMES)

# CS: the controller's state
CS_NAMES = ("integral", "force_lowpass", "force_lp_started", "direction", "velocity",
            "theta_prev", "rate_estimate", "force_ref_prev", "meter_in_opening", "mode",
            "poppet_y", "poppet_yd", "n_prev", "demand_direction", "armed", "demand_rest_time")
(S_IE, S_F_LP, S_F_INIT, S_DIR, S_V, S_TH_PREV, S_W_EST, S_F_REF_PREV, S_U_IN_NOW, S_MODE,
 S_Y, S_YD, S_N_PREV, S_DDIR, S_ARMED, S_REST_T) = range(len(CS_NAMES))
NCS = len(CS_NAMES)

# kernel output: n_cmd, valve_1a, valve_1b, mode, y_pred, p_demand
(O_N, O_U1A, O_U1B, O_MODE, O_Y_PRED, O_P_DEMAND) = range(6)
NCOUT = 6


@njit(cache=True)
def _rpm(CP, q):
    """Pump speed for a flow (m^3/s), + = discharge at A (n > 0), unclipped."""
    return q / CP[C_DISP_RPM]


@njit(cache=True)
def _flow_command(CP, v):
    # extending (v > 0): discharge at B into the cap, n < 0
    return _rpm(CP, -CP[C_AC] * v) if v > 0.0 else _rpm(CP, -CP[C_AR] * v)


@njit(cache=True)
def _highpass(CP, CS, f, dt):
    """First-order high-pass of the force (time constant ``force_highpass``)."""
    tau_hp = CP[C_TAU_HP]
    if tau_hp <= 0.0:
        return f
    if CS[S_F_INIT] == 0.0:
        CS[S_F_LP] = f
        CS[S_F_INIT] = 1.0
    CS[S_F_LP] += (f - CS[S_F_LP]) * dt / (tau_hp + dt)
    return f - CS[S_F_LP]


@njit(cache=True)
def _rate_estimate(CP, CS, th, dt):
    """Joint rate from the measured angle: a finite difference, low-passed
    with ``rate_lowpass`` (0 at the first sample)."""
    th_prev = CS[S_TH_PREV]
    if th_prev == th_prev:      # not nan
        w = (th - th_prev) / dt
        tau_w = CP[C_TAU_W]
        if tau_w <= 0.0:
            CS[S_W_EST] = w
        else:
            CS[S_W_EST] = CS[S_W_EST] + (w - CS[S_W_EST]) * dt / (tau_w + dt)
    CS[S_TH_PREV] = th
    return CS[S_W_EST]


@njit(cache=True)
def _compression_flow(CP, CS, f_ref, pc, pr, x_now, dt, gain):
    """Piston velocity that compresses the loaded chamber for the change of
    the force reference ``f_ref`` over one period: dF = (K A^2 / V) dx."""
    frp = CS[S_F_REF_PREV]
    CS[S_F_REF_PREV] = f_ref
    if frp != frp:
        return 0.0
    ac, ar = CP[C_AC], CP[C_AR]
    if pr * ar > pc * ac:   # loaded chamber's piston stiffness K A^2 / V
        kx = CP[C_KAR2] / (CP[C_VR0] + ar * (CP[C_STROKE] - x_now))
    else:
        kx = CP[C_KAC2] / (CP[C_VC0] + ac * x_now)
    return gain * (f_ref - frp) / dt / kx


@njit(cache=True)
def _load_model_force(CP, th, om_d, al_d, dxdth):
    """Cylinder force of the bench's pendulum load model at angle ``th``."""
    return (CP[C_INERTIA] * al_d + CP[C_MGL] * math.sin(th) + CP[C_BJ] * om_d) / dxdth


@njit(cache=True)
def _outer_loop(CP, CS, g, pc, pr, th, th_d, om_d, al_d, tau_ff, dt):
    """(v, v_d): the piston velocity command (m/s, + extends) and the piston
    velocity of the demand alone (dx/dtheta omega_d)."""
    x_now, dxdth, _, _, _, _, _ = kinematics(g, th)
    e = th_d - th
    if CS[S_MODE] == MODE_FLOW or CP[C_KIND] == KIND_FLOW or CP[C_SIDE_DEMAND] < 0.5:
        CS[S_IE] += e * dt          # held while in pressure mode (not in the legacy law)
    wc = om_d + CP[C_KP] * e + CP[C_KI] * CS[S_IE]
    servo = CP[C_SKP] > 0.0 or CP[C_SKD] > 0.0
    w_est = 0.0
    if CP[C_KD] > 0.0 or servo:
        w_est = _rate_estimate(CP, CS, th, dt)
        wc += CP[C_KD] * (om_d - w_est)
    f = pc * CP[C_AC] - pr * CP[C_AR]
    f_exp = 0.0                     # the force the demand is expected to need
    if CP[C_USE_TFF] > 0.5:
        f_exp = tau_ff / dxdth
    elif CP[C_USE_LOAD] > 0.5 or (CP[C_KIND] == KIND_IMPROVED and CP[C_IMP_LOAD] > 0.5):
        f_exp = _load_model_force(CP, th, om_d, al_d, dxdth)
    if servo:                       # robot option: a servo-like torque reference
        f_exp += (CP[C_SKP] * e + CP[C_SKD] * (om_d - w_est)) / dxdth
    v = dxdth * wc - CP[C_KF] * _highpass(CP, CS, f - f_exp, dt)
    if CP[C_KIND] == KIND_IMPROVED and CP[C_LCFF] > 0.0:
        # improved (bench): compression flow of the demanded load force's change
        f_dem = _load_model_force(CP, th_d, om_d, al_d, dxdth)
        v += _compression_flow(CP, CS, f_dem, pc, pr, x_now, dt, CP[C_LCFF])
    elif CP[C_CFF] > 0.0 and (CP[C_USE_TFF] > 0.5 or servo):
        v += _compression_flow(CP, CS, f_exp, pc, pr, x_now, dt, CP[C_CFF])
    return v, dxdth * om_d


@njit(cache=True)
def _choose_side(CP, CS, v):
    """Meter-in side (+1 cap, -1 rod) with hysteresis; held while latched."""
    if CS[S_MODE] == MODE_PRESSURE and CP[C_SIDE_DEMAND] > 0.5:
        return CS[S_DIR]
    band = CP[C_VBAND]
    if v > band:
        CS[S_DIR] = 1.0
    elif v < -band:
        CS[S_DIR] = -1.0
    return CS[S_DIR]


@njit(cache=True)
def _meter_flows(CP, direction, v):
    """(meter-in flow, meter-out flow), m^3/s, for the chosen side."""
    ac, ar = CP[C_AC], CP[C_AR]
    vv = v * direction
    if vv <= 0.0:
        return 0.0, 0.0
    if direction > 0.0:
        return ac * vv, ar * vv
    return ar * vv, ac * vv


@njit(cache=True)
def _valve_openings(CP, direction, q_in, q_out, pressure_mode):
    """(valve 1a, valve 1b, meter-in opening)."""
    if pressure_mode and CP[C_PM_OPEN] > 0.0:
        u_in = CP[C_PM_OPEN]
    else:
        u_in = CP[C_U_IN] + q_in * CP[C_IN_SCALE]
        u_in = 1.0 if u_in > 1.0 else u_in
    u_out = CP[C_U_MIN] + q_out * CP[C_OUT_SCALE]
    u_out = u_in if u_out > u_in else u_out
    if direction > 0.0:
        return u_out, u_in, u_in
    return u_in, u_out, u_in


@njit(cache=True)
def _discharge_lift(CP, direction, y):
    """Predicted lift of the port that must discharge (B when extending)."""
    return CP[C_LX] - y if direction > 0.0 else y


@njit(cache=True)
def _demand_side(CP, CS, v_d):
    """Side the *demanded* piston velocity ``v_d`` asks for (+1 extends), with
    the same hysteresis as the meter-in side."""
    band, old = CP[C_VBAND], CS[S_DDIR]
    if v_d > band:
        CS[S_DDIR] = 1.0
    elif v_d < -band:
        CS[S_DDIR] = -1.0
    if CS[S_DDIR] != old:
        CS[S_ARMED] = 1.0       # a demand reversal: one pressure-mode cycle allowed
    return CS[S_DDIR]


@njit(cache=True)
def _demand_at_rest(CP, CS, v_d, dt):
    """Whether the demanded piston speed has stayed within the direction band
    for ``rest_hold`` (never when it is 0)."""
    if abs(v_d) > CP[C_VBAND]:
        CS[S_REST_T] = 0.0
    else:
        CS[S_REST_T] += dt
    return CP[C_REST_CMD] > 0.0 and CS[S_REST_T] >= CP[C_REST_CMD]


@njit(cache=True)
def _select_mode(CP, CS, v_d, y, dt):
    """Fig. 5: pressure mode from the moment the predicted poppet leaves open
    the port that the demanded motion must discharge through, until it seats
    that port; the side is latched meanwhile.  One mode cycle per demand
    reversal: a reversal that only the feedback asks for (an overshoot) is
    left to flow mode.  Before the demand first moves its side is
    ``rest_side`` (0: unknown, no pressure mode)."""
    if CS[S_MODE] == MODE_FLOW:
        side = _demand_side(CP, CS, v_d)
        if CP[C_SIDE_DEMAND] < 0.5 or _demand_at_rest(CP, CS, v_d, dt):
            side, CS[S_ARMED] = CS[S_DIR], 1.0  # the command's side (legacy; a demand at rest)
        if side != 0.0 and CS[S_ARMED] > 0.5 and _discharge_lift(CP, side, y) > CP[C_LIFT_ON]:
            CS[S_MODE] = MODE_PRESSURE
            CS[S_DIR] = side
            CS[S_ARMED] = 0.0
    elif _discharge_lift(CP, CS[S_DIR], y) < CP[C_LIFT_OFF]:
        CS[S_MODE] = MODE_FLOW
        _demand_side(CP, CS, v_d)
    return CS[S_MODE]


@njit(cache=True)
def _pressure_flow(CP, PP, CS, direction, q_in, u_in, y, pa, pb, pc, pr):
    """Eq. 10-11: (pump flow >= 0 out of the discharge port, P_d)."""
    if direction > 0.0:     # discharge at B into the cap
        p_in, p_act, p_suc = pc, pb, pa
    else:
        p_in, p_act, p_suc = pr, pa, pb
    r = q_in / (CP[C_CDAV] * u_in)
    p_d = 0.5 * CP[C_RHO] * r * r + p_in
    if CP[C_SWITCH_DP] > 0.0:       # the minimum switching pressure
        p_min = p_suc + CP[C_SWITCH_DP]
        p_d = p_min if p_d < p_min else p_d
    q = q_in + CP[C_CGAIN] * (p_d - p_act)
    if CP[C_KIND] == KIND_IMPROVED:
        # PFCV leak feed-forward: predicted flow of the open discharge port
        p_l = p_act if CP[C_LEAK_MEAS] > 0.5 else p_d
        qa, qb = port_flows(PP, y, p_l, p_l)
        q = q + CP[C_LEAK_GAIN] * (qb if direction > 0.0 else qa)
    q_max = q_in + CP[C_Q_SWITCH] if CP[C_SWITCH_DP] > 0.0 else math.inf
    if CP[C_KIND] == KIND_IMPROVED and CP[C_SEAT_ANT] > 0.0:
        q_max = min(q_max, q_in + _seat_allowance(CP, CS, direction, y))
    q = q_max if q > q_max else q
    return (q if q > 0.0 else 0.0), p_d


@njit(cache=True)
def _seat_allowance(CP, CS, direction, y):
    """Improved: the pump flow beyond Q_in that the slew-limited drive can
    still take back before the predicted poppet seats the discharge port
    (remaining lift over the predicted poppet speed)."""
    lift = _discharge_lift(CP, direction, y)
    closing = -CS[S_YD] if direction < 0.0 else CS[S_YD]   # speed towards the seat
    if closing <= 0.0:
        return math.inf
    t_seat = lift / closing - CP[C_SEAT_T]     # less the drive's reaction time
    if t_seat <= 0.0:
        return 0.0
    return CP[C_SEAT_ANT] * CP[C_SLEW] * t_seat * CP[C_DISP_RPM]


@njit(cache=True)
def _drive(CP, CS, n, dt):
    """Slew limit, then the speed limit: what the servo drive is asked."""
    n_prev, dn = CS[S_N_PREV], CP[C_SLEW] * dt
    if n > n_prev + dn:
        n = n_prev + dn
    elif n < n_prev - dn:
        n = n_prev - dn
    nlim = CP[C_NLIM]
    n = nlim if n > nlim else (-nlim if n < -nlim else n)
    CS[S_N_PREV] = n
    return n


@njit(cache=True)
def control_step(CP, CS, g, PP, pa, pb, pc, pr, th, th_d, om_d, al_d, tau_ff, dt, out):
    """One control period of any of the three controllers (``CP[C_KIND]``)
    from the sensor values (pa, pb, pc, pr, th) and the demand (angle, rate,
    acceleration, torque feed-forward); updates the state ``CS`` and writes
    (n_cmd, valve_1a, valve_1b, mode, y_pred, p_d) into ``out``.  ``PP``: the
    predictor's packed circuit parameters."""
    kind = int(CP[C_KIND])
    y = math.nan
    if kind != KIND_FLOW:       # PFCV predictor (eq. 6) on the measured port pressures
        CS[S_Y], CS[S_YD] = predict(PP, CS[S_Y], CS[S_YD], pa, pb, dt, CP[C_PRED_H])
        y = CS[S_Y]
    v, v_d = _outer_loop(CP, CS, g, pc, pr, th, th_d, om_d, al_d, tau_ff, dt)
    CS[S_V] = v
    direction = _choose_side(CP, CS, v)
    mode = MODE_FLOW
    if kind != KIND_FLOW:
        mode = _select_mode(CP, CS, v_d, y, dt)
        direction = CS[S_DIR]
    q_in, q_out = _meter_flows(CP, direction, v)
    ua, ub, u_in = _valve_openings(CP, direction, q_in, q_out, mode == MODE_PRESSURE)
    CS[S_U_IN_NOW] = u_in
    p_d = math.nan
    if mode == MODE_PRESSURE:
        q, p_d = _pressure_flow(CP, PP, CS, direction, q_in, u_in, y, pa, pb, pc, pr)
        n = _rpm(CP, -q if direction > 0.0 else q)
    else:
        n = _flow_command(CP, v)
    out[O_N] = _drive(CP, CS, n, dt)
    out[O_U1A], out[O_U1B], out[O_MODE] = ua, ub, mode
    out[O_Y_PRED], out[O_P_DEMAND] = y, p_d


def controller_arrays(kind: int, model: Model, params: ControllerParams):
    """(CP, PP, g): the kernel's parameter arrays for a controller."""
    P = pack(model)
    g = geometry_array(model.linkage)
    fb, vl, pm, im = params.feedback, params.valves, params.pressure_mode, params.improved
    ld = model.load
    CP = np.full(NCP, np.nan)
    CP[C_KIND] = kind
    CP[C_AC], CP[C_AR] = P[K_CAP_AREA], P[K_ROD_AREA]
    CP[C_DISP_RPM] = P[K_PUMP_DISPLACEMENT] / 60.0          # m^3/s per rpm
    CP[C_NLIM], CP[C_RHO], CP[C_CDAV], CP[C_LX] = P[K_PUMP_SPEED_LIMIT], P[K_OIL_DENSITY], P[K_VALVE_CD_AREA], P[K_POPPET_STROKE]
    CP[C_KAR2] = P[K_BULK_MODULUS] * P[K_ROD_AREA] ** 2
    CP[C_KAC2] = P[K_BULK_MODULUS] * P[K_CAP_AREA] ** 2
    CP[C_VC0], CP[C_VR0], CP[C_STROKE] = P[K_VOLUME_CAP0], P[K_VOLUME_ROD0], P[K_CYLINDER_STROKE]
    CP[C_INERTIA] = ld.inertia + ld.mass * ld.arm ** 2
    CP[C_MGL] = ld.mass * ld.gravity * ld.arm
    CP[C_BJ] = ld.damping
    CP[C_KP], CP[C_KI], CP[C_KF], CP[C_KD] = fb.kp, fb.ki, fb.force_gain, fb.rate_gain
    CP[C_TAU_HP] = fb.force_highpass
    CP[C_USE_LOAD] = 1.0 if fb.load_model > 0.5 else 0.0
    CP[C_USE_TFF] = 1.0 if fb.torque_feedforward > 0.5 else 0.0
    CP[C_SKP], CP[C_SKD] = fb.servo_kp, fb.servo_kd
    CP[C_TAU_W], CP[C_CFF] = fb.rate_lowpass, fb.compression_ff
    _pack_valves(CP, P, vl)
    CP[C_CGAIN] = pm.v0_over_k / pm.period
    CP[C_LIFT_ON], CP[C_LIFT_OFF] = pm.lift_on, pm.lift_off
    CP[C_PRED_H] = pm.predictor_substep
    CP[C_PM_OPEN], CP[C_SWITCH_DP] = pm.valve_opening, pm.switch_dp
    CP[C_SIDE_DEMAND] = 1.0 if pm.side_from_demand > 0.5 else 0.0
    CP[C_REST_SIDE] = float(np.sign(pm.rest_side))
    CP[C_REST_CMD] = pm.rest_hold
    # what the fully open PFCV port passes to tank at the switching pressure
    CP[C_Q_SWITCH] = orifice_flow(P[K_POPPET_CD] * pfcv_area(P, P[K_POPPET_STROKE]), pm.switch_dp, P[K_OIL_DENSITY],
                                  P[K_VALVE_DP_CRITICAL])
    CP[C_SLEW] = params.drive.max_slew
    CP[C_LEAK_GAIN] = im.leak_gain
    CP[C_LEAK_MEAS] = 1.0 if im.leak_at_measured > 0.5 else 0.0
    CP[C_LCFF] = im.load_compression_ff
    CP[C_SEAT_ANT] = im.seat_anticipation
    CP[C_SEAT_T] = im.seat_reaction
    CP[C_IMP_LOAD] = im.expected_load_damping
    assert not np.isnan(CP).any(), "controller_arrays left a CP slot unset"
    return CP, P, g


def _pack_valves(CP, P, vl: ValveLaw) -> None:
    CP[C_U_IN] = vl.meter_in_opening
    CP[C_IN_SCALE] = (1.0 / (P[K_VALVE_CD_AREA] * math.sqrt(2.0 / P[K_OIL_DENSITY] * vl.meter_in_dp))
                      if vl.meter_in_dp > 0.0 else 0.0)
    CP[C_U_MIN] = min(vl.meter_out_min_opening, vl.meter_in_opening)
    CP[C_OUT_SCALE] = 1.0 / (P[K_VALVE_CD_AREA] * math.sqrt(2.0 / P[K_OIL_DENSITY] * max(vl.meter_out_dp, 1.0)))
    CP[C_VBAND] = vl.direction_band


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
        self.params = (params or load_controller_params()).for_controller(self.name)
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
        cs[S_DDIR] = self.CP[C_REST_SIDE]   # the demand's side until the demand moves
        cs[S_ARMED] = 1.0
        cs[S_TH_PREV] = math.nan    # finite-difference rate, compression feed-forward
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
                     s.theta, d.theta, d.omega, d.alpha, d.torque, dt, o)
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
