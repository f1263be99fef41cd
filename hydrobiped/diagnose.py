"""Diagnose: from measured data to the named cause, the extended model and the
measured gain (issue 6).

Procedure (:func:`diagnose`):

1. **Residual map.**  Replay the nominal model with the dataset's inputs;
   per channel RMS and max residual, and where the squared residual
   concentrates (after pump reversals, at standstill, at high pressure, late
   in the record / at high frequency) as a concentration factor = share of
   the residual energy / share of the time.
2. **Noise level** per channel, estimated from the data itself: the robust
   (MAD) standard deviation of the second difference, / sqrt(6), which is
   the white-noise level for signals smooth at the sample rate.  Residuals
   are divided by it so that MPa, deg and rpm channels combine into one
   likelihood (floors: 1e-3 MPa, 1e-3 deg, 0.1 rpm).
3. **Split.**  Training = the first 2/3 of the record, held-out = the last
   1/3 (a forecast: the fit never sees it).  Residuals are decimated to every
   ``decimate``-th sample (5 at 1 kHz) for the fit; the held-out score uses
   the same decimation.
4. **Nuisance.**  Every candidate, ``none`` included, is fitted together with
   one nuisance parameter, a scale on the oil bulk modulus K (bounded
   0.5..2, fitted in log).  The nominal model's K is a rough, identified
   value (SPEC 1); without the nuisance a 5 % K error shows up as an
   "effect" (entrained air or motor lag absorb it).  K is reported under
   ``nuisance`` and written to the extended model.
5. **Candidates.**  Each catalog effect the dataset can observe
   (:func:`hydrobiped.effects.observable_effects`, by the columns present and
   the scenario inferred from the valve commands: valves shut -> only pump
   leakage, entrained air, motor lag).  A cheap 1-D pre-scan of the effect's
   main parameter over its plausible range (5 log-spaced values, K at the
   ``none`` fit, on the first horizon) picks the start; where the scan has
   two separated minima both are used as starts.  Then
   ``scipy.optimize.least_squares`` (trf, bounds, log-parameters, forward
   differences, at most ``max_nfev`` evaluations per stage) fits effect + K
   over a *growing horizon*: the first 1/4 of the training part, then 1/2,
   then all of it, each stage starting from the last.  The simulation error
   of this lightly damped, open-loop bench over many seconds is sharply
   non-convex (a 10 % parameter error moves the late trajectory by tens of
   noise levels) while over ~2 s it is smooth; one long-horizon fit from a
   rough start lands in a wrong valley.  Nested models: a fit that ends
   worse than ``none`` is restarted from the effect switched off, and
   ``none`` is refitted from the best candidate's K when that candidate
   reached a lower training cost (so a switched-off effect never beats
   ``none`` by a better-converged nuisance).
6. **Score.**  Simulate the whole record with the fit; held-out normalised
   residual sum of squares RSS_h over n_h values; criterion = held-out BIC
   ``n_h ln(RSS_h / n_h) + k ln(n_h)`` (k = fitted parameters incl. K).
   The best effect is named only when its criterion beats ``none`` by more
   than ``DELTA_BIC`` = 10 (strong evidence, Kass & Raftery): on data the
   nominal model explains within its noise, a spurious effect gains only
   what fitting noise gives (about chi^2_1, a few units), below that margin.
   ``none`` is also scored at every candidate's fitted K (the effect
   switched off): the held-out forecast of the open-loop bench is so
   sensitive that K values 1e-4 apart score tens of BIC units apart, and a
   switched-off effect must not win by that jitter.
7. **Equivalence.**  Other effects whose criterion is within ``DELTA_BIC``
   of the named one are reported as equivalent explanations (SPEC 4: pump
   and piston leak with valves open).
8. **Uncertainty** from the training Jacobian at the optimum:
   cov = s^2 (J^T J)^-1 with s^2 = RSS / (m - k), mapped to SI by the delta
   method (log parameters: sigma_v = v sigma_x).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .dataset import Dataset
from .effects import (EFFECT_NAMES, Effect, apply_effect, get_effect,
                      observable_effects)
from .params import Model
from .replay import model_for_dataset, replay

__all__ = ["CHANNELS", "diagnose", "Diagnosis", "Candidate", "noise_level",
           "infer_scenario", "DELTA_BIC", "residual_map", "extended_model"]

# measured channel -> (trace attribute, factor to the file unit, noise floor)
CHANNELS = {
    "p_a_mpa": ("p_a", 1e-6, 1e-3),
    "p_b_mpa": ("p_b", 1e-6, 1e-3),
    "p_cap_mpa": ("p_c", 1e-6, 1e-3),
    "p_rod_mpa": ("p_r", 1e-6, 1e-3),
    "joint_deg": ("theta", 180.0 / math.pi, 1e-3),
    "pump_speed_rpm": ("n", 1.0, 0.1),
}
DELTA_BIC = 10.0
FINAL_TOL = 1e-6               # ftol/xtol on the last horizon (the forecast is sensitive)
HORIZONS = (0.25, 0.5, 1.0)     # fractions of the training part (growing-horizon fit)
K_BOUNDS = (0.5, 2.0)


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


def _sim_columns(tr, chans) -> np.ndarray:
    out = np.empty((tr.t.size, len(chans)))
    for j, c in enumerate(chans):
        attr, fac, _ = CHANNELS[c]
        out[:, j] = getattr(tr, attr) * fac
    return out


@dataclass
class Candidate:
    effect: str                     # effect name or "none"
    params: dict[str, float] = field(default_factory=dict)       # SI
    uncertainty: dict[str, float] = field(default_factory=dict)  # 1-sigma, SI
    bulk_scale: float = 1.0
    bulk_scale_sigma: float = float("nan")
    k: int = 1
    train_rss: float = float("nan")
    heldout_rss: float = float("nan")
    n_heldout: int = 0
    criterion: float = float("nan")
    heldout_rmse: float = float("nan")                          # normalised
    heldout_rmse_channels: dict[str, float] = field(default_factory=dict)
    nfev: int = 0
    seconds: float = 0.0

    def as_dict(self) -> dict:
        return {"effect": self.effect, "heldout_rmse": self.heldout_rmse,
                "criterion": self.criterion, "parameters": dict(self.params),
                "uncertainty": dict(self.uncertainty),
                "bulk_modulus_scale": self.bulk_scale,
                "heldout_rmse_channels": dict(self.heldout_rmse_channels),
                "n_parameters": self.k, "simulations": self.nfev,
                "seconds": round(self.seconds, 2)}


@dataclass
class Diagnosis:
    cause: str
    scenario: str
    channels: list[str]
    noise: dict[str, float]
    best: Candidate
    ranking: list[Candidate]
    equivalent: list[Candidate]
    nominal_rmse: dict[str, float]        # held-out, file units
    extended_rmse: dict[str, float]       # held-out, file units
    gain: float                           # overall, noise-normalised RMS
    gain_channels: dict[str, float]
    residual_table: list[dict]            # whole record, nominal model
    concentration: list[dict]
    split_time: float
    seconds: float
    model: Model                          # extended model (nuisance included)

    def as_json(self) -> dict:
        b = self.best
        return {
            "cause": self.cause,
            "parameters": dict(b.params) if self.cause != "none" else {},
            "uncertainty": dict(b.uncertainty) if self.cause != "none" else {},
            "nominal_rmse": self.nominal_rmse,
            "extended_rmse": self.extended_rmse,
            "gain": self.gain,
            "gain_channels": self.gain_channels,
            "ranking": [{"effect": c.effect, "heldout_rmse": c.heldout_rmse,
                         "criterion": c.criterion, "parameters": c.params}
                        for c in self.ranking],
            "equivalent": [{"effect": c.effect, "parameters": c.params,
                            "uncertainty": c.uncertainty, "criterion": c.criterion}
                           for c in self.equivalent],
            "nuisance": {"bulk_modulus_scale": b.bulk_scale,
                         "bulk_modulus_scale_sigma": b.bulk_scale_sigma,
                         "bulk_modulus_mpa": self.model.oil.bulk_modulus / 1e6},
            "scenario": self.scenario,
            "channels": self.channels,
            "noise": self.noise,
            "split_time_s": self.split_time,
            "residuals": self.residual_table,
            "concentration": self.concentration,
            "heldout_rmse_unit": "noise-normalised (ranking); file units per channel "
                                 "(nominal_rmse, extended_rmse)",
            "seconds": round(self.seconds, 2),
        }


def extended_model(model: Model, effect: str, params: dict[str, float],
                   bulk_scale: float) -> Model:
    """The model with the effect's fitted parameters and the nuisance K."""
    m = model.replace(**{"oil.bulk_modulus": model.oil.bulk_modulus * bulk_scale})
    if effect != "none":
        m = apply_effect(m, effect, params)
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
    pcols = [c for c in ("p_a_mpa", "p_b_mpa", "p_cap_mpa", "p_rod_mpa") if c in ds.columns]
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


