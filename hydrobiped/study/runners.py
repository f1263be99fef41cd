"""Run one sample: a bench case, a walk or a diagnosis, with the sample's
parameters applied to the nominal files; returns the metrics."""

from __future__ import annotations

import dataclasses
import math

from hydrobiped.study.keys import apply
from hydrobiped.study.samples import Sample, changes_of
from hydrobiped.study.spec import Study

__all__ = ["run_sample"]


def _bench(study: Study, s: Sample, ch) -> dict:
    from hydrobiped.control.experiments import CASES, run_case
    where = f"sample {s.index}"
    plant = apply(study.base_model, "model", ch, where)
    params = apply(study.base_params, "controller", ch, where)
    ctrl_model = study.base_model if study.controller_knows == "nominal" else plant
    case = CASES[s.inputs["case"]]
    if study.periods is not None:
        case = dataclasses.replace(case, periods=study.periods)
    r = run_case(case, s.inputs["controller"], model=plant, ctrl_model=ctrl_model,
                 params=params, seed=s.inputs["seed"], sensor_model=plant)
    out = {k: v for k, v in r.summary.items() if not isinstance(v, dict)}
    out.update({f"actuation_{k}": v for k, v in r.summary.get("actuation", {}).items()})
    return out


def _walk(study: Study, s: Sample, ch) -> dict:
    from hydrobiped.robot import walk as wk
    from hydrobiped.robot.gait import GaitParams
    where = f"sample {s.index}"
    model = apply(study.base_model, "model", ch, where)
    params = apply(study.base_params, "controller", ch, where)
    gait = apply(GaitParams(steps=study.steps), "gait", ch, where)
    ctrl = s.inputs["controller"]
    if ctrl == "servo":
        hips = wk.ServoHipActuator()
    else:
        from hydrobiped.robot.hydraulic_hip import HydraulicHips
        hips = HydraulicHips(ctrl, model=model, seed=s.inputs["seed"], controller_params=params,
                             n_steps=int(gait.steps * gait.step_time * 1000) + 4000)
    res = wk.run_walk(steps=gait.steps, step_length=gait.step_length,
                      step_time=gait.step_time, hip_actuator=hips, seed=s.inputs["seed"],
                      params=gait)
    if res.interrupted:
        raise KeyboardInterrupt
    e, r = res.hip_pitch_max_err_deg, res.hip_pitch_rms_err_deg
    return {"max_err_deg": float(max(e.values())), "rms_err_deg": float(max(r.values())),
            "fell": bool(res.fell),
            "fall_time_s": math.nan if res.fall_time_s is None else float(res.fall_time_s),
            "steps_completed": int(res.steps_completed), "distance_m": float(res.distance_m),
            "hip_max_err_left_deg": float(e["left"]), "hip_max_err_right_deg": float(e["right"]),
            "knee_stance_max_flexion_deg": float(res.knee_stance_max_flexion_deg)}


def _diagnose(study: Study, s: Sample, ch) -> dict:
    import json
    from hydrobiped.ident.dataset import read_dataset
    from hydrobiped.ident.diagnose import diagnose
    model = apply(study.base_model, "model", ch, f"sample {s.index}")
    d = diagnose(read_dataset(s.inputs["file"]), model,
                 effects=list(study.effects) if study.effects else None)
    return {"cause": d.cause, "gain": float(d.gain), "n_parameters": int(d.best.k),
            "parameters": json.dumps(d.best.params if d.cause != "none" else {},
                                     sort_keys=True),
            "seconds": float(d.seconds)}


RUNNERS = {"bench": _bench, "walk": _walk, "diagnose": _diagnose}


def run_sample(study: Study, s: Sample) -> dict:
    """The metrics of one sample (every metric its kind produces)."""
    return RUNNERS[study.what](study, s, changes_of(study, s))
