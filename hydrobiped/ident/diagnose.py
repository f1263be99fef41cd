"""Diagnose: from measured data to the named cause (none, one catalog effect
or two), the calibrated model and the measured gain (issues 6 and 13).

Procedure (:func:`diagnose`; the README's diagnosis section says why):

1. **Residual map.**  Replay the nominal model with the dataset's inputs;
   per channel RMS and max residual and where the squared residual
   concentrates (after pump reversals, at standstill, at high pressure,
   early / late, above 2 Hz).
2. **Split in three** (by time): training ``[0, 0.6)`` of the record fits
   every candidate, validation ``[0.6, 0.8)`` chooses the winner, test
   ``[0.8, 1]`` reports the gain and is used for nothing else.  Residuals
   are decimated to every ``decimate``-th sample (5 ms).
3. **Noise.**  A first level per channel from the data (robust second
   differences), which normalises the fits' residuals; after the fits an
   AR(2) model of the best-fitting candidate's training residual per channel
   (:mod:`hydrobiped.ident.noise_model`) whitens the validation residuals of the
   criterion (the fits themselves are not whitened).
4. **Calibration nuisances** (:mod:`hydrobiped.ident.calibration`) beside every
   candidate, ``none`` included: rig-constant factors with priors and bounds
   at the published ranges, pressure offsets profiled out.  A constant the
   ``none`` fit leaves almost as uncertain as its prior is held at the
   nominal value for every candidate.
5. **Candidates**: ``none``, each observable single effect (start from a
   5-point scan of its main parameter), then the best single paired with
   every other single (start from the best single's fit with the added
   effect's main parameter scanned; never the two leaks with valves open,
   which act alike there), and the equivalent-leak swap of a winning pair;
   each by a growing-horizon least-squares fit (:mod:`hydrobiped.ident.fit`),
   candidates of a stage in parallel processes (:mod:`hydrobiped.ident.search`).
6. **Criterion**: BIC of the whitened validation residual.  A single effect
   is named only if it beats ``none`` by more than ``DELTA_BIC`` (10); a pair
   only if it beats ``none`` and both its singles by that margin.  ``none``
   is also scored at each candidate's nuisances (its effects switched off)
   and the best of those is the ``none`` reference.
7. **Equivalence**: candidates with as many effects as the winner within
   ``DELTA_BIC`` of it are listed as equivalent explanations; so is the
   winner with a leak swapped for the other leak (valves open) when both fit
   the training part alike (whitened training residuals within
   ``DELTA_BIC``; :func:`leak_swap_alike`).
8. **Uncertainty** from the training Jacobian (with the prior rows):
   cov = s^2 (J^T J)^-1, by the delta method in SI.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from hydrobiped.ident.calibration import NUISANCES, apply_nuisances, identifiable
from hydrobiped.ident.dataset import DataError, Dataset
from hydrobiped.ident.fit import (CHANNELS, Candidate, FitProblem, cause_name, criterion, fill,
                           final_lsq, forecast, judge, score)
from hydrobiped.ident.search import (NONE_REFRESH, Workers, available_cores, fit_none, fit_pairs,
                              fit_singles, fit_swaps)
from hydrobiped.ident.effects import EQUIVALENT, apply_effect, get_effect, observable_effects
from hydrobiped.ident.noise_model import DETREND_S, fit_noise_model, white_noise_model
from hydrobiped.runlog import PRESSURE_COLUMNS
from hydrobiped.params import Model

__all__ = ["CHANNELS", "diagnose", "Diagnosis", "Candidate", "noise_level",
           "infer_scenario", "DELTA_BIC", "residual_map", "extended_model",
           "SPLIT", "format_report"]

DELTA_BIC = 10.0
HORIZONS = (0.25, 0.5, 1.0)     # fractions of the training part (growing-horizon fit)
SPLIT = (0.6, 0.8)              # training end, validation end (fractions of the record)
PAIR_SIGNIFICANCE = 3.0
IDENT_DETREND_S = 0.05          # noise level for the identifiability rule: fast part only


def noise_level(x: np.ndarray, floor: float = 0.0) -> float:
    """White-noise standard deviation of a sampled signal: robust std of the
    second difference / sqrt(6)."""
    d2 = np.diff(np.asarray(x, dtype=float), 2)
    if d2.size < 3:
        return floor
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return max(1.4826 * mad / math.sqrt(6.0), floor)


def infer_scenario(ds: Dataset) -> str:
    """``valves-closed`` when both valve commands stay shut, else
    ``bench-open-loop`` (the effect observability of that case)."""
    u = ds.inputs()
    if np.all(u[:, 1] <= 1e-3) and np.all(u[:, 2] <= 1e-3):
        return "valves-closed"
    return "bench-open-loop"


def extended_model(model: Model, effect, params: dict[str, float],
                   bulk_scale: float = 1.0, scales: dict | None = None,
                   offsets: dict | None = None) -> Model:
    """The model with the named effects' parameters and the calibration
    (rig-constant factors, pressure offsets in MPa).  ``effect``: a name,
    ``a+b``, ``none`` or a sequence of names."""
    sc = dict(scales or {})
    if bulk_scale != 1.0:
        sc["bulk_modulus"] = bulk_scale
    m = apply_nuisances(model, sc, offsets)
    names = effect.split("+") if isinstance(effect, str) else list(effect)
    for name in names:
        if name == "none":
            continue
        e = get_effect(name)
        m = apply_effect(m, e, {p.name: params[p.name] for p in e.params})
    return m


def residual_map(ds: Dataset, sim: np.ndarray, chans, noise) -> tuple[list, list]:
    """Per channel RMS / max residual and where the residual concentrates."""
    meas = np.column_stack([ds.columns[c] for c in chans])
    r = sim - meas
    table = []
    for j, c in enumerate(chans):
        table.append({"channel": c, "rms": float(np.sqrt(np.mean(r[:, j] ** 2))),
                      "max": float(np.max(np.abs(r[:, j]))), "noise": noise[c]})
    sig = np.array([noise[c] for c in chans])
    e = np.sum((r / sig) ** 2, axis=1)
    total = float(e.sum()) or 1.0
    t = ds.t
    n = ds.columns["pump_speed_cmd_rpm"]
    nt = t.size
    conds = {}
    # after pump reversals: within 0.3 s after a sign change of the command
    s = np.sign(n)
    idx = np.flatnonzero((s[1:] * s[:-1] < 0)) + 1
    mask = np.zeros(nt, bool)
    for i in idx:
        mask[i:np.searchsorted(t, t[i] + 0.3)] = True
    conds["after pump reversals (0.3 s)"] = mask
    conds["at standstill (|n_cmd| < 100 rpm)"] = np.abs(n) < 100.0
    pcols = [c for c in PRESSURE_COLUMNS if c in ds.columns]
    pmax = np.max(np.column_stack([ds.columns[c] for c in pcols]), axis=1)
    conds["at high pressure (top 20 %)"] = pmax >= np.quantile(pmax, 0.8)
    conds["first third of the record"] = t < t[0] + (t[-1] - t[0]) / 3
    conds["last third of the record"] = t > t[-1] - (t[-1] - t[0]) / 3
    # frequency: residual energy above 2 Hz vs the data
    dt = float(np.median(np.diff(t)))
    f = np.fft.rfftfreq(nt, dt)
    rs = np.abs(np.fft.rfft(r / sig, axis=0)) ** 2
    hi = f > 2.0
    conc = []
    for name, m in conds.items():
        share_t = float(m.mean())
        if share_t <= 0.0:
            continue
        share_r = float(e[m].sum()) / total
        conc.append({"where": name, "time_share": share_t, "residual_share": share_r,
                     "factor": share_r / share_t})
    if rs.sum() > 0:
        share_r = float(rs[hi].sum() / rs.sum())
        share_f = float(hi.mean())
        conc.append({"where": "above 2 Hz (spectrum)", "time_share": share_f,
                     "residual_share": share_r, "factor": share_r / max(share_f, 1e-12)})
    return table, conc



@dataclass
class Diagnosis:
    cause: str                            # "none", "name" or "a+b" (alphabetical)
    scenario: str
    channels: list[str]
    noise: dict[str, float]               # first (white) level per channel
    best: Candidate
    ranking: list[Candidate]
    equivalent: list[Candidate]
    nominal_rmse: dict[str, float]        # test part, file units
    extended_rmse: dict[str, float]       # test part, file units
    gain: float                           # test part, extended vs nominal
    gain_channels: dict[str, float]
    effect_gain: float                    # test part, extended vs calibrated `none`
    residual_table: list[dict]            # whole record, nominal model
    concentration: list[dict]
    split_time: float                     # start of the validation part
    test_time: float                      # start of the test part
    seconds: float
    model: Model                          # calibrated model with the named effects
    held: list[str]                       # rig constants held at the nominal value
    noise_model: dict
    workers: int = 1
    rejected: list[str] = field(default_factory=list)   # pairs dropped after the first horizon
    open_loop: dict = field(default_factory=dict)   # the test part simulated open loop

    @property
    def causes(self) -> list[str]:
        return sorted(self.best.effects)

    def nuisance_json(self) -> dict:
        b = self.best
        out = {}
        for nu in NUISANCES:
            out[nu.name] = {"scale": b.scales.get(nu.name, 1.0),
                            "sigma": b.scale_sd.get(nu.name, 0.0 if nu.name in self.held
                                                    else float("nan")),
                            "range": nu.rel_range, "held": nu.name in self.held,
                            "what": nu.doc}
        out["pressure_offsets_mpa"] = {c: {"value": v, "sigma": b.offset_sd.get(c)}
                                       for c, v in b.offsets.items()}
        out["bulk_modulus_scale"] = b.bulk_scale
        out["bulk_modulus_scale_sigma"] = b.scale_sd.get("bulk_modulus", 0.0)
        out["bulk_modulus_mpa"] = self.model.oil.bulk_modulus / 1e6
        return out

    def as_json(self) -> dict:
        b = self.best
        return {
            "cause": self.cause, "causes": self.causes,
            "parameters": dict(b.params), "uncertainty": dict(b.uncertainty),
            "nominal_rmse": self.nominal_rmse, "extended_rmse": self.extended_rmse,
            "gain": self.gain, "gain_channels": self.gain_channels,
            "effect_gain": self.effect_gain, "open_loop": self.open_loop,
            "ranking": [{"effect": c.effect, "causes": sorted(c.effects),
                         "heldout_rmse": c.heldout_rmse, "criterion": c.criterion,
                         "parameters": c.params} for c in self.ranking],
            "equivalent": [{"effect": c.effect, "causes": sorted(c.effects),
                            "parameters": c.params, "uncertainty": c.uncertainty,
                            "criterion": c.criterion} for c in self.equivalent],
            "nuisance": self.nuisance_json(),
            "rejected_pairs": list(self.rejected),
            "noise_model": self.noise_model,
            "scenario": self.scenario, "channels": self.channels, "noise": self.noise,
            "split_time_s": self.split_time, "test_time_s": self.test_time,
            "split": {"train": [0.0, SPLIT[0]], "validation": list(SPLIT),
                      "test": [SPLIT[1], 1.0], "unit": "fraction of the record"},
            "residuals": self.residual_table, "concentration": self.concentration,
            "heldout_rmse_unit": "whitened noise units, validation part (ranking); file "
                                 "units, test part (nominal_rmse, extended_rmse)",
            "workers": self.workers, "seconds": round(self.seconds, 2),
        }


def _setup(ds: Dataset, model: Model, decimate):
    """Channels, first noise levels, scenario, split and decimation."""
    chans = [c for c in CHANNELS if c in ds.columns]
    noise = {c: noise_level(ds.columns[c], CHANNELS[c][2]) for c in chans}
    nt = ds.t.size
    dt = float(np.median(np.diff(ds.t)))
    dec = decimate or max(1, int(round(5e-3 / dt)))
    n_train, n_val = int(round(nt * SPLIT[0])), int(round(nt * SPLIT[1]))
    if n_train < 20 * dec or n_val - n_train < 10 * dec or nt - n_val < 10 * dec:
        raise DataError(f"{ds.path}: too few samples to diagnose ({nt})")
    return chans, noise, infer_scenario(ds), dt, dec, n_train, n_val


def _calibrate_none(prob: FitProblem, max_nfev: int, horizons, dt: float, say, pool):
    """Fit `none` with every rig constant of the scenario, then hold those
    the data do not identify (posterior sd, inflated for coloured noise,
    near the prior sd) and refit without them."""
    c0 = fit_none(prob, max_nfev, horizons, pool)
    lr = _noise_from_best(prob, [c0], dt, IDENT_DETREND_S).long_run_sd()
    held = [nu.name for nu, sd in zip(prob.active, c0.info_sd)
            if not identifiable(lr * sd, nu)]
    if held:
        keep = [i for i, nu in enumerate(prob.active) if nu.name not in held]
        prob.active = [prob.active[i] for i in keep]
        res = final_lsq(prob, (), c0.x[keep], max_nfev, pool.jac_map, NONE_REFRESH)
        c1 = score(prob, fill(prob, Candidate(()), res))
        c1.nfev, c1.seconds = c0.nfev + res.nfev, c0.seconds
        c0 = c1
    say("  none: held at nominal: " + (", ".join(held) or "-") + "; " + ", ".join(
        f"{nu.name} x{c0.scales[nu.name]:.4f}" for nu in prob.active)
        + f"; {c0.nfev} simulations, {c0.seconds:.1f} s")
    return c0, held


def _noise_from_best(prob: FitProblem, cands, dt: float, detrend_s: float = DETREND_S):
    """Noise model from the training residual of the best-fitting candidate."""
    b = min(cands, key=lambda c: c.train_rss)
    return fit_noise_model(b.r_train, dt * prob.dec, detrend_s=detrend_s)


def _none_reference(c0: Candidate, cands: list[Candidate]) -> float:
    """`none`'s criterion: its own fit or `none` at any candidate's nuisances."""
    vals = [c0.criterion] + [c.none_alike for c in cands if math.isfinite(c.none_alike)]
    return min(vals)


def _separately_determined(c: Candidate) -> bool:
    """A pair counts only if each effect's main parameter is at least
    ``PAIR_SIGNIFICANCE`` standard deviations from zero (two nearly
    collinear laws, such as the two leaks with valves open, are not)."""
    for name in c.effects:
        p = get_effect(name).primary.name
        sd = c.uncertainty.get(p, math.inf)
        if not (sd > 0 and c.params[p] / sd >= PAIR_SIGNIFICANCE):
            return False
    return True


def select(c0: Candidate, singles: list[Candidate], pairs: list[Candidate],
           scenario: str | None = None):
    """Winner and equivalent explanations (module docstring, steps 6-7)."""
    ref = _none_reference(c0, singles + pairs)
    by = {c.effects[0]: c for c in singles}
    valid = [c for c in singles if c.criterion < ref - DELTA_BIC]
    for c in pairs:
        if not _separately_determined(c):
            continue
        bar = min([ref] + [by[n].criterion for n in c.effects]
                  + [c.sub_alike.get(n, math.inf) for n in c.effects])
        if c.criterion < bar - DELTA_BIC:
            valid.append(c)
    best = min(valid, key=lambda c: c.criterion) if valid else c0
    equivalent = []
    if best is not c0:
        equivalent = [c for c in singles + pairs if c is not best
                      and len(c.effects) == len(best.effects)
                      and (c.criterion < best.criterion + DELTA_BIC
                           or leak_swap_alike(c, best, scenario))]
        equivalent.sort(key=lambda c: c.criterion)
    return best, equivalent, ref


def _swapped(a: Candidate, b: Candidate, scenario: str) -> bool:
    """``a`` is ``b`` with one law replaced by its equivalent law in this
    scenario (with valves open: the piston leak for the pump leak or back)."""
    for x, y in EQUIVALENT.get(scenario or "", ()):
        for p, q in ((x, y), (y, x)):
            if p in a.effects and q in b.effects and q not in a.effects and p not in b.effects \
                    and set(a.effects) - {p} == set(b.effects) - {q}:
                return True
    return False


def leak_swap_alike(c: Candidate, best: Candidate, scenario: str | None) -> bool:
    """Equivalence where the two leaks are not identifiable: ``c`` is the
    winner with a leak swapped for the other leak (valves open) and both fit
    the training part alike, their whitened training residuals within
    ``DELTA_BIC`` (``n ln(RSS_c / RSS_best)``, the same parameter count)."""
    if not (scenario and _swapped(c, best, scenario)):
        return False
    a, b, n = c.train_white_rss, best.train_white_rss, best.n_train_white
    if not (n > 0 and a > 0 and b > 0):
        return False
    return abs(n * math.log(a / b)) < DELTA_BIC


def _gains(prob: FitProblem, nominal: dict, ext: dict, none: dict):
    sig = dict(zip(prob.chans, prob.sig))

    def total(d):
        return math.sqrt(sum((d[c] / sig[c]) ** 2 for c in prob.chans))

    gain = 1.0 - total(ext) / max(total(nominal), 1e-300)
    effect_gain = 1.0 - total(ext) / max(total(none), 1e-300)
    per = {c: (1.0 - ext[c] / nominal[c]) if nominal[c] > 0 else 0.0 for c in prob.chans}
    return gain, per, effect_gain


def _test_gains(prob: FitProblem, m0: Model, ext: Model, c0: Candidate, sim_nom, shot_nom):
    """Test-part RMS and gains of the extended model against the nominal one
    and the calibrated `none`: on the restarted forecast (the criterion's
    kind, :func:`forecast`) and, reported beside it, open loop."""
    sim_ext, shot_ext, _ = forecast(prob, ext, np.zeros(len(prob.chans)))
    n = prob.n_val
    rms = {}
    for key, a, b in (("restarted", shot_nom, shot_ext), ("open", sim_nom, sim_ext)):
        rms[key] = [{c: float(np.sqrt(np.mean((s[n:, j] - prob.meas[n:, j]) ** 2)))
                     for j, c in enumerate(prob.chans)} for s in (a, b)]
    gain, gain_ch, effect_gain = _gains(prob, *rms["restarted"], c0.test_rmse_channels)
    g_open, gch_open, eg_open = _gains(prob, *rms["open"], c0.test_rmse_open)
    open_loop = {"gain": g_open, "effect_gain": eg_open, "gain_channels": gch_open,
                 "nominal_rmse": rms["open"][0],
                 "extended_rmse": rms["open"][1], "restarted": rms["restarted"]}
    return gain, gain_ch, effect_gain, open_loop


def _candidate_names(chans, scenario, effects):
    if effects is None:
        return [e.name for e in observable_effects(chans, scenario)]
    return [get_effect(e).name for e in effects]


def _say_candidate(say, c: Candidate) -> None:
    say(f"  {c.effect}: " + ", ".join(f"{k} = {v:.4g}" for k, v in c.params.items())
        + f"; K x{c.bulk_scale:.4f}; validation BIC {c.criterion:.1f} (none at its "
        f"nuisances {c.none_alike:.1f}); {c.nfev} simulations, {c.seconds:.1f} s")


def _search(prob, pool, max_nfev, horizons, dt, say, names, pairs, scenario):
    """`none`, singles, pairs; the noise model; every candidate judged."""
    c0, held = _calibrate_none(prob, max_nfev, horizons, dt, say, pool)
    singles = fit_singles(prob, c0, names, max_nfev, horizons, pool) if names else []
    noise_p = _noise_from_best(prob, [c0] + singles, dt)
    for c in [c0] + singles:
        c.criterion = criterion(c, noise_p)        # preliminary: picks the pairs
    doubles, rejected = fit_pairs(prob, singles, max_nfev, horizons, pool, scenario) \
        if pairs and len(singles) > 1 else ([], [])
    noise_m = _noise_from_best(prob, [c0] + singles + doubles, dt)
    for c in [c0] + singles + doubles:
        judge(c, noise_m, prob, noise_m.inflation())
    if doubles:
        # the equivalent-leak swap of a winning pair, fitted so that it can
        # be named or listed as equivalent (judged with the same noise model)
        best = select(c0, singles, doubles, scenario)[0]
        swaps, rej = fit_swaps(prob, best, {c.effects for c in doubles}, max_nfev, horizons,
                               pool, scenario)
        rejected = rejected + rej
        for c in swaps:
            judge(c, noise_m, prob, noise_m.inflation())
        doubles = doubles + swaps
    for c in singles + doubles:
        _say_candidate(say, c)
    return c0, held, singles, doubles, noise_m, rejected


def diagnose(ds: Dataset, model: Model, *, decimate: int | None = None,
             effects: list[str] | None = None, max_nfev: int = 12, progress=None,
             pairs: bool = True, workers: int | None = None) -> Diagnosis:
    """Run the whole diagnosis on a dataset (see the module docstring)."""
    t_start = time.perf_counter()
    say = progress or (lambda msg: None)
    workers = available_cores() if workers is None else max(1, int(workers))
    m0 = model          # replay applies the sidecar's load and oil temperature
    chans, noise, scenario, dt, dec, n_train, n_val = _setup(ds, m0, decimate)
    active = [nu for nu in NUISANCES if scenario in nu.scenarios]
    prob = FitProblem(ds, m0, chans, [noise[c] for c in chans], n_train, n_val, dec,
                      active, white_noise_model(len(chans)))
    horizons = sorted({max(20 * dec, int(round(n_train * f))) for f in HORIZONS})
    say(f"replaying the nominal model ({ds.t.size} samples, {ds.t[-1] - ds.t[0]:.2f} s, "
        f"channels {', '.join(chans)}); {workers} worker process(es)")
    zero = np.zeros(len(chans))
    sim_nom, shot_nom, _ = forecast(prob, m0, zero)
    table, conc = residual_map(ds, sim_nom, chans, noise)
    say("fitting none (calibration nuisances only)")
    pool = Workers(prob, workers)
    try:
        c0, held, singles, doubles, noise_m, rejected = _search(
            prob, pool, max_nfev, horizons, dt, say,
            _candidate_names(chans, scenario, effects), pairs, scenario)
    finally:
        pool.close()
    best, equivalent, ref = select(c0, singles, doubles, scenario)
    ext = extended_model(model, best.effects, best.params, 1.0, best.scales, best.offsets)
    gain, gain_ch, effect_gain, open_loop = _test_gains(prob, m0, ext, c0, sim_nom, shot_nom)
    nominal_rmse, extended_rmse = open_loop.pop("restarted")
    ranking = sorted([c0] + singles + doubles, key=lambda c: c.criterion)
    secs = time.perf_counter() - t_start
    say(f"done: cause {cause_name(best.effects)} in {secs:.1f} s")
    return Diagnosis(cause_name(best.effects), scenario, chans, noise, best, ranking,
                     equivalent, nominal_rmse, extended_rmse, gain, gain_ch, effect_gain,
                     table, conc, float(ds.t[n_train]), float(ds.t[n_val]), secs, ext,
                     held, noise_m.as_json(chans), workers, rejected, open_loop)


from hydrobiped.ident.report import format_report  # noqa: E402  (re-export)
