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

import hydrobiped.ident.fit as fitmod
from hydrobiped.ident.calibration import get_nuisance
from hydrobiped.ident.fit import (Candidate, FitProblem, cause_name, fill, final_lsq, fit,
                                  resid_task, score, timed)
from hydrobiped.ident.effects import EQUIVALENT, get_effect

__all__ = ["fit_none", "fit_singles", "fit_pairs", "fit_swaps", "available_cores", "Workers"]

NONE_REFRESH = 0       # `none`, the reference: forward differences at every last-horizon step
SCAN_POINTS = 5
REJECT_FLOOR = 10.0    # a pair whose added effect falls below 10x its hard bound is dropped
                       # (0: never)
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
    score(prob, cs, x, validation_only=True)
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


def _scan_starts(prob: FitProblem, effects: tuple[str, ...], added: str, scales: dict,
                 vals: dict, h0: int, extra=()):
    """Starts of a candidate ``effects``: the ``base`` fit (nuisance factors
    ``scales``, effect values ``vals``, SI) with the ``added`` effect's main
    parameter scanned coarsely (``SCAN_POINTS``, geometric over the plausible
    range widened 3x) on the first horizon ``h0``; its other parameters at
    the low end of their plausible range.  ``extra``: further start vectors
    compared on the same horizon.  Returns the best start, plus the best
    scan point that is a separate local minimum (more than one grid step
    from the best)."""
    e = get_effect(added)
    p = e.primary
    lo_p, hi_p = p.plausible
    grid = np.geomspace(max(lo_p / 3.0, p.lo * 10), min(hi_p * 3.0, p.hi / 10), SCAN_POINTS)
    prob.set_horizon(h0)
    prob.cheap = fitmod.COARSE_CHEAP
    xs, costs = [], []
    for v in grid:
        va = dict(vals)
        va.update({q.name: (v if q is p else q.plausible[0] + 1e-3 * q.scale) for q in e.params})
        xs.append(prob.x_from(effects, scales, va))
        r = prob.resid(effects, xs[-1])
        costs.append(float(r @ r))
    n = len(grid)
    ex_costs = []
    for x in extra:
        r = prob.resid(effects, x)
        ex_costs.append(float(r @ r))
    i0 = int(np.argmin(costs))
    starts = [xs[i0]]
    if ex_costs and min(ex_costs) < costs[i0]:
        starts = [extra[int(np.argmin(ex_costs))]]
    for i in range(n):
        locmin = (i == 0 or costs[i] < costs[i - 1]) and (i == n - 1 or costs[i] < costs[i + 1])
        if locmin and abs(i - i0) > 1:
            starts.append(xs[i])
            break
    return starts


def _single_task(args) -> Candidate:
    name, x_none, none_cost, max_nfev, horizons = args
    prob = _PROB
    t0, n0 = time.perf_counter(), prob.nsim
    scales = {nu.name: math.exp(v) for nu, v in zip(prob.active, x_none)}
    starts = _scan_starts(prob, (name,), name, scales, {}, horizons[0])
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
    """A pair, fitted like a single over the growing horizons: started from
    the ``base`` single's fit (its nuisances and effect values) with the
    ``added`` effect's main parameter scanned on the first horizon (also
    compared there: both singles' fits combined, ``combined``)."""
    pair, base, added, combined, max_nfev, horizons = args
    prob = _PROB
    t0, n0 = time.perf_counter(), prob.nsim
    starts = _scan_starts(prob, pair, added, base.scales, base.params, horizons[0],
                          [combined] if combined is not None else [])
    res = fit(prob, pair, starts, max_nfev, horizons, reject=_switched_off(prob, pair, added))
    if res is None:
        return cause_name(pair)                # rejected early
    if 2.0 * res.cost > base.train_rss:
        # nested models: the added effect switched off reproduces the base single
        vals = dict(base.params)
        vals.update({q.name: q.lo for q in get_effect(added).params})
        prob.set_horizon(horizons[-1])
        res2 = final_lsq(prob, pair, prob.x_from(pair, base.scales, vals), max_nfev)
        res = res2 if res2.cost < res.cost else res
    c = score(prob, fill(prob, Candidate(pair), res))
    for sub in ((), (pair[0],), (pair[1],)):
        _alike(prob, c, sub)
    return timed(prob, c, t0, n0)


