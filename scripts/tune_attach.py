"""The plug-in's default gains (models/controller_attach.toml), tuned for the
example arm (models/hydraulic_arm.xml, scripts/example_attach.py) by one rule,
the bench's (docs/control.md section 5) on the arm:

    least max elbow error on the example's demand (elbow 0.3 sin(pi t) rad, shoulder
    servo 0.4 sin(pi t / 2) rad, 6 s, scored from 1 s), proposed controller, among
    the sets that

* have a step-response damping ratio >= 0.35, nominal and with a 10 ms motor lag
  (least of two 2 deg steps, from +10 and -10 deg, shoulder held at 0: the steps
  whose pump-delivery port is already seated, as experiments.STEP_POINTS on the
  bench; gravity loads the arm's rod side at every elbow angle, so both go up);
* hold the actuation limits on the example's demand: <= 2 pump reversals and
  <= 1 completed PFCV switch per demand reversal, <= 1 % of the time at the
  pump's speed limit (the drive's slew limit is the file's 50,000 rpm/s);
* stay within 25 % of the nominal max error with a 10 ms motor lag in the plant
  (the catalog's motor_lag effect; the controller keeps the nominal model);
* hold a constant demand without a limit cycle: error peak-to-peak <= 0.5 deg
  over 4-8 s holding 0.2 rad from rest at 0, on the arm (shoulder at 0) and on
  a heavy link (10 kg at 0.3 m, ``LOADS``).  Added to the bench's rule: the
  first search's best (direction band 0.5 mm/s) cycled on the arm at 1.25 Hz,
  6.95 deg peak-to-peak, the cap chamber at the cavitation floor; the second's
  (arm hold only) took the force damping down to 3.5 mm/s per kN and the
  heavy link then cycled at 2.75 Hz, 47.6 deg peak-to-peak.  The other loads
  (light link, a joint with no gravity load) stay independent checks.

    .venv/bin/python scripts/tune_attach.py search     # the grids below, one line each
    .venv/bin/python scripts/tune_attach.py search baseline   # its own tables ([own.baseline.*])
    .venv/bin/python scripts/tune_attach.py check      # the shipped file (and the others)
    .venv/bin/python scripts/tune_attach.py loads      # the defaults on other loads

The search selects among the sets that meet the rule 4 % inside each continuous
limit (``ok_with_margin``: lag growth <= 1.20, damping >= 0.365, holds <= 0.48
deg, speed limit <= 0.96 %; the counts exactly), so that the shipped set meets
the targets with margin, not at the edge (the first search's best sat at a lag
growth of 1.250).

``search``: stage 1, a grid over the outer loop and the valve law (kp x ki x kf x
meter-out drop x direction band) at the robot's pressure mode; stage 2, a grid over the pressure mode (V0/K within
the paper's a-priori range x switch_dp) at stage 1's best; stage 3, a compass
search in log space from the best so far (steps as scripts/tune_control.py's,
then halved), V0/K kept in the paper's range.  Candidates are applied on top of
models/controller_attach.toml (file units; the keys of ControllerParams.replace
without unit suffix).  About 2 s per candidate (idle machine).
"""

from __future__ import annotations

import itertools
import json
import math
import sys

import mujoco
import numpy as np

import hydrobiped
from hydrobiped.control.controllers import load_controller_params
from hydrobiped.control.experiments import overshoot_damping
from hydrobiped.joints.spec import AttachError
from hydrobiped.params import load_model, models_dir

MIN_ZETA, LAG, LAG_GROWTH = 0.35, 0.01, 1.25
MAX_PUMP_REV, MAX_PFCV_SW, MAX_AT_LIMIT = 2.0, 1.0, 0.01
MAX_HOLD_PTP = 0.5            # deg: error peak-to-peak at a constant demand (no limit cycle)
MARGIN = 0.96                 # the search keeps 4 % inside each continuous limit (below)
SECONDS, SCORE_FROM = 6.0, 1.0
STEPS = ((10.0, 2.0), (-10.0, 2.0))          # (from, step) deg
SCALE = {"feedback.kp": 1.0, "feedback.ki": 1.0, "feedback.force_gain": 1e-6,
         "valves.meter_out_dp": 1e6, "valves.direction_band": 1e-3, "pressure_mode.v0_over_k": 1e-15,
         "pressure_mode.switch_dp": 1e6}
ARM = models_dir() / "hydraulic_arm.xml"


def params(values: dict | None = None, gains: str = "controller_attach"):
    p = load_controller_params(models_dir() / f"{gains}.toml")
    return p.replace(**{k: v * SCALE[_unowned(k)] for k, v in (values or {}).items()})


def _unowned(key: str) -> str:
    """"baseline.feedback.kp" (a controller's own key) -> "feedback.kp"."""
    return key.split(".", 1)[1] if key.count(".") == 2 else key


