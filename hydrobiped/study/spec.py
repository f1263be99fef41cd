"""The study file (TOML): what is run, what varies and how, seeds, metrics.

::

    name = "v0k"
    [run]
    what = "bench"                 # bench | walk | diagnose
    case = "sine-0.25"             # bench: a case or a list of cases
    controller = "proposed"        # a controller or a list
    metrics = ["max_err_deg", "rms_err_deg"]
    [grid]                         # every combination of these values
    "pressure_mode.v0_over_k_mm3_per_mpa" = {linspace = [56.8, 160.9, 12], round = 1}
    [random]                       # seeded draws, one set per sample
    samples = 20
    seed = 1
    [random.draw]
    "pfcv.mass_kg" = {uniform = [0.7, 1.3], relative = true}
    [fixed]                        # set for every sample
    "sensors.pressure_noise_mpa" = 0.02
    [seeds]                        # the run seed (sensor noise, the walk's seed)
    values = [0, 1, 2]             # an axis, or: per_sample = 1000 (seed*1000 + sample)

Every unknown key, empty grid or bad distribution is a :class:`UserError`
naming the file and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hydrobiped.errors import UserError
from hydrobiped.study.keys import Target, resolve

__all__ = ["Study", "Axis", "Draw", "TuneSpec", "load_study", "study_from_dict",
           "DISTRIBUTIONS", "METRICS", "studies_dir"]

DISTRIBUTIONS = ("uniform", "normal", "loguniform")
METRICS = {
    "bench": ("max_err_deg", "rms_err_deg", "pressure_mode_fraction"),
    "walk": ("max_err_deg", "rms_err_deg", "fell", "fall_time_s", "steps_completed",
             "distance_m", "hip_max_err_left_deg", "hip_max_err_right_deg",
             "knee_stance_max_flexion_deg"),
    "diagnose": ("cause", "gain", "n_parameters", "parameters", "seconds"),
}
_CONTROLLERS = {"bench": ("baseline", "proposed", "improved"),
                "walk": ("baseline", "proposed", "improved", "servo")}


@dataclass(frozen=True)
class Axis:
    """A grid parameter and its values (file units)."""
    target: Target
    values: tuple


@dataclass(frozen=True)
class Draw:
    """A random parameter: ``dist`` with ``args`` (two numbers); ``relative``:
    the draw is a factor of the nominal value."""
    target: Target
    dist: str
    args: tuple
    relative: bool = False


@dataclass(frozen=True)
class TuneSpec:
    """A Ray Tune gain search (see :mod:`hydrobiped.study.tune`)."""
    space: tuple            # Draw per tuned key (uniform / loguniform)
    trials: int
    seed: int
    metric: str
    start_shipped: bool
    min_damping: float = 0.0  # bench: least step-response damping ratio (nominal, 10 ms lag)


@dataclass(frozen=True)
class Study:
    name: str
    path: str
    what: str
    cases: tuple = ("sine-0.25",)
    controllers: tuple = ("proposed",)
    metrics: tuple = ("max_err_deg", "rms_err_deg")
    periods: int | None = None          # bench: scored periods (None: the case's)
    controller_knows: str = "varied"    # bench: "varied" or "nominal" model
    steps: int = 20                     # walk
    files: tuple = ()                   # diagnose
    effects: tuple | None = None        # diagnose candidates
    model_file: str | None = None
    controller_file: str | None = None
    fixed: tuple = ()                   # (target, value)
    grid: tuple = ()                    # Axis
    draws: tuple = ()                   # Draw
    samples: int = 1
    draw_seed: int = 0
    seeds: tuple = (0,)
    seed_per_sample: int | None = None  # seed = draw_seed * this + sample
    batch: int | None = None
    tune: TuneSpec | None = None
    base_model: object = field(default=None, compare=False)    # in-memory overrides
    base_params: object = field(default=None, compare=False)


def studies_dir() -> Path:
    """The shipped study files (package data, ``hydrobiped/studies/``)."""
    return Path(__file__).resolve().parents[1] / "studies"


def load_study(path) -> Study:
    from hydrobiped.params import read_toml
    p = Path(path)
    return study_from_dict(read_toml(p, "study file", UserError)[0], str(p))


def _known(where: str, table: dict, keys) -> None:
    for k in table:
        if k not in keys:
            raise UserError(f"{where}.{k}: unknown key (known: {', '.join(keys)})")


def _table(where: str, data: dict, key: str) -> dict:
    t = data.get(key, {})
    if not isinstance(t, dict):
        raise UserError(f"{where}: [{key}] must be a table")
    return t


def _names(where: str, v, allowed) -> tuple:
    vals = (v,) if isinstance(v, str) else v
    if not isinstance(vals, (list, tuple)) or not vals:
        raise UserError(f"{where}: expected a name or a non-empty list of names")
    for x in vals:
        if x not in allowed:
            raise UserError(f"{where}: unknown {x!r} (known: {', '.join(allowed)})")
    return tuple(vals)


def _int(where: str, v, lo: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise UserError(f"{where}: expected an integer >= {lo}, got {v!r}")
    return v


def _number(where: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise UserError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _grid_values(where: str, spec) -> tuple:
    """A plain list, or ``{linspace = [a, b, n], round = d}`` / ``{values = [...]}``."""
    if isinstance(spec, dict):
        _known(where, spec, ("linspace", "values", "round"))
        if "linspace" in spec:
            ls = spec["linspace"]
            if not isinstance(ls, list) or len(ls) != 3:
                raise UserError(f"{where}: linspace = [first, last, count]")
            n = _int(f"{where}.linspace count", ls[2], 0)
            vals = np.linspace(_number(where, ls[0]), _number(where, ls[1]), n)
            if "round" in spec:
                vals = np.round(vals, _int(f"{where}.round", spec["round"]))
            spec = [float(v) for v in vals]
        else:
            spec = spec.get("values", [])
    if not isinstance(spec, list):
        raise UserError(f"{where}: expected a list of values or {{linspace = [a, b, n]}}")
    if not spec:
        raise UserError(f"{where}: empty grid (no values)")
    return tuple(_number(where, v) for v in spec)


def _draw(where: str, target: Target, spec) -> Draw:
    if not isinstance(spec, dict):
        raise UserError(f"{where}: expected {{uniform = [low, high]}}, {{normal = [mean, sd]}} "
                        "or {loguniform = [low, high]}")
    dists = [d for d in spec if d in DISTRIBUTIONS]
    _known(where, spec, DISTRIBUTIONS + ("relative",))
    if len(dists) != 1:
        raise UserError(f"{where}: name exactly one distribution ({', '.join(DISTRIBUTIONS)})")
    d = dists[0]
    a = spec[d]
    if not isinstance(a, list) or len(a) != 2:
        raise UserError(f"{where}.{d}: expected two numbers")
    lo, hi = (_number(f"{where}.{d}", x) for x in a)
    bad = {"uniform": hi <= lo, "normal": hi <= 0, "loguniform": lo <= 0 or hi <= lo}[d]
    if bad:
        raise UserError(f"{where}.{d}: bad parameters {a} "
                        + {"uniform": "(need low < high)", "normal": "(need sd > 0)",
                           "loguniform": "(need 0 < low < high)"}[d])
    rel = spec.get("relative", False)
    if not isinstance(rel, bool):
        raise UserError(f"{where}.relative: expected true or false")
    return Draw(target, d, (lo, hi), rel)



_TOP = ("name", "description", "run", "grid", "random", "fixed", "seeds", "tune")
_RUN = ("what", "case", "controller", "metrics", "periods", "controller_knows", "steps",
        "files", "effects", "model", "controller_params", "batch")


def _targets(where: str, table: dict, what: str) -> list:
    out = []
    for key, spec in table.items():
        t = resolve(key, f"{where} {key}")
        if t.kind == "gait" and what != "walk":
            raise UserError(f"{where} {key}: gait parameters vary only in a walk study")
        out.append((t, spec))
    return out


def _run_section(where: str, run: dict, base: Path) -> dict:
    _known(where, run, _RUN)
    what = run.get("what")
    if what not in METRICS:
        raise UserError(f"{where}.what: expected one of {', '.join(METRICS)}, got {what!r}")
    kw = {"what": what}
    if what == "bench":
        from hydrobiped.control.experiments import CASES
        kw["cases"] = _names(f"{where}.case", run.get("case", "sine-0.25"), tuple(CASES))
    if what in _CONTROLLERS:
        kw["controllers"] = _names(f"{where}.controller", run.get("controller", "proposed"),
                                   _CONTROLLERS[what])
    kw["metrics"] = _names(f"{where}.metrics", run.get("metrics", list(METRICS[what][:2])),
                           METRICS[what])
    if "periods" in run:
        kw["periods"] = _int(f"{where}.periods", run["periods"], 1)
    if "controller_knows" in run:
        kw["controller_knows"] = _names(f"{where}.controller_knows", run["controller_knows"],
                                        ("varied", "nominal"))[0]
    if "steps" in run:
        kw["steps"] = _int(f"{where}.steps", run["steps"], 1)
    if "batch" in run:
        kw["batch"] = _int(f"{where}.batch", run["batch"], 1)
    for key, attr in (("model", "model_file"), ("controller_params", "controller_file")):
        if key in run:
            kw[attr] = str((base / str(run[key])).resolve())
    if what == "diagnose":
        kw["files"] = _files(f"{where}.files", run.get("files"), base)
        if "effects" in run:
            from hydrobiped.ident.effects import EFFECT_NAMES
            kw["effects"] = _names(f"{where}.effects", run["effects"], tuple(EFFECT_NAMES))
    return kw


def _files(where: str, pats, base: Path) -> tuple:
    if isinstance(pats, str):
        pats = [pats]
    if not isinstance(pats, list) or not pats:
        raise UserError(f"{where}: expected a list of dataset files (globs allowed)")
    out = []
    for pat in pats:
        hits = sorted(base.glob(str(pat))) if not Path(str(pat)).is_absolute() \
            else sorted(Path("/").glob(str(pat).lstrip("/")))
        if not hits:
            raise UserError(f"{where}: {pat!r} matches no file")
        out += [str(h.resolve()) for h in hits]
    return tuple(out)


def _random_section(where: str, rnd: dict, what: str) -> dict:
    _known(where, rnd, ("samples", "seed", "draw"))
    draw = rnd.get("draw", {})
    if not isinstance(draw, dict):
        raise UserError(f"{where}.draw must be a table")
    draws = tuple(_draw(f"{where}.draw {t.key}", t, s)
                  for t, s in _targets(f"{where}.draw", draw, what))
    return {"draws": draws, "samples": _int(f"{where}.samples", rnd.get("samples", 1), 1),
            "draw_seed": _int(f"{where}.seed", rnd.get("seed", 0))}


def _seeds_section(where: str, sd: dict) -> dict:
    _known(where, sd, ("values", "per_sample"))
    if "per_sample" in sd:
        if "values" in sd:
            raise UserError(f"{where}: give values or per_sample, not both")
        return {"seed_per_sample": _int(f"{where}.per_sample", sd["per_sample"], 1)}
    vals = sd.get("values", [0])
    if not isinstance(vals, list) or not vals:
        raise UserError(f"{where}.values: expected a non-empty list of seeds")
    return {"seeds": tuple(_int(f"{where}.values", v) for v in vals)}


def _tune_section(where: str, tn: dict, what: str) -> TuneSpec:
    _known(where, tn, ("space", "trials", "seed", "metric", "start_shipped", "min_damping"))
    space = tn.get("space", {})
    if not isinstance(space, dict) or not space:
        raise UserError(f"{where}.space: name at least one parameter to tune")
    draws = tuple(_draw(f"{where}.space {t.key}", t, s)
                  for t, s in _targets(f"{where}.space", space, what))
    for d in draws:
        if d.dist == "normal" or d.relative:
            raise UserError(f"{where}.space {d.target.key}: a search range is "
                            "uniform or loguniform, in file units")
    metric = _names(f"{where}.metric", tn.get("metric", "max_err_deg"), METRICS[what][:3])[0]
    md = tn.get("min_damping", 0.0)
    if not isinstance(md, (int, float)) or isinstance(md, bool) or not 0.0 <= md <= 1.0:
        raise UserError(f"{where}.min_damping: expected a damping ratio in [0, 1], got {md!r}")
    if md and what != "bench":
        raise UserError(f"{where}.min_damping: only a bench study has step responses")
    return TuneSpec(draws, _int(f"{where}.trials", tn.get("trials", 32), 1),
                    _int(f"{where}.seed", tn.get("seed", 0)), metric,
                    bool(tn.get("start_shipped", True)), float(md))


def study_from_dict(data: dict, where: str = "<study>") -> Study:
    """Build and check a :class:`Study` from a parsed study file."""
    _known(where, data, _TOP)
    base = Path(where).resolve().parent if where != "<study>" else Path.cwd()
    run = _table(where, data, "run")
    if not run:
        raise UserError(f"{where}: [run] is missing (what = bench, walk or diagnose)")
    kw = _run_section(f"{where}: [run]", run, base)
    what = kw["what"]
    grid = _table(where, data, "grid")
    kw["grid"] = tuple(Axis(t, _grid_values(f"{where}: [grid] {t.key}", s))
                       for t, s in _targets(f"{where}: [grid]", grid, what))
    fixed = _table(where, data, "fixed")
    kw["fixed"] = tuple((t, _number(f"{where}: [fixed] {t.key}", s))
                        for t, s in _targets(f"{where}: [fixed]", fixed, what))
    kw.update(_random_section(f"{where}: [random]", _table(where, data, "random"), what))
    kw.update(_seeds_section(f"{where}: [seeds]", _table(where, data, "seeds")))
    if "tune" in data:
        if kw["grid"] or kw["draws"]:
            raise UserError(f"{where}: a [tune] study searches [tune.space]; it takes no "
                            "[grid] or [random.draw]")
        kw["tune"] = _tune_section(f"{where}: [tune]", _table(where, data, "tune"), what)
    name = data.get("name", Path(where).stem)
    if not isinstance(name, str) or not name:
        raise UserError(f"{where}: name: expected a string")
    study = Study(name=name, path=where, **kw)
    from hydrobiped.study.samples import check_values
    check_values(study)
    return study
