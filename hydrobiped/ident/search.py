"""The candidate search of a diagnosis: ``none``, every single effect, then
pairs, each fitted with the calibration nuisances; candidates of one stage
are fitted in parallel worker processes (one per available core).

Workers are forked from the process that built the :class:`FitProblem`
(module global ``_PROB``), so they inherit the compiled kernels and the data;
each fit is deterministic and independent of the others, so the result does
not depend on the number of workers.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from hydrobiped.ident.calibration import get_nuisance
from hydrobiped.ident.fit import (Candidate, FitProblem, fill, final_lsq, fit, resid_task, score,
                           timed)
from hydrobiped.ident.effects import EQUIVALENT, get_effect

__all__ = ["fit_none", "fit_singles", "fit_pairs", "available_cores", "PAIR_POOL", "Workers"]

PAIR_POOL = 3          # pairs: the best single with each of the next two
NONE_REFRESH = 0       # `none`, the reference: forward differences at every last-horizon step
SCAN_POINTS = 5
_PROB: FitProblem | None = None


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _names(prob: FitProblem) -> tuple[str, ...]:
    return tuple(nu.name for nu in prob.active)


def _call(job):
    """In a worker: bring the inherited problem's active nuisances up to
    date, then run the task."""
    fn, names, task = job
    if _names(_PROB) != names:
        _PROB.active = [get_nuisance(n) for n in names]
    return fn(task)


class Workers:
    """Forked worker processes sharing one :class:`FitProblem` (they inherit
    it, and the compiled kernels, at fork time); ``workers <= 1`` or no
    ``fork`` on the platform: everything runs in this process."""

    def __init__(self, prob: FitProblem, workers: int):
        global _PROB
        _PROB = prob
        self.prob = prob
        self.ex = None
        if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            self.ex = ProcessPoolExecutor(max_workers=workers,
                                          mp_context=multiprocessing.get_context("fork"))

    def map(self, fn, tasks) -> list:
        if self.ex is None or len(tasks) <= 1:
            return [fn(t) for t in tasks]
        names = _names(self.prob)
        return list(self.ex.map(_call, [(fn, names, t) for t in tasks]))

    def jac_map(self, tasks) -> list:
        if self.ex is not None and len(tasks) > 1:
            self.prob.nsim += len(tasks)
        return self.map(_resid_job, tasks)

    def close(self) -> None:
        if self.ex is not None:
            self.ex.shutdown()
            self.ex = None


def _resid_job(task):
    return resid_task(_PROB, task)


def _alike(prob: FitProblem, c: Candidate, sub: tuple[str, ...]) -> None:
    """Score the nested candidate ``sub`` at this fit's values (the other
    effects switched off): ``c`` must beat that as well as ``sub``'s own fit
    (a better-converged nuisance must not pass for an effect)."""
    na = len(prob.active)
    parts, i = {}, na
    for name in c.effects:
        k = len(get_effect(name).params)
        parts[name] = c.x[i:i + k]
        i += k
    x = np.concatenate([c.x[:na]] + [parts[n] for n in sub])
    cs = Candidate(sub, k=len(x) + len(prob.pidx))
    score(prob, cs, x)
    key = sub[0] if sub else "none"
    c.alike.setdefault(key, []).append(cs.r_val)
    c.alike_k[key] = cs.k


def _off(prob: FitProblem, effects, x_base: np.ndarray, extra) -> np.ndarray:
    """Start vector: ``x_base`` (nuisances + the effects it has) with the
    ``extra`` effects appended switched off (at their lower bound)."""
    x = list(x_base)
    for _, p in prob.layout(extra):
        x.append(math.log(p.lo / p.scale) if p.log else 0.0)
    return np.array(x)


def fit_none(prob: FitProblem, max_nfev: int, horizons, pool: Workers) -> Candidate:
    """`none`: the nuisances alone, Jacobian columns in parallel."""
    t0, n0 = time.perf_counter(), prob.nsim
    res = fit(prob, (), [np.zeros(len(prob.active))], max_nfev, horizons, pool.jac_map,
              NONE_REFRESH)
    c = fill(prob, Candidate(()), res)
    return timed(prob, score(prob, c), t0, n0)


def _scan_starts(prob: FitProblem, name: str, x_nuis: np.ndarray, h0: int):
    """Starts of a single effect: a coarse scan of its main parameter."""
    e = get_effect(name)
    p = e.primary
    lo_p, hi_p = p.plausible
    grid = np.geomspace(max(lo_p / 3.0, p.lo * 10), min(hi_p * 3.0, p.hi / 10), SCAN_POINTS)
    prob.set_horizon(h0)
    scales = {nu.name: math.exp(v) for nu, v in zip(prob.active, x_nuis)}
    xs, costs = [], []
    for v in grid:
        vals = {q.name: (v if q is p else q.plausible[0] + 1e-3 * q.scale) for q in e.params}
        xs.append(prob.x_from((name,), scales, vals))
        r = prob.resid((name,), xs[-1])
        costs.append(float(r @ r))
    order = np.argsort(costs)
    starts = [xs[order[0]]]
    n = len(grid)
    for i in range(n):
        locmin = (i == 0 or costs[i] < costs[i - 1]) and (i == n - 1 or costs[i] < costs[i + 1])
        if locmin and abs(i - order[0]) > 1:
            starts.append(xs[i])
            break
    return starts


def _single_task(args) -> Candidate:
    name, x_none, none_cost, max_nfev, horizons = args
    prob = _PROB
    t0, n0 = time.perf_counter(), prob.nsim
    starts = _scan_starts(prob, name, x_none, horizons[0])
    res = fit(prob, (name,), starts, max_nfev, horizons)
    if res.cost > none_cost:
        # nested models: the effect switched off reproduces `none`
        res2 = final_lsq(prob, (name,), _off(prob, (name,), x_none, (name,)), max_nfev)
        res = res2 if res2.cost < res.cost else res
    c = score(prob, fill(prob, Candidate((name,)), res))
    _alike(prob, c, ())
    return timed(prob, c, t0, n0)


def fit_singles(prob, none: Candidate, names, max_nfev, horizons, pool) -> list[Candidate]:
    na = len(prob.active)
    tasks = [(n, none.x[:na], none.train_rss / 2.0, max_nfev, horizons) for n in names]
    return pool.map(_single_task, tasks)


def _pair_task(args) -> Candidate:
    pair, a, b, max_nfev, horizons = args
    prob = _PROB
    t0, n0 = time.perf_counter(), prob.nsim
    na = len(prob.active)
    first, second = (a, b) if a.train_rss <= b.train_rss else (b, a)
    xs = {}
    for c in (a, b):
        xs[c.effects[0]] = c.x[na:]
    x0 = np.concatenate([first.x[:na]] + [xs[n] for n in pair])
    prob.set_horizon(horizons[-1])
    res = final_lsq(prob, pair, x0, max_nfev)
    if 2.0 * res.cost > first.train_rss:
        other = tuple(n for n in pair if n != first.effects[0])
        xo = _off(prob, pair, first.x, other)
        if pair[0] != first.effects[0]:       # keep the layout order of `pair`
            k1 = len(prob.layout(other))
            xo = np.concatenate([xo[:na], xo[-k1:], xo[na:-k1]])
        res2 = final_lsq(prob, pair, xo, max_nfev)
        res = res2 if res2.cost < res.cost else res
    c = score(prob, fill(prob, Candidate(pair), res))
    for sub in ((), (pair[0],), (pair[1],)):
        _alike(prob, c, sub)
    return timed(prob, c, t0, n0)


def pair_list(singles: list[Candidate], scenario: str) -> list[tuple[str, str]]:
    """The best single (by the validation criterion) paired with each of the
    next ``PAIR_POOL - 1`` that is not its equivalent law in this scenario
    (the two leaks with valves open: such a pair cannot be told apart)."""
    order = [c.effects[0] for c in sorted(singles, key=lambda c: c.criterion)]
    if not order:
        return []
    same = {p for pair in EQUIVALENT.get(scenario, ()) if order[0] in pair for p in pair}
    others = [n for n in order[1:] if n not in same][:PAIR_POOL - 1]
    return [tuple(sorted((order[0], other))) for other in others]


def fit_pairs(prob, singles: list[Candidate], max_nfev, horizons, pool,
              scenario: str) -> list[Candidate]:
    by = {c.effects[0]: c for c in singles}
    tasks = [(p, by[p[0]], by[p[1]], max_nfev, horizons) for p in pair_list(singles, scenario)]
    return pool.map(_pair_task, tasks)