class _Problem:
    """Residuals of a candidate on the training window (normalised)."""

    def __init__(self, ds: Dataset, model: Model, chans, noise, n_train: int,
                 decimate: int, progress):
        self.model = model
        self.chans = chans
        self.sig = np.array([noise[c] for c in chans])
        self.ds = ds
        self.n_train = n_train
        self.train = ds.slice(0, n_train)
        self.n_fit = n_train
        self.dec = decimate
        self.meas = np.column_stack([ds.columns[c] for c in chans])
        self.progress = progress
        self.nsim = 0

    def _model(self, effect: Effect | None, x: np.ndarray) -> Model:
        scale = math.exp(x[0])
        vals = {}
        if effect is not None:
            for p, xi in zip(effect.params, x[1:]):
                vals[p.name] = p.scale * (math.exp(xi) if p.log else xi)
        return extended_model(self.model, effect.name if effect else "none", vals, scale)

    def sim(self, m: Model, ds: Dataset) -> np.ndarray:
        self.nsim += 1
        tr = replay(ds, m)
        return _sim_columns(tr, self.chans)

    def set_horizon(self, n: int) -> None:
        """Fit on the first ``n`` samples (n <= n_train)."""
        self.n_fit = min(int(n), self.n_train)
        self.train = self.ds.slice(0, self.n_fit)

    def train_resid(self, effect, x) -> np.ndarray:
        n = self.n_fit
        try:
            s = self.sim(self._model(effect, x), self.train)
        except (ValueError, ZeroDivisionError, OverflowError):
            s = np.full((n, len(self.chans)), 1e3)
        r = (s - self.meas[:n]) / self.sig
        r = r[::self.dec].ravel()
        bad = ~np.isfinite(r)
        if bad.any():
            r[bad] = 1e3
        return r

    def full(self, effect, x) -> np.ndarray:
        return self.sim(self._model(effect, x), self.ds)