def _joint(p, controller: str, lag: float):
    nominal = load_model(models_dir() / "robot_hip.toml")
    plant = nominal.replace(**{"effects.motor_lag": lag}) if lag else nominal
    return hydrobiped.HydraulicJoint(circuit=plant, controller_model=nominal,
                                     controller=controller, gains=p)


def _steps(m, d, seconds: float, before=None) -> bool:
    """mj_step to ``seconds``; False if the joint left its linkage's working range
    (the attachment's AttachError: a candidate that went unstable)."""
    try:
        while d.time < seconds:
            if before is not None:
                before(d)
            mujoco.mj_step(m, d)
    except AttachError:
        return False
    return True


def example_run(p, controller: str = "proposed", lag: float = 0.0, seconds: float = SECONDS):
    """The example's demand on the arm: (max error deg, actuation figures, log)."""
    m = mujoco.MjModel.from_xml_path(str(ARM))
    d = mujoco.MjData(m)
    shoulder = m.actuator("shoulder_servo").id
    with hydrobiped.attach(m, {"elbow": _joint(p, controller, lag)}) as hyd:
        hyd.demand["elbow"] = lambda t: 0.3 * math.sin(math.pi * t)
        ok = _steps(m, d, seconds,
                    lambda d: d.ctrl.__setitem__(shoulder, 0.4 * math.sin(0.5 * math.pi * d.time)))
    L = hyd.log("elbow")
    err = np.abs(L["theta_d"] - L["theta"])[L["t"] >= SCORE_FROM]
    err = math.degrees(float(err.max())) if ok else math.inf
    return err, hyd.actuation("elbow", (SCORE_FROM, seconds)), L


def step_zeta(p, controller: str = "proposed", lag: float = 0.0, hold: float = 1.5,
              after: float = 2.0) -> float:
    """Least damping ratio (from the overshoot) of the arm's 2 deg steps ``STEPS``."""
    zetas = []
    for th0, dth in STEPS:
        m = mujoco.MjModel.from_xml_path(str(ARM))
        d = mujoco.MjData(m)
        a0, a1 = math.radians(th0), math.radians(th0 + dth)
        d.qpos[m.joint("elbow").qposadr[0]] = a0
        with hydrobiped.attach(m, {"elbow": _joint(p, controller, lag)}) as hyd:
            hyd.demand["elbow"] = lambda t: ((a0 if t < hold else a1), 0.0, 0.0)
            if not _steps(m, d, hold + after):
                return 0.0
        L = hyd.log("elbow")
        rise = (np.degrees(L["theta"][L["t"] >= hold]) - th0) / dth
        over = max(float(np.max(rise)) - 1.0, 0.0)
        # a response that never gets half-way (a joint sagging away) has no damping ratio
        zetas.append(overshoot_damping(over) if np.max(rise) >= 0.5 else 0.0)
    return min(zetas)


def evaluate(p, controller: str = "proposed") -> dict:
    """The rule's figures of one parameter set."""
    err, act, _ = example_run(p, controller)
    hold = hold_figures(ARM_J, p, controller=controller)
    hold_heavy = hold_figures(LOADS[HEAVY], p, controller=controller)
    err_lag, _, _ = example_run(p, controller, lag=LAG)
    o = {"err": round(err, 3), "err_lag": round(err_lag, 3),
         "growth": round(err_lag / err, 3),
         "zeta": round(step_zeta(p, controller), 3),
         "zeta_lag": round(step_zeta(p, controller, lag=LAG), 3),
         "pump_rev": round(act["pump_reversals_per_demand_reversal"], 2),
         "pfcv_sw": round(act["pfcv_switches_per_demand_reversal"], 2),
         "at_limit": round(act["speed_limit_fraction"], 4),
         "pm_frac": round(act["pressure_mode_fraction"], 3),
         "max_slew": round(act["max_cmd_slew_rpm_per_s"]),
         "hold_ptp": hold["err_ptp_deg"], "hold_ptp_heavy": hold_heavy["err_ptp_deg"]}
    o["ok"] = meets(o)
    o["ok_with_margin"] = meets(o, MARGIN)
    return o


def meets(o: dict, margin: float = 1.0) -> bool:
    """The rule's limits; ``margin`` < 1 keeps that far inside each continuous one."""
    return bool(min(o["zeta"], o["zeta_lag"]) >= MIN_ZETA / margin
                and o["err_lag"] <= LAG_GROWTH * margin * o["err"]
                and o["pump_rev"] <= MAX_PUMP_REV and o["pfcv_sw"] <= MAX_PFCV_SW
                and o["at_limit"] <= MAX_AT_LIMIT * margin
                and max(o["hold_ptp"], o["hold_ptp_heavy"]) <= MAX_HOLD_PTP * margin)


