"""hydrobiped sweep STUDY.toml: parameter sweeps, Monte Carlo and gain search on Ray."""

from __future__ import annotations

import sys
from pathlib import Path

from hydrobiped.errors import UserError



def add_arguments(p):
    p.description = (
        "Run a study file (studies/*.toml): a bench case, the walk or the diagnosis "
        "over grids or seeded random draws of model, controller or gait parameters. "
        "One row per sample goes to OUT/results.parquet as it finishes; re-running the "
        "same command skips the rows already there (same inputs, same code version). "
        "Prints a summary table and writes PNG plots to OUT/plots/.")
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("--out", help="output directory (default sweep-NAME)")
    p.add_argument("--workers", type=int, default=None,
                   help="local Ray workers (default: all cores); 0: in this process, no Ray")
    p.add_argument("--address", help="an existing Ray cluster (e.g. 10.0.0.5:6379)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")


def _check(args):
    if args.workers is not None and args.workers < 0:
        raise UserError(f"--workers must be >= 0, got {args.workers}")
    if args.address is not None and args.workers == 0:
        raise UserError("--address and --workers 0 exclude each other")
    from hydrobiped.study import load_study
    study = load_study(args.study)
    out = Path(args.out) if args.out else Path(f"sweep-{study.name}")
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a directory")
    if not out.resolve().parent.is_dir():
        raise UserError(f"--out {out}: directory {out.resolve().parent} does not exist")
    return study, out


def run(args) -> int:
    study, out = _check(args)
    if study.tune is not None:
        from hydrobiped.study.tune import run_tune
        res = run_tune(study, out, workers=args.workers, address=args.address)
        return _print_tune(args, res)
    from hydrobiped.study.engine import run_study
    from hydrobiped.study.report import format_table, plot_study, summarise
    run_ = run_study(study, out, workers=args.workers, address=args.address)
    groups = summarise(study, run_.rows)
    plots = [] if args.no_plots or not run_.rows else plot_study(study, run_.rows, out)
    failed = sum(r["status"] != "ok" for r in run_.rows)
    summary = {"study": study.name, "code_version": run_.code_version, "results": run_.out,
               "samples": len(run_.samples), "rows": len(run_.rows), "ran": run_.ran,
               "skipped": run_.skipped, "failed": failed, "lost": run_.lost,
               "interrupted": run_.interrupted, "wall_time_s": round(run_.wall_time_s, 3),
               "nodes": run_.nodes, "groups": groups, "plots": plots}
    if args.json:
        from hydrobiped.runlog import json_text
        print(json_text(summary))
    else:
        print(format_table(study, groups))
        print(f"{study.name}: {len(run_.rows)}/{len(run_.samples)} rows (ran {run_.ran}, "
              f"resumed {run_.skipped}, failed {failed}, lost {run_.lost}) in "
              f"{run_.wall_time_s:.1f} s; {run_.out}")
        for p in plots:
            print(f"wrote {p}")
    sys.stdout.flush()
    if run_.interrupted:
        print(f"hydrobiped: interrupted; {len(run_.rows)} finished rows kept in {run_.out} "
              "(run the same command again to resume)", file=sys.stderr)
        return 130
    return 0


def _print_tune(args, res: dict) -> int:
    if args.json:
        from hydrobiped.runlog import json_text
        print(json_text(res))
        return 130 if res.get("interrupted") else 0
    for c in res["controllers"]:
        print(f"{c['controller']}: best criterion {c['best_criterion']:.4f} "
              f"(shipped {c['shipped_criterion']:.4f}) after {c['trials']} trials")
        for k, v in c["best"].items():
            print(f"  {k} = {v:.6g}   (shipped {c['shipped'].get(k, float('nan')):.6g})")
    print(f"rows: {res['results']}")
    return 130 if res.get("interrupted") else 0
