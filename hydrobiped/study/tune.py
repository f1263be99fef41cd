"""Gain search with Ray Tune: the same criterion and the same effort for
every controller.

A study with a ``[tune]`` section searches the parameters of
``[tune.space]`` (uniform or log-uniform ranges, file units) for each
controller of ``[run] controller`` in turn.  The criterion of a candidate is
the sum over the study's cases of the metric (default the maximum error;
median over the seeds when there are several) -- the criterion the shipped
bench gains were chosen by.  Each controller gets the same number of trials
drawn by Tune's random search from the same seed (the same candidate points),
and, with ``start_shipped = true``, the shipped gains as the first candidate,
so the search reports the shipped gains or better ones.

Each case run of a trial is a row in ``OUT/results.parquet`` (with the tuned
values as input columns and the trial's criterion); a candidate already
there (same inputs, same code version) is not run again.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from hydrobiped.study.engine import run_one
from hydrobiped.study.samples import expand, prepare
from hydrobiped.study.spec import Study
from hydrobiped.study.store import RowStore
from hydrobiped.study.version import code_version

__all__ = ["run_tune", "criterion", "trial_study", "shipped_values"]


def shipped_values(study: Study) -> dict:
    """The tuned keys' values in the nominal controller file (file units)."""
    s = prepare(study)
    out = {}
    for d in s.tune.space:
        t = d.target
        sec = getattr(s.base_params if t.kind == "controller" else s.base_model, t.section)
        f = next(f for f in dataclasses.fields(sec) if f.name == t.attr)
        # 12 digits give back the file's value (SI / unit factor is not exact)
        out[t.key] = float(f"{getattr(sec, t.attr) / f.metadata.get('scale', 1.0):.12g}")
    return out


def trial_study(study: Study, controller: str, config: dict) -> Study:
    """The study of one candidate: its values fixed, one controller, no tuning."""
    targets = {d.target.key: d.target for d in study.tune.space}
    fixed = study.fixed + tuple((targets[k], float(v)) for k, v in sorted(config.items()))
    return dataclasses.replace(study, fixed=fixed, controllers=(controller,), tune=None,
                               grid=(), draws=(), samples=1)


def criterion(study: Study, rows: list) -> float:
    """Sum over the cases of the metric (median over seeds); inf if a run failed."""
    import numpy as np
    m = study.tune.metric if study.tune else study.metrics[0]
    total = 0.0
    for c in study.cases:
        vals = [r[m] for r in rows if r["case"] == c]
        if not vals or any(r["status"] != "ok" for r in rows if r["case"] == c):
            return float("inf")
        total += float(np.median(vals))
    return total


def candidate_damping(st: Study, controller: str) -> float:
    """The least step-response damping ratio of a candidate (one-controller
    trial study), on its plant and with a 10 ms motor lag
    (:func:`hydrobiped.control.experiments.step_damping`)."""
    from hydrobiped.control.experiments import step_damping
    from hydrobiped.study.keys import apply
    from hydrobiped.study.samples import changes_of
    st = prepare(st)
    s = expand(st)[0]
    ch = changes_of(st, s)
    plant = apply(st.base_model, "model", ch, "candidate")
    params = apply(st.base_params, "controller", ch, "candidate")
    lag = plant.replace(**{"effects.motor_lag": 0.01})
    return min(step_damping(controller, model=m, ctrl_model=plant, params=params)["zeta"]
               for m in (plant, lag))


def _trainable(config, study=None, controller=None, cache=None):
    from ray import tune
    import ray
    st = trial_study(study, controller, config)
    node = ray.get_runtime_context().get_node_id()
    rows = [cache.get(s.key) or run_one(st, s, node) for s in expand(st)]
    crit = criterion(study, rows)
    if study.tune.min_damping > 0.0 and candidate_damping(st, controller) < study.tune.min_damping:
        crit = float("inf")         # rings: not a candidate (docs/control.md section 5)
    tune.report({"criterion": crit, "rows": json.dumps(rows)})


def _callback(store: RowStore, seen: set):
    from ray.tune import Callback

    class RowWriter(Callback):
        def on_trial_result(self, iteration, trials, trial, result, **info):
            rows = [r for r in json.loads(result["rows"]) if r["key"] not in seen]
            for r in rows:
                r["trial"] = trial.trial_id
                r["criterion"] = result["criterion"]
            seen.update(r["key"] for r in rows)
            store.append(rows)
    return RowWriter()


def _search(study: Study, controller: str, out: Path, store: RowStore, cache: dict, cpus: int):
    import os
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")       # Tune's quiet reporter
    from ray import tune
    from ray.tune.search import BasicVariantGenerator
    space = {d.target.key: (tune.uniform if d.dist == "uniform" else tune.loguniform)(*d.args)
             for d in study.tune.space}
    start = [shipped_values(study)] if study.tune.start_shipped else None
    tuner = tune.Tuner(
        tune.with_parameters(_trainable, study=study, controller=controller, cache=cache),
        param_space=space,
        tune_config=tune.TuneConfig(
            metric="criterion", mode="min", num_samples=study.tune.trials,
            search_alg=BasicVariantGenerator(points_to_evaluate=start, max_concurrent=cpus,
                                             random_state=study.tune.seed),
            reuse_actors=True),
        run_config=tune.RunConfig(name=f"{study.name}-{controller}-{time.time_ns()}",
                                  storage_path=str((out / "tune").resolve()), verbose=0,
                                  callbacks=[_callback(store, set(cache))]))
    return tuner.fit()


def _shipped_rows(study: Study, ctrl: str, shipped: dict, store: RowStore, version: str):
    """The rows of the shipped gains (from the search when it ran them)."""
    st = trial_study(study, ctrl, shipped)
    have = {r["key"]: r for r in store.read().to_pylist() if r["code_version"] == version}
    return [have.get(s.key) or run_one(st, s) for s in expand(st)]


def run_tune(study: Study, out, workers=None, address=None) -> dict:
    """Tune every controller of the study; returns best and shipped per controller."""
    from hydrobiped.study.cluster import connect, disconnect
    study = prepare(study)
    out = Path(out)
    store = RowStore(out)
    store.merge()
    version = code_version()
    tab = store.read()
    cache = {} if tab is None else {r["key"]: r for r in tab.to_pylist()
                                    if r["code_version"] == version and r["status"] == "ok"}
    shipped = shipped_values(study)
    res = {"study": study.name, "code_version": version, "results": str(store.results),
           "criterion": f"sum over {', '.join(study.cases)} of {study.tune.metric}",
           "controllers": [], "interrupted": False}
    started = connect(workers, address)
    import ray
    try:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        for ctrl in study.controllers:
            grid = _search(study, ctrl, out, store, cache, cpus)
            best = grid.get_best_result()
            ship_rows = _shipped_rows(study, ctrl, shipped, store, version)
            res["controllers"].append({
                "controller": ctrl, "trials": len(grid),
                "best": {k: float(best.config[k]) for k in shipped},
                "best_criterion": float(best.metrics["criterion"]),
                "shipped": shipped, "shipped_criterion": criterion(study, ship_rows)})
    except KeyboardInterrupt:
        res["interrupted"] = True
    finally:
        disconnect(started)
        store.merge()
    return res
