"""A study expanded into samples: one run each, a pure function of its inputs.

Random draws come from one stream seeded by the study (``[random] seed``),
drawn in the driver sample by sample and key by key in file order, so sample
``i`` has the same values whatever the number of samples after it and
whatever the number of workers.  The run seed (sensor noise, the walk's seed)
is part of the sample's inputs: an axis (``[seeds] values``) or derived from
the sample (``[seeds] per_sample = M``: seed = ``[random] seed`` * M + i).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
from dataclasses import dataclass

import numpy as np

from hydrobiped.errors import UserError
from hydrobiped.study.keys import apply
from hydrobiped.study.spec import Study

__all__ = ["Sample", "prepare", "expand", "check_values", "draw_values", "base_id"]


@dataclass(frozen=True)
class Sample:
    index: int
    inputs: dict          # canonical inputs (JSON-able); the row's input columns
    key: str              # sha256 of the canonical inputs


def _base_files(study: Study):
    from hydrobiped.params import load_model
    if study.what == "walk":
        from hydrobiped.robot.hydraulic_hip import load_robot_controller_params, robot_hip_model_path
        model = load_model(study.model_file or robot_hip_model_path())
        return model, load_robot_controller_params(study.controller_file)
    from hydrobiped.control.controllers import load_controller_params
    return load_model(study.model_file), load_controller_params(study.controller_file)


def prepare(study: Study) -> Study:
    """The study with its nominal model and controller parameters loaded
    (kept when given in memory)."""
    if study.base_model is not None and study.base_params is not None:
        return study
    model, params = _base_files(study)
    return dataclasses.replace(study, base_model=study.base_model or model,
                               base_params=study.base_params or params)


def base_id(study: Study) -> str:
    """Hash of the nominal model and controller parameters (every value)."""
    s = prepare(study)
    text = repr(dataclasses.replace(s.base_model, source="")) + repr(s.base_params)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def check_values(study: Study) -> None:
    """Apply every grid and fixed value to the nominal files: a value out of
    its range is a :class:`UserError` before anything runs."""
    s = prepare(study)
    changes = [(t, v, False) for t, v in s.fixed]
    changes += [(a.target, v, False) for a in s.grid for v in a.values]
    where = s.path
    for t, v, rel in changes:
        if t.kind == "model":
            apply(s.base_model, "model", [(t, v, rel)], where)
        elif t.kind == "controller":
            apply(s.base_params, "controller", [(t, v, rel)], where)


def draw_values(study: Study) -> list[list[float]]:
    """Per random sample, the drawn value of each ``[random.draw]`` key."""
    rng = np.random.default_rng(study.draw_seed)
    out = []
    for _ in range(study.samples if study.draws else 1):
        row = []
        for d in study.draws:
            lo, hi = d.args
            if d.dist == "uniform":
                row.append(float(rng.uniform(lo, hi)))
            elif d.dist == "normal":
                row.append(float(rng.normal(lo, hi)))
            else:
                row.append(float(np.exp(rng.uniform(np.log(lo), np.log(hi)))))
        out.append(row)
    return out


def _axes(study: Study):
    cases = study.cases if study.what == "bench" else (None,)
    ctrls = study.controllers if study.what != "diagnose" else (None,)
    files = study.files if study.what == "diagnose" else (None,)
    return cases, ctrls, files


def expand(study: Study) -> list[Sample]:
    """Every sample of the study, in a fixed order."""
    study = prepare(study)
    common = {"what": study.what, "base": base_id(study), "periods": study.periods,
              "controller_knows": study.controller_knows,
              "steps": study.steps if study.what == "walk" else None,
              "effects": list(study.effects) if study.effects else None,
              "fixed": {t.key: v for t, v in study.fixed}}
    cases, ctrls, files = _axes(study)
    grid = [a.values for a in study.grid]
    out = []
    for i, drawn in enumerate(draw_values(study)):
        seeds = study.seeds if study.seed_per_sample is None \
            else (study.draw_seed * study.seed_per_sample + i,)
        for combo, seed, case, ctrl, f in itertools.product(
                itertools.product(*grid), seeds, cases, ctrls, files):
            params = {a.target.key: v for a, v in zip(study.grid, combo)}
            params.update({d.target.key: v for d, v in zip(study.draws, drawn)})
            inputs = {**common, "draw": i if study.draws else None, "seed": seed,
                      "case": case, "controller": ctrl, "file": f,
                      "file_sha256": _file_hash(f), "params": params,
                      "relative": sorted(d.target.key for d in study.draws if d.relative)}
            out.append(Sample(len(out), inputs, sample_key(inputs)))
    if not out:
        raise UserError(f"{study.path}: the study has no samples")
    return out


@functools.lru_cache(maxsize=None)
def _file_hash(path: str | None) -> str | None:
    """A dataset's content hash: a changed file at the same path is a new input."""
    if path is None:
        return None
    return hashlib.sha256(open(path, "rb").read()).hexdigest()[:16]


def sample_key(inputs: dict) -> str:
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def changes_of(study: Study, sample: Sample) -> list:
    """The (target, value, relative) list of one sample: fixed, then grid and
    drawn values."""
    rel = set(sample.inputs["relative"])
    targets = {t.key: t for t, _ in study.fixed}
    targets.update({a.target.key: a.target for a in study.grid})
    targets.update({d.target.key: d.target for d in study.draws})
    ch = [(t, v, False) for t, v in study.fixed]
    ch += [(targets[k], v, k in rel) for k, v in sample.inputs["params"].items()]
    return ch
