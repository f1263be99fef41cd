"""One candidate of a diagnosis: the fitting problem and its solution.

A candidate is ``none``, one catalog effect or a pair of them, always fitted
together with the calibration nuisances (:mod:`hydrobiped.ident.calibration`).
The search vector is ``[log factor of each active rig constant, effect
parameters (log where the catalog says so)]``; the residual is the measured
minus simulated channels on the fitted window, pressure offsets profiled out,
normalised by each channel's noise level, decimated, whitened by the noise
model (:mod:`hydrobiped.ident.noise_model`), followed by one prior row per rig
constant (``log factor / prior sd``).

Windows: training ``[0, n_train)`` (the fit), validation ``[n_train,
n_val)`` (chooses the winner), test ``[n_val, n)`` (reports the gain; never
used for any choice).  Every candidate is simulated over the whole record
from its fit; offsets come from the training window.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from hydrobiped.hydraulics.circuit import NZ, with_integrator
from hydrobiped.hydraulics.openloop import simulate
from hydrobiped.ident.calibration import NUISANCES, apply_nuisances, profile_offsets
from hydrobiped.ident.dataset import Dataset
from hydrobiped.ident.effects import apply_effect, get_effect
from hydrobiped.ident.noise_model import NoiseModel
from hydrobiped.params import Model
from hydrobiped.ident.replay import model_for_dataset, replay
import hydrobiped.ident.shooting as shooting
from hydrobiped.ident.shooting import restart_state, windows
from hydrobiped.runlog import COLUMN, OFFSET_FIELDS

__all__ = ["CHANNELS", "FitProblem", "Candidate", "fit", "score", "criterion", "judge", "cause_name", "resid_task",
           "FINAL_TOL", "final_lsq", "forecast", "white", "SHOOT"]

# measured channel -> (trace attribute, factor to the file unit, noise floor)
CHANNELS = {
    c: (COLUMN[c].trace, COLUMN[c].scale, floor)
    for c, floor in (("p_a_mpa", 1e-3), ("p_b_mpa", 1e-3), ("p_cap_mpa", 1e-3),
                     ("p_rod_mpa", 1e-3), ("joint_deg", 1e-3), ("pump_speed_rpm", 0.1))
}
OFFSET_ATTR = OFFSET_FIELDS
FINAL_TOL = 1e-6
DIFF_STEP = 1e-2
BROYDEN_REFRESH = 3     # forward-difference Jacobian every 3rd accepted step
FINAL_REFRESH = 3       # the same on the last horizon (0: forward differences every step)
# The cheaper forward model (the implicit TR-BDF2 scheme, 1 ms sub-steps, about
# 2.6x cheaper than the explicit 25 us one) where only a search direction or a
# start is needed: the forward-difference Jacobian columns (JAC_CHEAP) and the
# start scans and shorter horizons (COARSE_CHEAP).  Every residual a step is
# accepted on, every score and the criterion use the model's own integrator.
# Accuracy against the explicit scheme: docs/diagnosis.md, Speed.
# The held-out parts (validation: the criterion; test: the gain) are scored on
# a forecast restarted from the measurements at the start of every window of
# about shooting.WINDOW_S (multiple shooting, :mod:`hydrobiped.ident.shooting`);
# False: one open-loop simulation of the whole record (the former criterion).
SHOOT = True
JAC_CHEAP = False       # measured: 22 % less CPU, but capped fits converge less (docs/diagnosis.md)
COARSE_CHEAP = True


def cause_name(effects) -> str:
    """``none``, an effect name, or names joined by ``+`` alphabetically."""
    return "+".join(sorted(effects)) if effects else "none"


def sim_columns(tr, chans, model: Model) -> np.ndarray:
    """Simulated channels in file units, plus the model's calibrated offsets."""
    out = np.empty((tr.t.size, len(chans)))
    cal = model.calibration
    for j, c in enumerate(chans):
        attr, fac, _ = CHANNELS[c]
        off = getattr(cal, OFFSET_ATTR[c]) if c in OFFSET_ATTR else 0.0
        out[:, j] = (getattr(tr, attr) + off) * fac
    return out