def _to_x(effect: Effect | None, bulk_scale: float, vals: dict) -> np.ndarray:
    x = [math.log(bulk_scale)]
    if effect is not None:
        for p in effect.params:
            v = vals[p.name]
            x.append(math.log(max(v, p.lo) / p.scale) if p.log else v / p.scale)
    return np.array(x)


def _bounds(effect: Effect | None):
    lo = [math.log(K_BOUNDS[0])]
    hi = [math.log(K_BOUNDS[1])]
    if effect is not None:
        for p in effect.params:
            if p.log:
                lo.append(math.log(p.lo / p.scale))
                hi.append(math.log(p.hi / p.scale))
            else:
                lo.append(p.lo / p.scale)
                hi.append(p.hi / p.scale)
    return np.array(lo), np.array(hi)


def _lsq(prob: _Problem, effect, x0, lo, hi, max_nfev, tol=1e-4):
    x0 = np.clip(np.asarray(x0, float), lo + 1e-9, hi - 1e-9)
    return least_squares(lambda x: prob.train_resid(effect, x), x0, bounds=(lo, hi),
                         method="trf", x_scale=1.0, diff_step=1e-2, max_nfev=max_nfev,
                         ftol=tol, xtol=tol, gtol=1e-10)


def _fit(prob: _Problem, effect: Effect | None, starts, max_nfev: int, horizons):
    """Growing-horizon fit: the simulation error of this lightly damped bench
    over many seconds is sharply non-convex in the parameters (a 10 %
    parameter error shifts the late trajectory by many noise levels), while
    over ~2 s it is smooth and convex.  Each start is fitted on the first
    horizon, the best is refined on the next, up to the whole training part.
    Returns the result on the last horizon."""
    lo, hi = _bounds(effect)
    prob.set_horizon(horizons[0])
    best = None
    for x0 in starts:
        res = _lsq(prob, effect, x0, lo, hi, max_nfev)
        if best is None or res.cost < best.cost:
            best = res
    for h in horizons[1:]:
        prob.set_horizon(h)
        best = _lsq(prob, effect, best.x, lo, hi, max_nfev,
                    FINAL_TOL if h == horizons[-1] else 1e-4)
    return best