def _best(rows):
    ok = [r for r in rows if r[1]["ok_with_margin"]]
    return min(ok, key=lambda r: r[1]["err"]) if ok else None


def _grid(stage: str, base: dict, grid: dict, controller: str = "proposed") -> list:
    rows = []
    for combo in itertools.product(*grid.values()):
        values = {**base, **dict(zip(grid, combo))}
        o = evaluate(params(values), controller)
        rows.append((values, o))
        print(json.dumps({"stage": stage, **values, **o}), flush=True)
    return rows


STAGE1 = {"feedback.kp": (10.0, 15.0, 22.0), "feedback.ki": (5.0, 15.0),
          "feedback.force_gain": (25.0, 50.0, 100.0), "valves.meter_out_dp": (0.5, 1.0),
          "valves.direction_band": (0.5, 2.0, 5.0)}
ROBOT_PRESSURE_MODE = {"pressure_mode.v0_over_k": 104.1, "pressure_mode.switch_dp": 0.1}
V0K_RANGE = (56.8, 160.9)     # mm^3/MPa: the paper's a-priori range (experiments.V0K_RANGE)
STAGE2 = {"pressure_mode.v0_over_k": (56.8, 104.1, 160.9),
          "pressure_mode.switch_dp": (0.05, 0.1, 0.2, 0.3, 0.5)}
# stage 3: compass steps (factors), halved (in log) when no neighbour improves
COMPASS = {"feedback.kp": 1.15, "feedback.ki": 1.6, "feedback.force_gain": 1.3,
           "valves.meter_out_dp": 1.3, "valves.direction_band": 1.5,
           "pressure_mode.v0_over_k": 1.25,
           "pressure_mode.switch_dp": 1.5}


def _compass(start: dict, score0: float, controller: str = "proposed", prefix: str = "",
             halvings: int = 1) -> list:
    rows, best, score = [], dict(start), score0
    seen = {json.dumps(start, sort_keys=True)}
    steps = {prefix + k: f for k, f in COMPASS.items() if prefix + k in start}
    for _ in range(halvings + 1):
        improved = True
        while improved:
            improved = False
            for key, f in steps.items():
                for g in (f, 1.0 / f):
                    v = dict(best)
                    v[key] = round(best[key] * g, 4)
                    if _unowned(key) == "pressure_mode.v0_over_k":
                        v[key] = min(max(v[key], V0K_RANGE[0]), V0K_RANGE[1])
                    if v == best or json.dumps(v, sort_keys=True) in seen:
                        continue
                    seen.add(json.dumps(v, sort_keys=True))
                    o = evaluate(params(v), controller)
                    rows.append((v, o))
                    print(json.dumps({"stage": "compass", **v, **o}), flush=True)
                    if o["ok_with_margin"] and o["err"] < score:
                        best, score, improved = v, o["err"], True
        steps = {k: f ** 0.5 for k, f in steps.items()}
    return rows


def search(controller: str = "proposed") -> None:
    if controller == "baseline":
        return search_own("baseline")
    rows = _grid("outer loop", ROBOT_PRESSURE_MODE, STAGE1)
    best = _best(rows)
    if best is None:
        print(json.dumps({"result": "no set of stage 1 meets the rule"}))
        return
    rows += _grid("pressure mode", best[0], STAGE2)
    best = _best(rows)
    rows += _compass(best[0], best[1]["err"])
    best = _best(rows)
    print(json.dumps({"result": "best", **best[0], **best[1]}))


def search_own(controller: str) -> None:
    """A controller's own outer loop and valve law ([own.CONTROLLER.feedback],
    [own.CONTROLLER.valves]): stage 1's grid and the compass, on its own error."""
    prefix = f"{controller}."
    rows = _grid("outer loop", {}, {prefix + k: v for k, v in STAGE1.items()}, controller)
    best = _best(rows)
    if best is None:
        print(json.dumps({"result": "no set of stage 1 meets the rule"}))
        return
    rows += _compass(best[0], best[1]["err"], controller, prefix)
    best = _best(rows)
    print(json.dumps({"result": "best", **best[0], **best[1]}))


def check() -> None:
    for gains in ("controller_attach", "controller_robot"):
        for ctrl in ("baseline", "proposed", "improved"):
            print(json.dumps({"gains": gains, "controller": ctrl,
                              **evaluate(params(gains=gains), ctrl)}), flush=True)


# other loads for the defaults (issue 11's second load): one link on a hinge,
# MJCF body frame with the link along +x; axis -y: positive raises it
def link_xml(mass: float, com: float, axis: str = "0 -1 0") -> str:
    return f"""<mujoco><option timestep="0.001" integrator="implicitfast"/>
  <worldbody><body name="link"><joint name="j" type="hinge" axis="{axis}" damping="0.5"
      armature="0.01"/>
    <geom type="capsule" fromto="0 0 0 {2 * com} 0 0" size="0.02" contype="0" conaffinity="0"/>
    <inertial pos="{com} 0 0" mass="{mass}" diaginertia="0.001 0.001 0.001"/></body></worldbody>
  <actuator><motor joint="j" gear="1"/></actuator></mujoco>"""