@dataclass
class Candidate:
    effects: tuple[str, ...]
    x: np.ndarray = None
    params: dict[str, float] = field(default_factory=dict)       # SI, all effects
    uncertainty: dict[str, float] = field(default_factory=dict)  # 1-sigma, SI
    scales: dict[str, float] = field(default_factory=dict)       # rig constants
    scale_sd: dict[str, float] = field(default_factory=dict)
    offsets: dict[str, float] = field(default_factory=dict)      # MPa
    offset_sd: dict[str, float] = field(default_factory=dict)
    k: int = 0
    train_rss: float = float("nan")
    criterion: float = float("nan")         # validation BIC (whitened)
    val_rss: float = float("nan")
    n_val: int = 0
    test_rss: float = float("nan")
    train_white_rss: float = float("nan")   # training residual, whitened (leak equivalence)
    n_train_white: int = 0
    test_rmse_open: dict[str, float] = field(default_factory=dict)       # open loop, file units
    heldout_rmse: float = float("nan")      # validation, whitened noise units
    test_rmse_channels: dict[str, float] = field(default_factory=dict)   # file units
    none_alike: float = float("nan")        # `none` criterion at this fit's nuisances
    sub_alike: dict = field(default_factory=dict)   # each single at a pair's values
    alike: dict = field(default_factory=dict)       # their validation residuals
    alike_k: dict = field(default_factory=dict)     # and parameter counts
    r_train: np.ndarray = None
    info_sd: np.ndarray = None      # nuisance sd (log) at unit noise variance
    r_val: np.ndarray = None
    r_test: np.ndarray = None
    nfev: int = 0
    seconds: float = 0.0

    @property
    def effect(self) -> str:
        return cause_name(self.effects)

    @property
    def bulk_scale(self) -> float:
        return self.scales.get("bulk_modulus", 1.0)

    def as_dict(self) -> dict:
        return {"effect": self.effect, "causes": sorted(self.effects),
                "heldout_rmse": self.heldout_rmse, "criterion": self.criterion,
                "parameters": dict(self.params), "uncertainty": dict(self.uncertainty),
                "nuisance_scales": dict(self.scales), "n_parameters": self.k,
                "simulations": self.nfev, "seconds": round(self.seconds, 2)}