def _switched_off(prob: FitProblem, pair, added: str):
    """Early rejection of a hopeless pair: after the first horizon the added
    effect's main parameter is below ``REJECT_FLOOR`` times its hard lower
    bound (at least 30x below its plausible range, under the lowest scan
    point): the fit has switched the added effect off on that window, the
    pair has become its base single, which it must beat by ``DELTA_BIC``."""
    if REJECT_FLOOR <= 0:
        return None
    p = get_effect(added).primary
    i = len(prob.active) + [q for _, q in prob.layout(pair)].index(p)
    floor = math.log(REJECT_FLOOR * p.lo / p.scale) if p.log else REJECT_FLOOR * p.lo / p.scale
    return lambda x: x[i] < floor


def _equivalent_of(name: str, scenario: str) -> str | None:
    """The law that acts like ``name`` in this scenario (the other leak with
    valves open), or None."""
    for pair in EQUIVALENT.get(scenario, ()):
        if name in pair:
            return pair[1] if name == pair[0] else pair[0]
    return None


def pair_list(singles: list[Candidate], scenario: str) -> list[tuple[str, str]]:
    """The best single (by the validation criterion) paired with every other
    single that is not its equivalent law in this scenario (the two leaks
    with valves open: such a pair cannot be told apart)."""
    order = [c.effects[0] for c in sorted(singles, key=lambda c: c.criterion)]
    if not order:
        return []
    same = {order[0], _equivalent_of(order[0], scenario)}
    return [tuple(sorted((order[0], other))) for other in order[1:] if other not in same]


def _combined(prob: FitProblem, pair, a: Candidate, b: Candidate) -> np.ndarray:
    """Both singles' fits in one start vector (nuisances of the better one)."""
    first = a if a.train_rss <= b.train_rss else b
    vals = dict(a.params)
    vals.update(b.params)
    return prob.x_from(pair, first.scales, vals)


def fit_pairs(prob, singles: list[Candidate], max_nfev, horizons, pool,
              scenario: str) -> tuple[list[Candidate], list[str]]:
    """Every pair of the best single (the base: its fit, the other effect
    scanned) with another single."""
    by = {c.effects[0]: c for c in singles}
    best = min(singles, key=lambda c: c.criterion).effects[0]
    tasks = []
    for p in pair_list(singles, scenario):
        added = p[1] if p[0] == best else p[0]
        tasks.append((p, by[best], added, _combined(prob, p, by[p[0]], by[p[1]]),
                      max_nfev, horizons))
    return _split(pool.map(_pair_task, tasks))


def _split(results) -> tuple[list[Candidate], list[str]]:
    """Fitted pairs, and the names of those rejected early."""
    return ([c for c in results if isinstance(c, Candidate)],
            [c for c in results if isinstance(c, str)])


def swap_tasks(winner: Candidate, fitted, scenario: str, max_nfev, horizons) -> list:
    """The equivalent-leak swap of a winning pair (with valves open, the
    pump leak for the piston leak or back), when it was not fitted: started
    from the winner's fit of the other effect, the swapped leak scanned."""
    if len(winner.effects) != 2:
        return []
    out = []
    for i, name in enumerate(winner.effects):
        alt = _equivalent_of(name, scenario)
        if alt is None:
            continue
        keep = winner.effects[1 - i]
        pair = tuple(sorted((keep, alt)))
        if pair in fitted or alt == keep:
            continue
        base = Candidate((keep,), scales=dict(winner.scales),
                         params={q.name: winner.params[q.name]
                                 for q in get_effect(keep).params},
                         train_rss=winner.train_rss)
        out.append((pair, base, alt, None, max_nfev, horizons))
    return out


def fit_swaps(prob, winner: Candidate, fitted, max_nfev, horizons, pool,
              scenario: str) -> tuple[list[Candidate], list[str]]:
    return _split(pool.map(_pair_task, swap_tasks(winner, fitted, scenario, max_nfev,
                                                  horizons)))
