"""The hips' circuit integrator against walk outcomes (issue 16): falls and hip
errors per choice over fixed walk sets, with finer references of the shipped
scheme, so that a difference in fall counts can be told from the walk's chaos.

Walk sets (every walk 1 ms MuJoCo steps, the shipped gait and gains):

* ``lead16``: the lead's 16-walk set (``/work/hipexp/score.py``): proposed
  2 and 3 steps, improved 2 steps (0.25 m, end 4 s); {proposed, improved,
  baseline} x seeds 0-2, 20 steps at 0.25 m; proposed and improved 20 steps
  at 0.15 and 0.30 m (seed 0).  Hip sensor seed 0, the walk's seed as listed.
* ``pooled`` (when both run): every distinct walk of the two once (54).
* ``matrix45``: the walk matrix ``hydrobiped/studies/walk_robustness.toml``
  (every controller x seeds 0-4 x 0.15 / 0.25 / 0.30 m, 20 steps), run
  sample by sample through the sweep's own runner
  (:func:`hydrobiped.study.runners.run_sample`) with the hips' model set to
  the choice: the rows ``hydrobiped sweep`` writes for the default hips.

Per choice (``explicit:N`` / ``implicit:M``,
:func:`hydrobiped.joints.kernel.with_hip_integrator`) and walk: fell, fall
time, the larger of the two hips' max tracking error.  The table then gives
per choice: falls; walks whose outcome (fell or not) differs from the
shipped ``explicit:40``'s and from the finest reference's (``explicit:400``
when run); McNemar's exact test (two-sided binomial test on the discordant
pairs: the walks are the same, only the integrator differs) of the fall
counts against ``explicit:40`` and against the reference; the same test on
missing the reference's outcome (walks this choice gets wrong and
``explicit:40`` right, and the reverse); and for walks that
both the choice and the reference complete, the median and the largest
|difference| of hip max error against the reference.

    python scripts/hip_integrator_walks.py [--set lead16 matrix45] \\
        [--choices explicit:40 explicit:80 explicit:400 implicit:1 implicit:2] \\
        [--cache DIR] [--json]

``--cache DIR`` keeps each (set, choice)'s rows as JSON in DIR and reuses
them (a walk is a pure function of its inputs and the sources; delete the
files after a source change).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from pathlib import Path

from scipy.stats import binomtest

from hydrobiped.joints.kernel import parse_integrator, with_hip_integrator
from hydrobiped.params import load_model
from hydrobiped.robot.hydraulic_hip import HydraulicHips, robot_hip_model_path

SHIPPED = "explicit:40"
DEFAULT_CHOICES = ("explicit:40", "explicit:80", "explicit:400", "implicit:1", "implicit:2")
LEAD16 = ([("proposed", 2, 4.0, 0.25, 0), ("proposed", 3, 4.0, 0.25, 0),
           ("improved", 2, 4.0, 0.25, 0)]
          + [(c, 20, 1.5, 0.25, s) for c in ("proposed", "improved", "baseline")
             for s in (0, 1, 2)]
          + [("proposed", 20, 1.5, L, 0) for L in (0.15, 0.30)]
          + [("improved", 20, 1.5, L, 0) for L in (0.15, 0.30)])


def _row(name, fell, fall_t, err) -> dict:
    return {"walk": name, "fell": bool(fell), "fall_time_s": fall_t, "hip_max_err_deg": err}


def run_lead16(model) -> list[dict]:
    """The 16 walks of the lead's scratch harness, as it runs them."""
    from hydrobiped.robot.walk import _shipped, balance_gains_for, run_walk
    rp = _shipped()
    rows = []
    for ctrl, steps, end, L, seed in LEAD16:
        hip = HydraulicHips(ctrl, model=model)
        gains = balance_gains_for(hip, rp.balance)
        g = dataclasses.replace(rp.gait, steps=steps, end_time=end, step_length=L)
        r = run_walk(params=g, hip_actuator=hip, gains=gains, seed=seed)
        rows.append(_row(f"{ctrl[:4]}/{steps}/{L}/s{seed}/h0", r.fell, r.fall_time_s,
                         max(r.hip_pitch_max_err_deg.values())))
    return rows


def run_matrix45(model) -> list[dict]:
    """The walk matrix study, sample by sample through the sweep's runner."""
    from hydrobiped.study.runners import run_sample
    from hydrobiped.study.samples import expand, prepare
    from hydrobiped.study.spec import load_study, studies_dir
    study = prepare(load_study(studies_dir() / "walk_robustness.toml"))
    study = dataclasses.replace(study, base_model=model)
    rows = []
    for s in expand(study):
        out = run_sample(study, s)
        inp = s.inputs
        name = (f"{inp['controller'][:4]}/{study.steps}/{inp['params']['gait.step_length']}"
                f"/s{inp['seed']}/h{inp['seed']}")
        ft = out["fall_time_s"]
        rows.append(_row(name, out["fell"], None if ft != ft else ft, out["max_err_deg"]))
    return rows


SETS = {"lead16": run_lead16, "matrix45": run_matrix45}


def pooled(every: dict) -> dict:
    """Every distinct walk of the sets once (a walk is named by controller,
    steps, step length, walk seed and hip sensor seed; the sets share seven)."""
    out = {}
    for rows in every.values():
        for c, r in rows.items():
            seen = {x["walk"] for x in out.setdefault(c, [])}
            out[c].extend(x for x in r if x["walk"] not in seen)
    return out


