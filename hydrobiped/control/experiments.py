"""Closed-loop experiments on the reference bench (the paper's Section III).

A run: the plant :class:`~hydrobiped.hydraulics.circuit.Circuit` (its own model), a
:class:`~hydrobiped.hydraulics.sensors.SensorModel` (seeded) and a controller (its own
model, by default the same file) stepped at the control period (1 ms); every
sample is logged into a :class:`~hydrobiped.runlog.RunLog`.

Cases (``CASES``): ``sine-0.25`` and ``sine-0.5`` (20 deg amplitude sine,
0.25 / 0.5 Hz) and ``walking`` (:func:`walking_hip_pitch`).  Each run starts
at rest at the demand's initial angle (initial state of docs/model.md, Bench), runs one
settling period (one sine period / one gait cycle of two steps) and scores
the joint error over the next ``periods`` periods (3 sine periods, 2 gait
cycles = 4 steps for walking).

Studies: :func:`bench_all` (the table of the paper's Section III-C); the
V0/K sweep and the mismatch study run as study files
(:mod:`hydrobiped.study.builtin`, above this layer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hydrobiped.control.actuation import actuation_stats
from hydrobiped.hydraulics.openloop import static_state
from hydrobiped.hydraulics.circuit import Circuit, Z_N, Z_PA, Z_PB, Z_PC, Z_PR, Z_TH, Z_Y
from hydrobiped.control.controllers import ControllerParams, Demand, load_controller_params, make_controller
from hydrobiped.hydraulics.linkage import kinematics
from hydrobiped.params import Model
from hydrobiped.runlog import JointLog, RunLog, error_stats
from hydrobiped.hydraulics.sensors import SensorModel

__all__ = [
    "CASES", "PAPER", "Case", "walking_hip_pitch", "run_case", "case_errors",
    "bench_all", "CONTROLLER_NAMES", "mismatch_sample",
]

CONTROLLER_NAMES = ("baseline", "proposed", "improved")

# The paper's Section III-C maximum errors, degrees: (without, with proposed system)
PAPER = {"sine-0.25": (2.8, 0.8), "sine-0.5": (2.4, 0.9), "walking": (4.1, 1.6)}

# -- demand patterns ------------------------------------------------------------

STEP_TIME = 0.96            # s per step (0.06 s double + 0.90 s single support)
GAIT_CYCLE = 2 * STEP_TIME  # 1.92 s
# Hip pitch (flexion positive), deg, Fourier series in the gait phase s = t / 1.92 s
# (s = 0 at heel strike of this leg).  Least-squares 3-harmonic fit of a periodic
# spline through human/WABIAN-2R-like key points: +20 deg at heel strike, steady
# extension through stance to -12 deg at s ~ 0.55 (toe-off), fast flexion in swing
# to +22 deg at s ~ 0.9, slight extension before the next heel strike.
_WALK_C0 = 7.0
_WALK_A = (16.0, -2.3, -0.8)    # cos(2 pi k s)
_WALK_B = (0.0, -3.2, 0.7)      # sin(2 pi k s)


def walking_hip_pitch(t: float) -> tuple[float, float, float]:
    """(theta rad, omega rad/s, alpha rad/s^2) of the walking hip-pitch
    pattern: period 1.92 s (2 steps of 0.96 s), range about +22/-12 deg,
    smooth (a 3-harmonic Fourier series)."""
    w = 2.0 * math.pi / GAIT_CYCLE
    th, om, al = _WALK_C0, 0.0, 0.0
    for k in range(3):
        kw = (k + 1) * w
        c, s = math.cos(kw * t), math.sin(kw * t)
        a, b = _WALK_A[k], _WALK_B[k]
        th += a * c + b * s
        om += kw * (-a * s + b * c)
        al += -kw * kw * (a * c + b * s)
    d = math.pi / 180.0
    return th * d, om * d, al * d


def _sine(freq: float, amp_deg: float = 20.0):
    a = math.radians(amp_deg)
    w = 2.0 * math.pi * freq

    def f(t: float):
        return a * math.sin(w * t), a * w * math.cos(w * t), -a * w * w * math.sin(w * t)
    return f


@dataclass(frozen=True)
class Case:
    name: str
    demand: object          # t -> (theta, omega, alpha)
    period: float           # s: settling time = one period
    periods: int            # scored periods
    description: str

    @property
    def duration(self) -> float:
        return self.period * (1 + self.periods)

    @property
    def window(self) -> tuple[float, float]:
        return (self.period, self.duration)


CASES = {
    "sine-0.25": Case("sine-0.25", _sine(0.25), 4.0, 3, "20 deg sine, 0.25 Hz"),
    "sine-0.5": Case("sine-0.5", _sine(0.5), 2.0, 3, "20 deg sine, 0.5 Hz"),
    "walking": Case("walking", walking_hip_pitch, GAIT_CYCLE, 2,
                    "WABIAN-like hip pitch, 0.96 s/step (4 steps scored)"),
}

# -- one run --------------------------------------------------------------------


def _initial_poppet(model: Model, theta0: float) -> float:
    """Initial poppet position (docs/model.md, Bench) the controller is told (known start)."""
    return model.pfcv.stroke if theta0 < 0.0 else 0.0


def run_case(case: str | Case, controller: str = "proposed", model: Model | None = None,
             ctrl_model: Model | None = None, params: ControllerParams | None = None,
             seed: int = 0, dt: float | None = None, sensor_model: Model | None = None,
             interruptible: bool = False) -> RunLog:
    """Run one closed-loop bench case; returns the :class:`RunLog`.

    ``model``: the plant; ``ctrl_model``: the controller's own model
    (default: the plant's); ``sensor_model``: whose ``[sensors]`` section
    is used (default: the plant's model); ``seed``: sensor noise.
    ``interruptible``: a KeyboardInterrupt (Ctrl-C) ends the run early and
    returns what ran, with ``meta["interrupted"] = True``.
    """
    from hydrobiped.params import load_model
    c = CASES[case] if isinstance(case, str) else case
    model = model or load_model()
    ctrl_model = ctrl_model or model
    params = params or load_controller_params()
    dt = dt or model.integration.control_period
    n = int(round(c.duration / dt)) + 1
    plant = Circuit(model)
    th0, _, _ = c.demand(0.0)
    z0 = static_state(model, th0)
    plant.z[:] = z0
    sens = SensorModel(sensor_model or model, seed)
    ctrl = make_controller(controller, ctrl_model, params)
    ctrl.reset(_initial_poppet(ctrl_model, th0))
    log = JointLog.empty(n)
    t = np.arange(n) * dt
    cols = np.empty((n, 15))
    z = plant.z
    g, P = plant.g, plant.P
    demand_f = c.demand
    dem = Demand(0.0)
    n_done = n
    try:
        _loop(n, dt, demand_f, dem, sens, ctrl, plant, z, g, P, cols)
    except KeyboardInterrupt:
        if not interruptible:
            raise
        n_done = int(np.count_nonzero(~np.isnan(cols[:, 14])))
    if n_done < n:
        n, t, cols = n_done, t[:n_done], cols[:n_done]
        log = JointLog.empty(n)
    names = ("p_a", "p_b", "p_cap", "p_rod", "poppet_y", "poppet_y_pred", "mode",
             "pump_speed_cmd", "pump_speed", "valve_1a", "valve_1b", "x", "force",
             "theta_demand", "theta")
    for j, nm in enumerate(names):
        setattr(log, nm, cols[:, j].copy())
    log.mode = cols[:, 6].astype(np.int8)
    run = RunLog(kind="bench", t=t, joints={"hip": log}, window=c.window,
                 meta={"case": c.name, "controller": controller, "seed": seed,
                       "description": c.description, "controller_label": ctrl.label,
                       "model": model.source, "controller_model": ctrl_model.source,
                       "interrupted": n_done < int(round(c.duration / dt)) + 1})
    mx, rms = error_stats(t, log.error, c.window)
    run.summary = {"max_err_deg": mx, "rms_err_deg": rms,
                   "pressure_mode_fraction": float(np.mean(log.mode == 1)),
                   "actuation": actuation_stats(t, log, c.window, model.pfcv.stroke,
                                                ctrl_model.pump.speed_limit)}
    return run


def _loop(n, dt, demand_f, dem, sens, ctrl, plant, z, g, P, cols):
    """The control loop; row k of ``cols`` is complete once its column 14 is set."""
    from hydrobiped.hydraulics.circuit import cylinder_force
    cols[:, 14] = np.nan
    for k in range(n):
        tk = k * dt
        th_d, om_d, al_d = demand_f(tk)
        dem.theta, dem.omega, dem.alpha = th_d, om_d, al_d
        s = sens.read(tk, z)
        cmd = ctrl.step(s, dem, dt)
        x, dxdth, *_ = kinematics(g, z[Z_TH])
        row = cols[k]
        row[0] = z[Z_PA]
        row[1] = z[Z_PB]
        row[2] = z[Z_PC]
        row[3] = z[Z_PR]
        row[4] = z[Z_Y]
        row[5] = cmd.y_pred
        row[6] = cmd.mode
        row[7] = cmd.n_cmd
        row[8] = z[Z_N]
        row[9] = cmd.valve_1a
        row[10] = cmd.valve_1b
        row[11] = x
        row[12] = cylinder_force(P, x, dxdth * z[8], z[Z_PC], z[Z_PR])
        row[13] = th_d
        row[14] = z[Z_TH]
        plant.step(cmd.n_cmd, cmd.valve_1a, cmd.valve_1b, dt)


def case_result(runs: dict) -> dict:
    """{controller_max_err_deg, controller_rms_err_deg, actuation: {controller:
    {...}}} of one case's runs ({controller: RunLog})."""
    out = {}
    for name, r in runs.items():
        out[f"{name}_max_err_deg"] = r.summary["max_err_deg"]
        out[f"{name}_rms_err_deg"] = r.summary["rms_err_deg"]
    out["actuation"] = {name: r.summary["actuation"] for name, r in runs.items()}
    return out


def case_errors(case: str, controllers=CONTROLLER_NAMES, **kw) -> dict:
    """:func:`case_result` of one case run with every controller."""
    return case_result({name: run_case(case, name, **kw) for name in controllers})


def ideal_pfcv(model: Model) -> Model:
    """The model with a near-ideal PFCV: a light (10 g), nearly undamped
    (1 N s/m), frictionless poppet.  It switches within a few ms at any
    flow, so a run on it shows the error that is not the poppet's."""
    return model.replace(**{"pfcv.mass": 0.01, "pfcv.viscous": 1.0, "pfcv.friction": 0.0})


def bench_all(cases=tuple(PAPER), model: Model | None = None, ctrl_model: Model | None = None,
              keep_runs: dict | None = None, **kw) -> dict:
    """``{"cases": {CASE: {...}}, "ideal_pfcv": {CASE: {...}}}``: every
    controller on every case with the paper's figures, and the baseline on
    an ideal PFCV (plant and predictor), so the PFCV's share of the baseline
    error is visible.  ``keep_runs``: a dict that receives the RunLogs."""
    from hydrobiped.params import load_model
    model = model or load_model()
    ctrl_model = ctrl_model or model
    res, ideal = {}, {}
    for c in cases:
        runs = {k: run_case(c, k, model=model, ctrl_model=ctrl_model, **kw)
                for k in CONTROLLER_NAMES}
        e = case_result(runs)
        e["paper_baseline_max_err_deg"], e["paper_proposed_max_err_deg"] = PAPER[c]
        res[c] = e
        r = run_case(c, "baseline", model=ideal_pfcv(model), ctrl_model=ideal_pfcv(ctrl_model),
                     **kw)
        ideal[c] = {"baseline_max_err_deg": r.summary["max_err_deg"],
                    "baseline_rms_err_deg": r.summary["rms_err_deg"]}
        if keep_runs is not None:
            keep_runs[c] = runs
    return {"cases": res, "ideal_pfcv": ideal}


# -- outer-loop damping ------------------------------------------------------------

# (from, step), deg: steps towards the side whose discharge port is already
# seated (at +10 deg the rod side holds the load and port A, which a retraction
# discharges through, is closed; mirrored at -10 deg), so that the first peak
# is the outer loop's and not a PFCV transit's
STEP_POINTS = ((10.0, 2.0), (-10.0, -2.0))


def step_case(theta0_deg: float, step_deg: float, hold: float = 1.0, after: float = 2.0) -> Case:
    """A demand that holds ``theta0`` for ``hold`` s, then steps by ``step``."""
    a0, a1 = math.radians(theta0_deg), math.radians(theta0_deg + step_deg)
    return Case(f"step {theta0_deg:+g}{step_deg:+g} deg",
                lambda t: ((a0 if t < hold else a1), 0.0, 0.0), hold, int(after / hold),
                f"step of {step_deg:+g} deg from {theta0_deg:+g} deg")


def overshoot_damping(overshoot: float) -> float:
    """Damping ratio of the second-order system with this fractional overshoot
    (1 for none)."""
    if overshoot <= 1e-6:
        return 1.0
    ln = math.log(overshoot)
    return -ln / math.sqrt(math.pi ** 2 + ln * ln)


def step_damping(controller: str = "baseline", points=STEP_POINTS, **kw) -> dict:
    """Overshoot and its damping ratio of the closed loop's step responses
    (``points``: (from, step) in deg); ``zeta`` is the least over the steps."""
    steps = []
    for th0, dth in points:
        c = step_case(th0, dth)
        r = run_case(c, controller, **kw)
        th = np.degrees(r.joints["hip"].theta[r.t >= c.period])
        over = float(np.max((th - th0 - dth) / dth))
        steps.append({"from_deg": th0, "step_deg": dth, "overshoot": max(over, 0.0),
                      "zeta": overshoot_damping(over)})
    return {"zeta": min(s["zeta"] for s in steps), "steps": steps}


# -- studies --------------------------------------------------------------------

V0K_RANGE = (56.8, 160.9)   # mm^3/MPa, the paper's a-priori range


def mismatch_sample(model: Model, rng: np.random.Generator, spread: float = 0.3,
                    pressure_noise: float = 0.02e6) -> tuple[Model, Model]:
    """(plant, sensor model) of one robustness sample: the plant's poppet mass,
    poppet friction and bulk modulus each scaled by an independent factor
    uniform in [1 - spread, 1 + spread]; the sensors get white pressure noise
    (default 0.02 MPa).  The controller keeps the nominal model."""
    fm, ff, fk = rng.uniform(1.0 - spread, 1.0 + spread, 3)
    plant = model.replace(**{"pfcv.mass": model.pfcv.mass * fm,
                             "pfcv.friction": model.pfcv.friction * ff,
                             "oil.bulk_modulus": model.oil.bulk_modulus * fk})
    sensor = model.replace(**{"sensors.pressure_noise": pressure_noise})
    return plant, sensor