HEAVY = "heavy: 10 kg at 0.3 m"
LOADS = {HEAVY: link_xml(10.0, 0.3),
         "light: 1 kg at 0.1 m": link_xml(1.0, 0.1),
         "no gravity load: vertical axis, 3 kg at 0.22 m": link_xml(3.0, 0.22, "0 0 1")}
ARM_J = ARM.read_text().replace('name="elbow"', 'name="j"', 1).replace('joint="elbow"', 'joint="j"')
FLOOR = -0.089e6      # Pa: a chamber at the cavitation floor (-0.09 MPa)


def hold_figures(xml: str, p=None, hold: float = 0.2, seconds: float = 8.0,
                 window: tuple = (4.0, 8.0), controller: str = "proposed") -> dict:
    """A constant demand ``hold`` rad from rest at 0: the error's peak-to-peak
    and main frequency, pump reversals per second, time at the cavitation floor."""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    with hydrobiped.attach(m, {"j": _joint(p or params(), controller, 0.0)}) as hyd:
        hyd.demand["j"] = hold
        if not _steps(m, d, seconds):
            return {"err_mean_deg": math.inf, "err_ptp_deg": math.inf, "err_peak_hz": math.nan,
                    "pump_reversals_per_s": math.inf, "at_cavitation_floor": math.nan,
                    "n_cmd_ptp_rpm": math.inf, "left_working_range": True}
    L = hyd.log("j")
    sel = (L["t"] >= window[0]) & (L["t"] <= window[1])
    e = np.degrees(L["theta_d"] - L["theta"])[sel]
    spec = np.abs(np.fft.rfft(e - e.mean()))
    freq = np.fft.rfftfreq(e.size, m.opt.timestep)
    n = L["n_cmd"][sel]
    s = np.sign(n[np.abs(n) > 10.0])
    floor = (L["p_cap"][sel] <= FLOOR) | (L["p_rod"][sel] <= FLOOR)
    return {"err_mean_deg": round(float(e.mean()), 4), "err_ptp_deg": round(float(np.ptp(e)), 4),
            "err_peak_hz": round(float(freq[1 + np.argmax(spec[1:])]), 2),
            "pump_reversals_per_s": round(np.count_nonzero(s[1:] != s[:-1])
                                          / (window[1] - window[0]), 2),
            "at_cavitation_floor": round(float(np.mean(floor)), 3),
            "n_cmd_ptp_rpm": round(float(np.ptp(n)), 1)}


def sine_figures(xml: str, p=None, seconds: float = SECONDS, controller: str = "proposed"):
    """The example's elbow demand, 0.3 sin(pi t) rad, on joint 'j' of ``xml``:
    max error (deg, from 1 s) and the actuation figures."""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    with hydrobiped.attach(m, {"j": _joint(p or params(), controller, 0.0)}) as hyd:
        hyd.demand["j"] = lambda t: 0.3 * math.sin(math.pi * t)
        ok = _steps(m, d, seconds)
    L = hyd.log("j")
    err = np.abs(L["theta_d"] - L["theta"])[L["t"] >= SCORE_FROM]
    err = math.degrees(float(err.max())) if ok else math.inf
    return err, hyd.actuation("j", (SCORE_FROM, seconds))


def loads() -> None:
    """The shipped defaults on the example's demand and at a constant demand, per load."""
    p = params()
    for name, xml in LOADS.items():
        err, act = sine_figures(xml, p)
        print(json.dumps({"load": name, "sine_max_err_deg": round(err, 3),
                          "pump_rev": round(act["pump_reversals_per_demand_reversal"], 2),
                          "pfcv_sw": round(act["pfcv_switches_per_demand_reversal"], 2),
                          "at_limit": round(act["speed_limit_fraction"], 4),
                          **hold_figures(xml, p)}), flush=True)
    print(json.dumps({"load": "the example arm (hold 0.2 rad)", **hold_figures(ARM_J, p)}),
          flush=True)


def main() -> None:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", nargs="?", default="check", choices=("search", "check", "loads"),
                    help="search: the tuning grids; check: the shipped file (default); "
                         "loads: the defaults on other loads")
    ap.add_argument("which", nargs="?", choices=("baseline",),
                    help="with search: tune the baseline's own tables")
    a = ap.parse_args()
    if a.which and a.command != "search":
        ap.error(f"'{a.which}' goes with 'search' only")
    {"search": search, "check": check, "loads": loads}[a.command](*([a.which] if a.which else []))


if __name__ == "__main__":
    main()