class FitProblem:
    """Residuals of candidates on a dataset (see the module docstring)."""

    def __init__(self, ds: Dataset, model: Model, chans, sig, n_train: int, n_val: int,
                 decimate: int, active, noise: NoiseModel):
        self.ds, self.model, self.chans = ds, model, list(chans)
        self.sig = np.asarray(sig, float)
        self.n_train, self.n_val, self.dec = n_train, n_val, decimate
        self.active = list(active)            # Nuisance objects fitted
        self.noise = noise
        self.meas = np.column_stack([ds.columns[c] for c in chans])
        self.pidx = [j for j, c in enumerate(chans) if c in OFFSET_ATTR]
        self.nsim = 0
        self.cheap = False                    # simulate with the cheaper scheme
        nt = self.meas.shape[0]
        self.dt = dt = float(np.median(np.diff(ds.t)))
        w = int(round(shooting.WINDOW_S / dt))
        self.lookback = int(round(shooting.LOOKBACK_S / dt))
        # windows of the held-out parts; never across the validation / test border
        self.win_val = windows(n_train, n_val, w) if SHOOT else [(n_train, n_val)]
        self.win_test = windows(n_val, nt, w) if SHOOT else [(n_val, nt)]
        self.set_horizon(n_train)

    def set_horizon(self, n: int) -> None:
        self.n_fit = min(int(n), self.n_train)
        self.train = self.ds.slice(0, self.n_fit)

    def layout(self, effects) -> list:
        return [(e, p) for e in (get_effect(n) for n in effects) for p in e.params]

    def model_at(self, effects, x) -> Model:
        na = len(self.active)
        m = apply_nuisances(self.model, {n.name: math.exp(x[i])
                                         for i, n in enumerate(self.active)})
        vals: dict = {}
        for (e, p), xi in zip(self.layout(effects), x[na:]):
            vals.setdefault(e.name, {})[p.name] = p.scale * (math.exp(xi) if p.log else xi)
        for name, v in vals.items():
            m = apply_effect(m, name, v)
        return with_integrator(m, "implicit") if self.cheap else m

    def simulate(self, m: Model, ds: Dataset) -> np.ndarray:
        self.nsim += 1
        return sim_columns(replay(ds, m), self.chans, m)

    def offsets(self, s: np.ndarray, n: int) -> np.ndarray:
        """Profiled pressure offsets (MPa) over the first n samples."""
        o = np.zeros(len(self.chans))
        if self.pidx:
            d = self.meas[:n, self.pidx] - s[:n, self.pidx]
            o[self.pidx] = profile_offsets(d, self.sig[self.pidx] * self.noise.sd[self.pidx])
        return o

    def window(self, s, o, a: int, b: int) -> np.ndarray:
        """Normalised, decimated residual of samples [a, b), (m, k)."""
        return ((s[a:b] + o - self.meas[a:b]) / self.sig)[::self.dec]

    def resid(self, effects, x) -> np.ndarray:
        """Training residual vector (data rows, then prior rows)."""
        n = self.n_fit
        try:
            s = self.simulate(self.model_at(effects, x), self.train)
            r = self.window(s, self.offsets(s, n), 0, n).ravel()
        except (ValueError, ZeroDivisionError, OverflowError):
            r = np.full(((n - 1) // self.dec + 1) * len(self.chans), 1e3)
        r[~np.isfinite(r)] = 1e3
        prior = [x[i] / nu.prior_sd for i, nu in enumerate(self.active)]
        return np.concatenate([r, prior])

    def bounds(self, effects):
        lo = [nu.bounds[0] for nu in self.active]
        hi = [nu.bounds[1] for nu in self.active]
        for _, p in self.layout(effects):
            lo.append(math.log(p.lo / p.scale) if p.log else p.lo / p.scale)
            hi.append(math.log(p.hi / p.scale) if p.log else p.hi / p.scale)
        return np.array(lo), np.array(hi)

    def x_from(self, effects, scales: dict, vals: dict) -> np.ndarray:
        """Search vector from nuisance factors and effect values (SI)."""
        x = [math.log(scales.get(nu.name, 1.0)) for nu in self.active]
        for _, p in self.layout(effects):
            v = vals[p.name]
            x.append(math.log(max(v, p.lo) / p.scale) if p.log else v / p.scale)
        return np.array(x)


def lsq(prob: FitProblem, effects, x0, max_nfev: int, tol: float = 1e-4, jac_map=None,
        refresh: int = 0):
    """Bounded least squares on the current horizon; forward-difference
    Jacobian (step ``DIFF_STEP`` max(1, |x|), reversed at the upper bound)
    whose columns ``jac_map(tasks)`` may evaluate in parallel (same values
    either way)."""
    lo, hi = prob.bounds(effects)
    x0 = np.clip(np.asarray(x0, float), lo + 1e-9, hi - 1e-9)
    fun, jac, state = prob_functions(prob, effects, lo, hi, jac_map, refresh)
    res = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                        diff_step=DIFF_STEP, max_nfev=max_nfev, ftol=tol, xtol=tol,
                        gtol=1e-10)
    # scipy's trf evaluates the Jacobian after every accepted step, the last
    # one included: when that was forward differences at the returned point,
    # it is the one `fill` needs (same steps, same values)
    fd = state.get("fd_x")
    res.jac_fd = res.jac if fd is not None and np.array_equal(fd, res.x) else None
    return res


def prob_functions(prob: FitProblem, effects, lo, hi, jac_map, refresh: int = 0):
    """Residual function and its Jacobian: forward differences at the first
    call and every ``refresh``-th call after it, in between Broyden's rank-one
    update from the last Jacobian point to the current one (one simulation
    per accepted step instead of one per parameter).  ``refresh`` 0: always
    forward differences."""
    last, state = {}, {"n": 0}

    def fun(x):
        r = prob.resid(effects, x)
        last["x"], last["r"] = np.array(x), r
        return r

    if jac_map is None:
        def jac_map(tasks):
            return [resid_task(prob, t) for t in tasks]

    def jac(x):
        f0 = last["r"] if "x" in last and np.array_equal(last["x"], x) else fun(x)
        n = state["n"]
        state["n"] += 1
        if n > 0 and refresh and n % refresh:
            dx = x - state["x"]
            if dx @ dx > 0:
                J = state["J"]
                J = J + np.outer(f0 - state["r"] - J @ dx, dx) / (dx @ dx)
                state.update(J=J, x=np.array(x), r=f0, fd_x=None)
                return J
        J = fd_jacobian(prob, effects, x, f0, hi, jac_map)
        state.update(J=J, x=np.array(x), r=f0, fd_x=np.array(x))
        return J

    return fun, jac, state


def fd_jacobian(prob, effects, x, f0, hi, jac_map) -> np.ndarray:
    """Forward differences, step DIFF_STEP max(1, |x|), reversed at the upper
    bound; columns evaluated by ``jac_map`` (possibly in parallel).  With
    ``JAC_CHEAP`` (or on a coarse stage) the differences are taken of the
    cheaper scheme, its own residual at ``x`` included (one more cheap
    simulation instead of ``f0``)."""
    h = DIFF_STEP * np.maximum(1.0, np.abs(x))
    h = np.where(x + h > hi, -h, h)
    xs = [x + np.eye(x.size)[i] * h[i] for i in range(x.size)]
    cheap = JAC_CHEAP or prob.cheap
    if cheap:
        xs = [np.array(x)] + xs
    rs = jac_map([(tuple(effects), prob.n_fit, xi, cheap) for xi in xs])
    if cheap:
        f0, rs = rs[0], rs[1:]
    return np.column_stack([(r - f0) / hh for r, hh in zip(rs, h)])


def resid_task(prob: FitProblem, args) -> np.ndarray:
    effects, n_fit, x, cheap = args
    prob.set_horizon(n_fit)
    was, prob.cheap = prob.cheap, cheap
    try:
        return prob.resid(effects, x)
    finally:
        prob.cheap = was


def fit(prob: FitProblem, effects, starts, max_nfev: int, horizons, jac_map=None,
        final_refresh: int | None = None, reject=None):
    """Growing-horizon fit: every start on the first horizon, the best one
    refined on each longer horizon up to the whole training window (the
    long-horizon simulation error of the lightly damped bench is sharply
    non-convex, over ~2 s it is smooth).  Broyden-updated Jacobians on the
    shorter horizons; on the last one (:func:`final_lsq`) forward differences
    every ``final_refresh``-th step (default ``FINAL_REFRESH``, 3; ``none``,
    the reference every candidate must beat, uses 0: every step).  Returns
    the last result, or None when ``reject(x)`` is true after the first
    horizon (a hopeless candidate, not fitted further)."""
    prob.set_horizon(horizons[0])
    prob.cheap = COARSE_CHEAP and len(horizons) > 1
    best = None
    for x0 in starts:
        res = lsq(prob, effects, x0, max_nfev, jac_map=jac_map, refresh=BROYDEN_REFRESH)
        if best is None or res.cost < best.cost:
            best = res
    if reject is not None and len(horizons) > 1 and reject(best.x):
        return None
    for h in horizons[1:]:
        prob.set_horizon(h)
        if h == horizons[-1]:
            best = final_lsq(prob, effects, best.x, max_nfev, jac_map, final_refresh)
        else:
            best = lsq(prob, effects, best.x, max_nfev, 1e-4, jac_map, BROYDEN_REFRESH)
    return best


def final_lsq(prob: FitProblem, effects, x0, max_nfev: int, jac_map=None,
              refresh: int | None = None):
    """The fit on the whole training window (the current horizon):
    tolerance ``FINAL_TOL``, forward-difference Jacobians refreshed every
    ``refresh``-th accepted step (default ``FINAL_REFRESH``), Broyden
    updates in between (0: forward differences at every step); the
    residuals by the model's own integrator."""
    prob.cheap = False
    return lsq(prob, effects, x0, max_nfev, FINAL_TOL, jac_map,
               FINAL_REFRESH if refresh is None else refresh)


def _sd(res, s2: float | None = None) -> np.ndarray:
    """1-sigma of the search vector, ``s2 (J^T J)^-1``; ``s2`` defaults to the
    residual variance RSS / (m - k)."""
    J = res.jac_fd
    m, k = J.shape
    s2 = 2.0 * res.cost / max(m - k, 1) if s2 is None else s2
    try:
        return np.sqrt(np.clip(np.diag(s2 * np.linalg.pinv(J.T @ J)), 0.0, None))
    except np.linalg.LinAlgError:
        return np.full(k, np.nan)


def fill(prob: FitProblem, c: Candidate, res) -> Candidate:
    """Values, 1-sigma uncertainties (Jacobian at the optimum, delta method)
    and nuisances of a fitted candidate."""
    if getattr(res, "jac_fd", None) is None:
        _, hi = prob.bounds(c.effects)
        res.jac_fd = fd_jacobian(prob, c.effects, res.x, res.fun, hi,
                                 lambda tasks: [resid_task(prob, t) for t in tasks])
    sd = _sd(res)
    c.x = np.array(res.x)
    na = len(prob.active)
    c.scales = {nu.name: 1.0 for nu in NUISANCES}
    for i, nu in enumerate(prob.active):
        c.scales[nu.name] = math.exp(res.x[i])
        c.scale_sd[nu.name] = float(c.scales[nu.name] * sd[i])
    for i, (_, p) in enumerate(prob.layout(c.effects), start=na):
        v = p.scale * (math.exp(res.x[i]) if p.log else res.x[i])
        c.params[p.name] = float(v)
        c.uncertainty[p.name] = float(v * sd[i] if p.log else p.scale * sd[i])
    c.k = len(res.x) + len(prob.pidx)
    c.train_rss = 2.0 * res.cost
    c.info_sd = _sd(res, 1.0)[:na]
    return c


def forecast(prob: FitProblem, m: Model, offsets=None, validation_only: bool = False):
    """The record simulated open loop from the start (``s_open``) and the
    held-out parts restarted at every window from the observer's state
    (``s_shot``, :mod:`hydrobiped.ident.shooting`; the training part is the
    open-loop one), file units with the model's calibrated offsets;
    ``offsets``: the profiled pressure offsets (default: profiled over the
    training part).  ``validation_only``: only up to the end of the
    validation part (the same values there: everything is causal).
    Returns ``(s_open, s_shot, offsets)``."""
    prob.nsim += 1
    ds = prob.ds.slice(0, prob.n_val) if validation_only else prob.ds
    tr = replay(ds, m)
    s = sim_columns(tr, prob.chans, m)
    o = prob.offsets(s, prob.n_train) if offsets is None else np.asarray(offsets, float)
    shot = s.copy()
    if not SHOOT:
        return s, shot, o
    wins = prob.win_val if validation_only else prob.win_val + prob.win_test
    mds = model_for_dataset(m, prob.ds)
    z_at = _observe(prob, mds, m, tr, s, o, wins) if shooting.OBSERVE_S > 0 else None
    res = prob.meas[:s.shape[0]] - s - o
    u, t = prob.ds.inputs(), prob.ds.t
    scale = [CHANNELS[c][1] for c in prob.chans]
    for a, b in wins:
        if z_at is None:
            z = restart_state(tr.data[a, :NZ], res, prob.chans, scale, a, prob.lookback,
                              prob.dt)
        else:
            z = z_at[a]
        tw = simulate(mds, t[a:b] - t[a], u[a:b], z)
        shot[a:b] = sim_columns(tw, prob.chans, m)
    return s, shot, o


def _observe(prob: FitProblem, mds: Model, m: Model, tr, s, o, wins) -> dict:
    """The record simulated in chunks of ``shooting.OBSERVE_S`` up to the
    last window's start, each chunk continuing from the end of the one
    before with the joint moved onto the measurement
    (:func:`shooting.restart_state`, data before the chunk only); returns
    the state at the start of every window of ``wins``."""
    starts = {a for a, _ in wins}
    step = max(1, int(round(shooting.OBSERVE_S / prob.dt)))
    edges = sorted(set(range(0, max(starts), step)) | starts)
    u, t = prob.ds.inputs(), prob.ds.t
    scale = [CHANNELS[c][1] for c in prob.chans]
    obs = s.copy()
    meas = prob.meas[:s.shape[0]]
    z, out = tr.data[0, :NZ].copy(), {}
    for p, q in zip(edges[:-1], edges[1:]):
        if p > 0:
            z = restart_state(z, meas - obs - o, prob.chans, scale, p, prob.lookback,
                              prob.dt, shooting.OBSERVE_GAIN)
        if p in starts:
            out[p] = z.copy()
        tw = simulate(mds, t[p:q + 1] - t[p], u[p:q + 1], z)
        obs[p:q + 1] = sim_columns(tw, prob.chans, m)
        z = tw.data[-1, :NZ].copy()
    p = edges[-1]
    out[p] = restart_state(z, meas - obs - o, prob.chans, scale, p, prob.lookback, prob.dt,
                           shooting.OBSERVE_GAIN) if p > 0 else z
    return out


def _rms(d: np.ndarray, chans) -> dict[str, float]:
    return {ch: float(np.sqrt(np.mean(d[:, j] ** 2))) for j, ch in enumerate(chans)}


def score(prob: FitProblem, c: Candidate, x=None, validation_only: bool = False) -> Candidate:
    """Simulate the record from the fit (offsets from the training window;
    :func:`forecast`); keep the training residual (open loop), the
    validation and test residuals (one per window of the restarted
    forecast; normalised, decimated) for the criterion, and the test RMS per
    channel (restarted; ``test_rmse_open``: open loop).  ``validation_only``:
    no test part (a nested candidate, scored for its criterion only)."""
    x = c.x if x is None else x
    prob.cheap = False
    s, shot, o = forecast(prob, prob.model_at(c.effects, x), None, validation_only)
    c.r_train = prob.window(s, o, 0, prob.n_train)
    c.r_val = [prob.window(shot, o, a, b) for a, b in prob.win_val]
    c.offsets = {prob.chans[j]: float(o[j]) for j in prob.pidx}
    if validation_only:
        return c
    c.r_test = [prob.window(shot, o, a, b) for a, b in prob.win_test]
    c.test_rmse_channels = _rms(shot[prob.n_val:] + o - prob.meas[prob.n_val:], prob.chans)
    c.test_rmse_open = _rms(s[prob.n_val:] + o - prob.meas[prob.n_val:], prob.chans)
    return c


def white(noise: NoiseModel, r) -> np.ndarray:
    """Whitened residual: an array, or a list of windows whitened one by one
    (the filter never runs across a restart) and stacked."""
    if isinstance(r, np.ndarray):
        return noise.whiten(r)
    return np.concatenate([noise.whiten(w) for w in r if w.shape[0] > noise.order])


def criterion(c: Candidate, noise: NoiseModel, r_val=None) -> float:
    """BIC of the whitened validation residual (``r_val``: another residual
    scored with this candidate's parameter count)."""
    rv = white(noise, c.r_val if r_val is None else r_val)
    rss, n = float(np.sum(rv * rv)), rv.size
    return n * math.log(max(rss, 1e-300) / n) + c.k * math.log(n)


def judge(c: Candidate, noise: NoiseModel, prob: FitProblem, inflation: float) -> None:
    """Criterion, whitened validation and test RSS, offset and parameter
    uncertainties under the noise model (OLS sd times ``inflation``)."""
    c.criterion = criterion(c, noise)
    rv, rt = white(noise, c.r_val), white(noise, c.r_test)
    c.val_rss, c.n_val, c.test_rss = float(np.sum(rv * rv)), rv.size, float(np.sum(rt * rt))
    rw = noise.whiten(c.r_train)
    c.train_white_rss, c.n_train_white = float(np.sum(rw * rw)), rw.size
    c.heldout_rmse = math.sqrt(c.val_rss / c.n_val)
    c.none_alike = min([criterion(c, noise, r) for r in c.alike.get("none", [])]
                       or [float("nan")])
    c.sub_alike = {n: min(criterion(c, noise, r) for r in rs)
                   - (c.k - c.alike_k[n]) * math.log(rv.size)
                   for n, rs in c.alike.items() if n != "none"}
    c.none_alike -= (c.k - c.alike_k.get("none", c.k)) * math.log(rv.size)
    for key in ("uncertainty", "scale_sd"):
        setattr(c, key, {k: v * inflation for k, v in getattr(c, key).items()})
    n_tr = c.r_train.shape[0]
    for j in prob.pidx:
        ch = prob.chans[j]
        a = noise.a[j]
        c.offset_sd[ch] = float(prob.sig[j] * noise.sd[j]
                                / (math.sqrt(n_tr) * max(abs(1.0 - a.sum()), 1e-3)))


def timed(prob: FitProblem, c: Candidate, t0: float, n0: int) -> Candidate:
    c.nfev, c.seconds = prob.nsim - n0, time.perf_counter() - t0
    return c