def _uncertainty(res, effect: Effect | None):
    J = res.jac
    m, k = J.shape
    rss = 2.0 * res.cost
    s2 = rss / max(m - k, 1)
    try:
        cov = s2 * np.linalg.pinv(J.T @ J)
        sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        sd = np.full(k, np.nan)
    x = res.x
    k_scale = math.exp(x[0])
    out = {}
    vals = {}
    if effect is not None:
        for i, p in enumerate(effect.params, start=1):
            v = p.scale * (math.exp(x[i]) if p.log else x[i])
            vals[p.name] = v
            out[p.name] = float(v * sd[i] if p.log else p.scale * sd[i])
    return vals, out, k_scale, float(k_scale * sd[0])


def diagnose(ds: Dataset, model: Model, *, train_fraction: float = 2.0 / 3.0,
             decimate: int | None = None, effects: list[str] | None = None,
             max_nfev: int = 12, progress=None) -> Diagnosis:
    """Run the whole diagnosis on a dataset (see the module docstring)."""
    t_start = time.perf_counter()
    say = progress or (lambda msg: None)
    m0 = model_for_dataset(model, ds)
    chans = [c for c in CHANNELS if c in ds.columns]
    noise = {c: noise_level(ds.columns[c], CHANNELS[c][2]) for c in chans}
    scenario = infer_scenario(ds)
    nt = ds.t.size
    dt = float(np.median(np.diff(ds.t)))
    if decimate is None:
        decimate = max(1, int(round(5e-3 / dt)))
    n_train = int(round(nt * train_fraction))
    if n_train < 20 or nt - n_train < 10:
        from .dataset import DataError
        raise DataError(f"{ds.path}: too few samples to diagnose ({nt})")
    prob = _Problem(ds, m0, chans, noise, n_train, decimate, progress)
    horizons = sorted({max(20, int(round(n_train * f))) for f in HORIZONS})
    meas = prob.meas
    sig = prob.sig
    ho = slice(n_train, nt)

    def heldout(sim):
        r = (sim[ho] - meas[ho]) / sig
        r = r[::decimate]
        per = {c: float(np.sqrt(np.mean(((sim[ho, j] - meas[ho, j])) ** 2)))
               for j, c in enumerate(chans)}
        return float(np.sum(r * r)), r.size, per

    # 1. nominal replay
    say(f"replaying the nominal model ({nt} samples, {ds.t[-1] - ds.t[0]:.2f} s, "
        f"channels {', '.join(chans)})")
    sim_nom = prob.sim(m0, ds)
    table, conc = residual_map(ds, sim_nom, chans, noise)
    _, _, nominal_rmse = heldout(sim_nom)

    if effects is None:
        cands = observable_effects(chans, scenario)
    else:
        cands = [get_effect(e) for e in effects]
    candidates: list[Candidate] = []

    def score(c: Candidate, effect, x):
        sim = prob.full(effect, x)
        rss, nh, per = heldout(sim)
        c.heldout_rss, c.n_heldout = rss, nh
        c.heldout_rmse = math.sqrt(rss / nh)
        c.heldout_rmse_channels = per
        c.criterion = nh * math.log(max(rss, 1e-300) / nh) + c.k * math.log(nh)

    # 2. none (+ nuisance)
    t0 = time.perf_counter()
    n0 = prob.nsim
    say("fitting none (bulk modulus scale only)")
    res0 = _fit(prob, None, [np.zeros(1)], max_nfev, horizons)
    _, _, ks, ks_sd = _uncertainty(res0, None)
    c0 = Candidate("none", {}, {}, ks, ks_sd, 1, 2 * res0.cost)
    score(c0, None, res0.x)
    c0.nfev, c0.seconds = prob.nsim - n0, time.perf_counter() - t0
    candidates.append(c0)
    say(f"  none: K scale {ks:.4f}, held-out rms {c0.heldout_rmse:.3g} (noise units), "
        f"{c0.seconds:.1f} s")

    # 3. each observable effect
    for e in cands:
        t0 = time.perf_counter()
        n0 = prob.nsim
        p = e.primary
        lo_p, hi_p = p.plausible
        grid = np.geomspace(max(lo_p / 3.0, p.lo * 10), min(hi_p * 3.0, p.hi / 10), 5)
        costs = []
        prob.set_horizon(horizons[0])
        for v in grid:
            vals = {q.name: (v if q is p else (q.plausible[0] + 1e-3 * q.scale))
                    for q in e.params}
            x = _to_x(e, ks, vals)
            r = prob.train_resid(e, x)
            costs.append(float(r @ r))
        costs = np.array(costs)
        order = np.argsort(costs)
        starts_v = [grid[order[0]]]
        # a second, separated local minimum of the scan
        locmin = [i for i in range(len(grid))
                  if (i == 0 or costs[i] < costs[i - 1]) and
                  (i == len(grid) - 1 or costs[i] < costs[i + 1])]
        for i in locmin:
            if abs(i - order[0]) > 1 and grid[i] not in starts_v:
                starts_v.append(grid[i])
                break
        starts = []
        for v in starts_v:
            vals = {q.name: (v if q is p else (q.plausible[0] + 1e-3 * q.scale))
                    for q in e.params}
            starts.append(_to_x(e, ks, vals))
        say(f"fitting {e.name}: scan {p.name} in {grid[0]:.3g}..{grid[-1]:.3g} {p.unit} "
            f"-> start {', '.join(f'{v:.3g}' for v in starts_v)}")
        res = _fit(prob, e, starts, max_nfev, horizons)
        if res.cost > res0.cost:
            # nested models: the effect at (almost) zero reproduces `none`;
            # a fit that ends worse than that sat in a local minimum.
            lo, hi = _bounds(e)
            xn = np.concatenate([res0.x, [lo[i] if q.log else 0.0
                                          for i, q in enumerate(e.params, start=1)]])
            say(f"  {e.name}: fit worse than none ({2 * res.cost:.4g} > "
                f"{2 * res0.cost:.4g}), restarting from the effect switched off")
            res2 = _lsq(prob, e, xn, lo, hi, max_nfev, FINAL_TOL)
            if res2.cost < res.cost:
                res = res2
        vals, unc, ks_e, ks_e_sd = _uncertainty(res, e)
        c = Candidate(e.name, vals, unc, ks_e, ks_e_sd, 1 + len(e.params), 2 * res.cost)
        score(c, e, res.x)
        c.nfev, c.seconds = prob.nsim - n0, time.perf_counter() - t0
        candidates.append(c)
        say(f"  {e.name}: " + ", ".join(f"{k} = {v:.4g}" for k, v in vals.items())
            + f", K scale {ks_e:.4f}, held-out rms {c.heldout_rmse:.3g}, "
            f"{c.nfev} simulations, {c.seconds:.1f} s")

    # `none` is nested in every candidate: when a candidate's fit reached a
    # lower training cost with its own K, `none` may have stopped short;
    # refit it from the best such K so that it is not beaten by a switched-off
    # effect with a better-converged nuisance.
    better = [c for c in candidates[1:] if c.train_rss < c0.train_rss]
    if better:
        cb = min(better, key=lambda c: c.train_rss)
        prob.set_horizon(n_train)
        lo0, hi0 = _bounds(None)
        r1 = _lsq(prob, None, [math.log(cb.bulk_scale)], lo0, hi0, max_nfev, FINAL_TOL)
        if r1.cost < res0.cost:
            t0 = time.perf_counter()
            n0 = prob.nsim
            _, _, ks1, ks1_sd = _uncertainty(r1, None)
            c0n = Candidate("none", {}, {}, ks1, ks1_sd, 1, 2 * r1.cost)
            score(c0n, None, r1.x)
            c0n.nfev = c0.nfev + prob.nsim - n0
            c0n.seconds = c0.seconds + time.perf_counter() - t0
            say(f"  none refitted from K x{cb.bulk_scale:.4f} ({cb.effect}): K scale "
                f"{ks1:.4f}, held-out rms {c0n.heldout_rmse:.3g}")
            candidates[0] = c0 = c0n
            res0 = r1

    # Switched-off check: each effect's fit also carries its own K.  The
    # held-out forecast of this bench is so sensitive that K values 1e-4
    # apart score tens of BIC units apart, so an effect must beat `none` at
    # its *own* K too: score `none` at every candidate's K (one simulation
    # each) and keep the best of those as the `none` reference.
    for c in candidates[1:]:
        cn = Candidate("none", {}, {}, c.bulk_scale, c.bulk_scale_sigma, 1, float("nan"))
        score(cn, None, np.array([math.log(c.bulk_scale)]))
        if cn.criterion < c0.criterion:
            cn.nfev, cn.seconds = c0.nfev + 1, c0.seconds
            cn.train_rss = c0.train_rss
            say(f"  none at the K of {c.effect} (x{c.bulk_scale:.5f}) scores better: "
                f"held-out rms {cn.heldout_rmse:.3g}")
            candidates[0] = c0 = cn

    ranking = sorted(candidates, key=lambda c: c.criterion)
    best_eff = next((c for c in ranking if c.effect != "none"), None)
    if best_eff is not None and best_eff.criterion < c0.criterion - DELTA_BIC:
        best = best_eff
    else:
        best = c0
    equivalent = []
    if best is not c0:
        equivalent = [c for c in ranking if c is not best and c.effect != "none"
                      and c.criterion < best.criterion + DELTA_BIC]
    ext = extended_model(model, best.effect, best.params, best.bulk_scale)
    sim_ext = prob.sim(model_for_dataset(ext, ds), ds)
    _, _, extended_rmse = heldout(sim_ext)
    r_nom = ((sim_nom[ho] - meas[ho]) / sig)[::decimate]
    r_ext = ((sim_ext[ho] - meas[ho]) / sig)[::decimate]
    gain = 1.0 - math.sqrt(float(np.sum(r_ext ** 2)) / max(float(np.sum(r_nom ** 2)), 1e-300))
    gain_ch = {c: (1.0 - extended_rmse[c] / nominal_rmse[c]) if nominal_rmse[c] > 0 else 0.0
               for c in chans}
    secs = time.perf_counter() - t_start
    say(f"done: {prob.nsim} simulations in {secs:.1f} s")
    return Diagnosis(best.effect, scenario, chans, noise, best, ranking, equivalent,
                     nominal_rmse, extended_rmse, gain, gain_ch, table, conc,
                     float(ds.t[n_train]), secs, ext)


