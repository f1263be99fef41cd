"""The bench controllers' tuning rule (docs/control.md section 5), one rule for all:
least sum of a controller's own max errors over the three bench cases among the
parameter sets that

* have a step-response damping ratio >= 0.35 on the nominal bench and with a
  10 ms motor lag (experiments.step_damping),
* hold the actuation limits: <= 1 completed PFCV switch and <= 2 pump
  reversals per demand reversal on every case,
* keep every case within 25 % of its nominal error with a 10 ms motor lag.

    .venv/bin/python scripts/tune_control.py check            # the shipped gains
    .venv/bin/python scripts/tune_control.py search proposed '{"feedback.kp": 15, ...}'

``check`` prints, per controller, the errors, the damping ratios, the errors
with the lag and the actuation figures of models/controller.toml, and whether
the set meets the rule.  ``search`` runs a compass search in log space (steps
x1.15 kp, x1.3 kf, x1.6 ki, x1.3 meter-out drop, x1.25 V0/K, x1.5 switching
pressure, x1.5 force high-pass time constant in s, then halved) from the given start (file units, keys as in
ControllerParams.replace without unit suffix) and prints every candidate as a
JSON line; the candidates are evaluated on top of that controller's shipped
gains.
"""

from __future__ import annotations

import json
import sys

from hydrobiped.control.controllers import load_controller_params
from hydrobiped.control.experiments import CASES, CONTROLLER_NAMES, run_case, step_damping
from hydrobiped.params import load_model

MIN_ZETA, LAG, LAG_GROWTH = 0.35, 0.01, 1.25
# file unit -> SI
SCALE = {"feedback.kp": 1.0, "feedback.ki": 1.0, "feedback.force_gain": 1e-6,
         "valves.meter_out_dp": 1e6, "pressure_mode.v0_over_k": 1e-15,
         "pressure_mode.switch_dp": 1e6, "feedback.force_highpass": 1.0,
         "improved.seat_reaction": 1.0, "improved.leak_gain": 1.0}
STEPS = {"feedback.kp": 1.15, "feedback.force_gain": 1.3, "feedback.ki": 1.6,
         "valves.meter_out_dp": 1.3, "pressure_mode.v0_over_k": 1.25,
         "pressure_mode.switch_dp": 1.5, "feedback.force_highpass": 1.5,
         "improved.seat_reaction": 1.5, "improved.leak_gain": 1.3}


def evaluate(ctrl: str, values: dict | None = None) -> dict:
    """The rule's figures of controller ``ctrl`` with ``values`` (file units)
    on top of its shipped gains."""
    p = load_controller_params().for_controller(ctrl)
    p = p.replace(**{k: v * SCALE[k] for k, v in (values or {}).items()})
    m = load_model()
    lag = m.replace(**{"effects.motor_lag": LAG})
    out = {"errs": {}, "lag_errs": {}, "actuation": {}}
    for c in CASES:
        r = run_case(c, ctrl, params=p)
        out["errs"][c] = round(r.summary["max_err_deg"], 3)
        a = r.summary["actuation"]
        out["actuation"][c] = {"pump_rev": round(a["pump_reversals_per_demand_reversal"], 2),
                               "pfcv_sw": round(a["pfcv_switches_per_demand_reversal"], 2),
                               "pm_frac": round(a["pressure_mode_fraction"], 2)}
        out["lag_errs"][c] = round(run_case(c, ctrl, model=lag, ctrl_model=m,
                                            params=p).summary["max_err_deg"], 3)
    out["sum"] = round(sum(out["errs"].values()), 3)
    out["zeta"] = round(step_damping(ctrl, params=p)["zeta"], 3)
    out["zeta_lag"] = round(step_damping(ctrl, model=lag, ctrl_model=m, params=p)["zeta"], 3)
    growth = max(out["lag_errs"][c] / out["errs"][c] for c in CASES)
    out["lag_growth"] = round(growth, 3)
    out["ok"] = bool(min(out["zeta"], out["zeta_lag"]) >= MIN_ZETA and growth <= LAG_GROWTH
                     and all(a["pfcv_sw"] <= 1.0 and a["pump_rev"] <= 2.0
                             for a in out["actuation"].values()))
    return out


def _score(o: dict) -> float:
    """The criterion; an infeasible set scores 1000 plus its distance from the rule."""
    if o["ok"]:
        return o["sum"]
    sw = max(a["pfcv_sw"] for a in o["actuation"].values())
    return (1000.0 + 100.0 * max(0.0, MIN_ZETA - min(o["zeta"], o["zeta_lag"]))
            + 10.0 * max(0.0, sw - 1.0) + 10.0 * max(0.0, o["lag_growth"] - LAG_GROWTH))


def search(ctrl: str, start: dict, rounds: int = 1) -> dict:
    """Compass search in log space from ``start``; returns the best set."""
    seen: dict = {}

    def score(kv):
        key = json.dumps(kv, sort_keys=True)
        if key not in seen:
            o = evaluate(ctrl, kv)
            print(json.dumps({"values": kv, **o}), flush=True)
            seen[key] = _score(o)
        return seen[key]

    best, fb, scale = dict(start), score(start), 1.0
    for _ in range(rounds):
        moved = True
        while moved:
            moved = False
            for k in best:
                for sgn in (1, -1):
                    cand = dict(best)
                    cand[k] = round(best[k] * STEPS[k] ** (sgn * scale), 4)
                    s = score(cand)
                    if s < fb - 1e-3:
                        best, fb, moved = cand, s, True
        scale *= 0.5
    print("best", json.dumps(best), fb, flush=True)
    return best


def main() -> None:
    if len(sys.argv) >= 2 and sys.argv[1] == "check":
        for name in CONTROLLER_NAMES:
            print(name, json.dumps(evaluate(name)), flush=True)
    elif len(sys.argv) == 4 and sys.argv[1] == "search":
        search(sys.argv[2], json.loads(sys.argv[3]))
    else:
        print(__doc__.strip().splitlines()[0] + "\nusage: tune_control.py check | "
              "search CONTROLLER JSON", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