def rows_for(set_name: str, choice: str, cache: Path | None) -> list[dict]:
    f = cache / f"{set_name}_{choice.replace(':', '_')}.json" if cache else None
    if f is not None and f.exists():
        return json.loads(f.read_text())
    t0 = time.perf_counter()
    rows = SETS[set_name](with_hip_integrator(load_model(robot_hip_model_path()), choice))
    print(f"  {set_name} {choice}: {sum(r['fell'] for r in rows)} falls of {len(rows)}, "
          f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    if f is not None:
        f.write_text(json.dumps(rows))
    return rows


def mcnemar(a: list[dict], b: list[dict]) -> tuple[int, int, float]:
    """Walks falling only with a, only with b, and the exact two-sided p."""
    only_a = sum(x["fell"] and not y["fell"] for x, y in zip(a, b))
    only_b = sum(y["fell"] and not x["fell"] for x, y in zip(a, b))
    n = only_a + only_b
    return only_a, only_b, (binomtest(only_a, n, 0.5).pvalue if n else 1.0)


def err_diff(a: list[dict], ref: list[dict]) -> tuple[float | None, float | None, int]:
    """Median and max |hip max error difference| over walks both complete."""
    d = [abs(x["hip_max_err_deg"] - y["hip_max_err_deg"]) for x, y in zip(a, ref)
         if not x["fell"] and not y["fell"]]
    return (statistics.median(d) if d else None, max(d) if d else None, len(d))


def compare(rows: dict[str, list[dict]], ref: str) -> dict:
    """Per choice: falls, outcome changes and McNemar against the shipped
    choice and the reference, hip max error differences against the reference."""
    out = {}
    for c, r in rows.items():
        e = {"falls": sum(x["fell"] for x in r), "walks": len(r)}
        for base, tag in ((SHIPPED, "shipped"), (ref, "ref")):
            if base in rows and base != c:
                fa, fb, p = mcnemar(r, rows[base])
                e[f"vs_{tag}"] = {"only_this_falls": fa, "only_other_falls": fb,
                                  "outcome_changes": fa + fb, "mcnemar_p": p}
        if ref in rows and c not in (ref, SHIPPED) and SHIPPED in rows:
            # paired: does this choice miss the reference's outcome more often than
            # the shipped scheme does (walks only this / only explicit:40 misses)?
            miss = [x["fell"] != y["fell"] for x, y in zip(r, rows[ref])]
            miss0 = [x["fell"] != y["fell"] for x, y in zip(rows[SHIPPED], rows[ref])]
            a_, b_ = (sum(m and not m0 for m, m0 in zip(miss, miss0)),
                      sum(m0 and not m for m, m0 in zip(miss, miss0)))
            e["misses_ref_vs_shipped"] = {"only_this": a_, "only_shipped": b_,
                                          "mcnemar_p": binomtest(a_, a_ + b_, 0.5).pvalue
                                          if a_ + b_ else 1.0}
        if ref in rows and ref != c:
            med, mx, n = err_diff(r, rows[ref])
            e["err_vs_ref_deg"] = {"median": med, "max": mx, "walks": n}
        out[c] = e
    return out


def _fmt(v, f="{:.2f}"):
    return "-" if v is None else f.format(v)


def show(set_name: str, table: dict, rows: dict, ref: str) -> None:
    print(f"\n{set_name}: reference {ref}; McNemar exact (two-sided) on the discordant walks")
    print("| hips | falls | changed vs explicit:40 (p) | changed vs reference (p) "
          "| misses the reference where explicit:40 does not / the reverse (p) "
          "| hip max err vs reference, median / max (walks) |")
    print("|---|---|---|---|---|---|")
    for c, e in table.items():
        def cmp(tag):
            v = e.get(f"vs_{tag}")
            return "-" if v is None else (f"{v['outcome_changes']} ({v['only_this_falls']}+/"
                                          f"{v['only_other_falls']}-, p {v['mcnemar_p']:.2f})")
        er = e.get("err_vs_ref_deg")
        ers = "-" if er is None else f"{_fmt(er['median'])} / {_fmt(er['max'])} ({er['walks']})"
        mr = e.get("misses_ref_vs_shipped")
        mrs = "-" if mr is None else (f"{mr['only_this']} / {mr['only_shipped']} "
                                      f"(p {mr['mcnemar_p']:.2f})")
        print(f"| `{c}` | {e['falls']} of {e['walks']} | {cmp('shipped')} | {cmp('ref')} "
              f"| {mrs} | {ers} |")
    names = [r["walk"] for r in next(iter(rows.values()))]
    print("\nper walk (F: fell at t s, else the hip max error in deg):")
    print("walk".ljust(22) + "".join(c.ljust(14) for c in rows))
    for i, w in enumerate(names):
        cells = [(f"F{r[i]['fall_time_s']:.1f}" if r[i]["fell"]
                  else f"{r[i]['hip_max_err_deg']:.2f}") for r in rows.values()]
        print(w.ljust(22) + "".join(x.ljust(14) for x in cells))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", nargs="+", default=["lead16"], choices=tuple(SETS))
    ap.add_argument("--choices", nargs="+", default=list(DEFAULT_CHOICES))
    ap.add_argument("--reference", default="explicit:400")
    ap.add_argument("--cache", type=Path)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    for c in a.choices:
        try:
            parse_integrator(c)
        except ValueError as e:
            ap.error(str(e))
    if a.cache:
        a.cache.mkdir(parents=True, exist_ok=True)
    result = {"loadavg_before": [round(x, 2) for x in os.getloadavg()], "sets": {}}
    every = {s: {c: rows_for(s, c, a.cache) for c in a.choices} for s in a.set}
    if len(a.set) > 1:
        every["pooled"] = pooled(every)
    for s, rows in every.items():
        table = compare(rows, a.reference)
        result["sets"][s] = {"table": table, "rows": rows}
        if not a.json:
            show(s, table, rows, a.reference)
    if a.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
