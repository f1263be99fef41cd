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

from .circuit import (pack, K_AC, K_AR, K_CDAV, K_DISP, K_NLIM, K_RHO, K_LX, K_BULK,
                      K_VC0, K_VR0, K_STROKE)
from .linkage import geometry_array, kinematics
from .params import UNIT, Model, ModelFileError, models_dir
from .runlog import MODE_FLOW, MODE_PRESSURE
from .poppet import PoppetPredictor

__all__ = [
    "Demand", "Command", "ControllerParams", "load_controller_params",
    "default_controller_path", "FlowControl", "PoppetPressureControl",
    "LeakFeedforwardControl", "CONTROLLERS", "make_controller",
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
    """A controller parameter field (params.q with the controller's units)."""
    return field(default=default * _UNIT[unit],
                 metadata={"unit": unit, "lo": lo, "hi": hi, "doc": doc,
                           "lo_open": lo_open})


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


def _key(f) -> str:
    return f"{f.name}_{f.metadata['unit']}" if f.metadata["unit"] else f.name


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
        cls = CONTROLLER_SECTIONS[sec]
        fields = {_key(f): f for f in dataclasses.fields(cls)}
        kw = {}
        for k, v in table.items():
            if k not in fields:
                raise ModelFileError(f"{where}: [{sec}].{k}: unknown key "
                                     f"(known: {', '.join(sorted(fields))})")
            f = fields[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ModelFileError(f"{where}: [{sec}].{k}: expected a finite number, got {v!r}")
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            if v < lo or v > hi or (f.metadata["lo_open"] and v <= lo):
                raise ModelFileError(f"{where}: [{sec}].{k}: {v:g} out of range "
                                     f"[{lo:g}, {hi:g}]")
            kw[f.name] = float(v) * _UNIT[f.metadata["unit"]]
        out = dataclasses.replace(out, **{sec: dataclasses.replace(getattr(out, sec), **kw)})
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


# -- controllers ------------------------------------------------------------------

class FlowControl:
    """Baseline: flow control (the paper's reference [14]) with the common
    outer loop and valve law.  ``FlowControl(model, params)``."""

    name = "baseline"
    label = "flow control [14]"

    def __init__(self, model: Model, params: ControllerParams | None = None):
        self.model = model
        self.params = params or load_controller_params()
        P = pack(model)
        self.g = geometry_array(model.linkage)
        self.ac, self.ar = P[K_AC], P[K_AR]
        self.disp_rpm = P[K_DISP] / 60.0          # m^3/s per rpm
        self.nlim = P[K_NLIM]
        self.rho = P[K_RHO]
        self.cdav = P[K_CDAV]
        self.lx = P[K_LX]
        self.kbulk, self.v_cap0, self.v_rod0, self.stroke = P[K_BULK], P[K_VC0], P[K_VR0], P[K_STROKE]
        ld = model.load
        self.inertia = ld.inertia + ld.mass * ld.arm ** 2
        self.mgl = ld.mass * ld.gravity * ld.arm
        self.bj = ld.damping
        fb, vl = self.params.feedback, self.params.valves
        self.kp, self.ki, self.kf = fb.kp, fb.ki, fb.force_gain
        self.tau_hp = fb.force_highpass
        self.use_load = fb.load_model > 0.5
        self.skp, self.skd = fb.servo_kp, fb.servo_kd
        self.use_servo = self.skp > 0.0 or self.skd > 0.0
        self.tau_w = fb.rate_lowpass
        self.cff = fb.compression_ff
        self.u_in = vl.meter_in_opening
        self.in_scale = (1.0 / (self.cdav * math.sqrt(2.0 / self.rho * vl.meter_in_dp))
                         if vl.meter_in_dp > 0.0 else 0.0)
        self.u_in_now = self.u_in
        self.u_min = min(vl.meter_out_min_opening, self.u_in)
        self.out_scale = 1.0 / (self.cdav * math.sqrt(2.0 / self.rho * max(vl.meter_out_dp, 1.0)))
        self.vband = vl.direction_band
        self.reset()

    def reset(self, y0: float = 0.0) -> None:
        """Start of a run; ``y0`` is the known initial poppet position (used
        only by predicting controllers)."""
        self.ie = 0.0
        self.f_lp = 0.0
        self.f_init = False
        self.direction = 1          # +1 extending (cap meter-in), -1 retracting
        self.v = 0.0
        self.th_prev = math.nan     # robot additions: finite-difference rate, torque reference
        self.w_est = 0.0
        self.f_ref_prev = math.nan

    # common outer loop: demanded piston velocity (m/s, + extends)
    def _velocity(self, s, d, dt: float) -> float:
        th = s.theta
        x_now, dxdth, _, _, _, _, _ = kinematics(self.g, th)
        e = d.theta - th
        self.ie += e * dt
        wc = d.omega + self.kp * e + self.ki * self.ie
        f = s.p_cap * self.ac - s.p_rod * self.ar
        if self.use_load:
            f -= (self.inertia * d.alpha + self.mgl * math.sin(th) + self.bj * d.omega) / dxdth
        f_ref = 0.0
        if self.use_servo:
            if self.th_prev == self.th_prev:   # not nan
                w = (th - self.th_prev) / dt
                self.w_est = w if self.tau_w <= 0.0 else \
                    self.w_est + (w - self.w_est) * dt / (self.tau_w + dt)
            self.th_prev = th
            f_ref = (self.skp * e + self.skd * (d.omega - self.w_est)) / dxdth
            f -= f_ref
        if self.tau_hp > 0.0:
            if not self.f_init:
                self.f_lp, self.f_init = f, True
            self.f_lp += (f - self.f_lp) * dt / (self.tau_hp + dt)
            f -= self.f_lp
        v = dxdth * wc - self.kf * f
        if self.cff > 0.0:
            # compression flow of the reference's change: dF/dt = (K A^2 / V) * dv
            if self.f_ref_prev == self.f_ref_prev:
                v += self.cff * (f_ref - self.f_ref_prev) / dt / self._kx(s, x_now)
            self.f_ref_prev = f_ref
        if v > self.vband:
            self.direction = 1
        elif v < -self.vband:
            self.direction = -1
        self.v = v
        return v

    def _kx(self, s, x: float) -> float:
        """Piston stiffness of the loaded chamber K A^2 / V (N/m), from the model."""
        if s.p_rod * self.ar > s.p_cap * self.ac:
            return self.kbulk * self.ar ** 2 / (self.v_rod0 + self.ar * (self.stroke - x))
        return self.kbulk * self.ac ** 2 / (self.v_cap0 + self.ac * x)

    def _valves(self, v: float) -> tuple[float, float]:
        """(valve_1a, valve_1b): meter-in opened with the flow, meter-out throttled."""
        if self.direction > 0:      # extending: cap meters in through 1b, rod out through 1a
            q_in, q_out = (self.ac * v, self.ar * v) if v > 0.0 else (0.0, 0.0)
        else:
            q_in, q_out = (-self.ar * v, -self.ac * v) if v < 0.0 else (0.0, 0.0)
        u_in = self.u_in + q_in * self.in_scale
        u_in = 1.0 if u_in > 1.0 else u_in
        self.u_in_now = u_in
        u_out = self.u_min + q_out * self.out_scale
        u_out = u_in if u_out > u_in else u_out
        return (u_out, u_in) if self.direction > 0 else (u_in, u_out)

    def _rpm(self, q_signed: float) -> float:
        """Pump speed for a flow (m^3/s), + = discharge at A (n > 0)."""
        n = q_signed / self.disp_rpm
        return self.nlim if n > self.nlim else (-self.nlim if n < -self.nlim else n)

    def _flow_command(self, v: float) -> float:
        # extending (v > 0): discharge at B into the cap, n < 0
        return self._rpm(-self.ac * v) if v > 0.0 else self._rpm(-self.ar * v)

    def step(self, s, d, dt: float) -> Command:
        v = self._velocity(s, d, dt)
        ua, ub = self._valves(v)
        return Command(self._flow_command(v), ua, ub)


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
      meter-in valve's Cd A at its fixed opening and ``p_in`` the measured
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

    def __init__(self, model: Model, params: ControllerParams | None = None):
        super().__init__(model, params)
        pm = self.params.pressure_mode
        self.pred = PoppetPredictor(model, pm.predictor_substep)
        self.cgain = pm.v0_over_k / pm.period
        self.lift_on, self.lift_off = pm.lift_on, pm.lift_off
        self.reset()

    def reset(self, y0: float = 0.0) -> None:
        super().reset(y0)
        if hasattr(self, "pred"):
            self.pred.reset(y0)
        self.mode = MODE_FLOW

    def _leak(self, s, p_d: float) -> float:
        return 0.0

    def step(self, s, d, dt: float) -> Command:
        y = self.pred.step(s.p_a, s.p_b, dt)
        v = self._velocity(s, d, dt)
        ua, ub = self._valves(v)
        if self.direction > 0:      # discharge at B, meter-in cap
            lift, p_in, p_act = self.lx - y, s.p_cap, s.p_b
        else:
            lift, p_in, p_act = y, s.p_rod, s.p_a
        if self.mode == MODE_FLOW:
            if lift > self.lift_on:
                self.mode = MODE_PRESSURE
        elif lift < self.lift_off:
            self.mode = MODE_FLOW
        if self.mode == MODE_FLOW:
            return Command(self._flow_command(v), ua, ub, MODE_FLOW, y)
        a_in = self.ac if self.direction > 0 else self.ar
        vv = v * self.direction
        q_in = a_in * vv if vv > 0.0 else 0.0
        r = q_in / (self.cdav * self.u_in_now)
        p_d = 0.5 * self.rho * r * r + p_in
        q = q_in + self.cgain * (p_d - p_act) + self._leak(s, p_d)
        if q < 0.0:
            q = 0.0
        n = self._rpm(-q if self.direction > 0 else q)
        return Command(n, ua, ub, MODE_PRESSURE, y, p_d)


class LeakFeedforwardControl(PoppetPressureControl):
    """Our improvement, "PFCV leak feed-forward" (LFF): the proposed
    controller, plus, in pressure mode, the predicted flow that the still
    open discharge port passes to tank at the demanded pressure P_d
    (orifice law with the predicted lift; ``leak_gain`` times it) is added to
    the pump flow.  Eq. 11 alone only replaces the leak after the pressure
    has fallen short; the feed-forward supplies it before."""

    name = "improved"
    label = "pressure control + PFCV leak feed-forward"

    def __init__(self, model: Model, params: ControllerParams | None = None):
        super().__init__(model, params)
        self.leak_gain = self.params.improved.leak_gain

    def _leak(self, s, p_d: float) -> float:
        qa, qb = self.pred.flows(p_d, p_d)
        return self.leak_gain * (qb if self.direction > 0 else qa)


CONTROLLERS = {c.name: c for c in (FlowControl, PoppetPressureControl, LeakFeedforwardControl)}


def make_controller(name: str, model: Model, params: ControllerParams | None = None):
    """Controller by name ("baseline", "proposed", "improved")."""
    try:
        return CONTROLLERS[name](model, params)
    except KeyError:
        raise ValueError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})") from None