def format_report(d: Diagnosis) -> str:
    """Human-readable report (the CLI's default output)."""
    L = []
    L.append(f"scenario (from the valve commands): {d.scenario}; held-out part from "
             f"t = {d.split_time:.2f} s")
    L.append("")
    L.append("1. what the nominal model gets wrong (whole record)")
    L.append(f"   {'channel':<16}{'RMS':>10}{'max':>10}{'noise':>10}")
    for r in d.residual_table:
        L.append(f"   {r['channel']:<16}{r['rms']:>10.4g}{r['max']:>10.4g}{r['noise']:>10.3g}")
    conc = sorted(d.concentration, key=lambda c: -c["factor"])
    L.append("   residual concentrates: " + "; ".join(
        f"{c['where']} x{c['factor']:.1f} ({100 * c['residual_share']:.0f} % of the "
        f"residual in {100 * c['time_share']:.0f} %)" for c in conc[:3] if c["factor"] > 1.2)
        if any(c["factor"] > 1.2 for c in conc) else "   residual spread evenly")
    L.append("")
    L.append("2. cause: ranking by held-out BIC (residuals in noise units)")
    L.append(f"   {'effect':<20}{'held-out rms':>14}{'BIC':>12}  parameters")
    for c in d.ranking:
        ps = ", ".join(f"{k} = {v:.4g} ± {c.uncertainty.get(k, float('nan')):.2g}"
                       for k, v in c.params.items())
        L.append(f"   {c.effect:<20}{c.heldout_rmse:>14.4g}{c.criterion:>12.1f}  {ps}"
                 f"{'; ' if ps else ''}K x{c.bulk_scale:.4f}")
    L.append(f"   => cause: {d.cause}")
    if d.cause != "none":
        eff = get_effect(d.cause)
        for p in eff.params:
            L.append(f"      {p.name} = {d.best.params[p.name]:.4g} ± "
                     f"{d.best.uncertainty[p.name]:.2g} {p.unit}")
    L.append(f"      nuisance: bulk modulus x{d.best.bulk_scale:.4f} ± "
             f"{d.best.bulk_scale_sigma:.2g} ({d.model.oil.bulk_modulus / 1e6:.2f} MPa)")
    if d.equivalent:
        L.append("      equivalent explanation(s): " + "; ".join(
            c.effect + " (" + ", ".join(f"{k} = {v:.4g}" for k, v in c.params.items())
            + f", BIC {c.criterion - d.best.criterion:+.1f})" for c in d.equivalent))
    L.append("")
    L.append("4. gain on the held-out part (RMS, file units)")
    L.append(f"   {'channel':<16}{'nominal':>10}{'extended':>10}{'reduction':>11}")
    for c in d.channels:
        L.append(f"   {c:<16}{d.nominal_rmse[c]:>10.4g}{d.extended_rmse[c]:>10.4g}"
                 f"{100 * d.gain_channels[c]:>10.1f}%")
    L.append(f"   overall (noise-normalised): {100 * d.gain:.1f} % reduction")
    L.append(f"   ({d.seconds:.1f} s)")
    return "\n".join(L)


def effect_names() -> tuple[str, ...]:
    return EFFECT_NAMES
