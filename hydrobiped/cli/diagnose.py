"""hydrobiped diagnose DATA.csv|DIR/ [--model FILE] [--json] [--write-model OUT] [--record OUT.rrd]"""

from __future__ import annotations

import sys
from pathlib import Path

from hydrobiped.cli.args import add_integrator_argument, apply_integrator
from hydrobiped.ident.dataset import read_dataset
from hydrobiped.ident.diagnose import DELTA_BIC, diagnose, format_report
from hydrobiped.ident.report import format_batch
from hydrobiped.ident.effects import EFFECT_NAMES
from hydrobiped.errors import UserError, atomic_output
from hydrobiped.params import dump_model, load_model
from hydrobiped.runlog import json_text



def add_arguments(p):
    p.description = (
        "Replay the model on a measured dataset (docs/model.md, Data format), show where it is wrong, "
        "fit 'none', every catalogue effect the data can observe and the best single "
        "paired with every other, each together with the rig's calibration "
        "nuisances (bulk modulus, valve "
        "CdA, PFCV fs0, poppet mass, load mass, pressure offsets) on the first 60 % of "
        "the record; choose on the next 20 % (BIC of the whitened residual: an effect "
        f"must beat 'none' by {DELTA_BIC:g}, a pair also both its singles), report the "
        "gain on the last 20 %. A folder runs every *.csv in it and prints one summary "
        "table. Progress goes to stderr.")
    p.add_argument("data", help="dataset CSV (sidecar DATA.json is read when present), "
                                "or a folder of them")
    p.add_argument("--model", help="nominal model file (default hydrobiped/models/reference_bench.toml)")
    p.add_argument("--json", action="store_true",
                   help="print JSON on stdout (a folder: summary rows and one object per "
                        "dataset)")
    p.add_argument("--write-model", metavar="OUT",
                   help="write the calibrated model with the named effects (effects, rig "
                        "constants, [calibration] offsets and load-mass factor) as a model "
                        "file usable with --model and replay")
    p.add_argument("--record", metavar="OUT.rrd",
                   help="record measured vs nominal vs extended signals (Rerun)")
    p.add_argument("--effects", metavar="LIST",
                   help="comma-separated candidates to try (default: every observable one)")
    p.add_argument("--no-pairs", action="store_true", help="do not try pairs of effects")
    p.add_argument("--workers", type=int, default=None,
                   help="parallel fitting processes (default: the available cores)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    add_integrator_argument(p)


def _recorder():
    """The diagnosis recorder, imported before the long fit (rerun is heavy)."""
    from hydrobiped.record.diagnosis import record_diagnosis
    return record_diagnosis


def _effects_option(text):
    if not text:
        return None
    effects = [s.strip() for s in text.split(",") if s.strip()]
    bad = [e for e in effects if e not in EFFECT_NAMES]
    if bad:
        raise UserError(f"--effects: unknown effect {bad[0]!r} "
                        f"(known: {', '.join(EFFECT_NAMES)})")
    return effects


def _write_model(path, data, d) -> None:
    header = (f"calibrated model written by hydrobiped diagnose from {data}\n"
              f"cause: {d.cause}"
              + "".join(f"; {k} = {v:.6g}" for k, v in d.best.params.items())
              + "\nrig constants fitted as nuisances: "
              + ", ".join(f"{k} x{v:.5f}" for k, v in d.best.scales.items())
              + "\npressure offsets (MPa): "
              + (", ".join(f"{k} {v:+.4f}" for k, v in d.best.offsets.items()) or "-")
              + f"\ntest-part gain {100 * d.gain:.1f} %")
    text = dump_model(d.model.replace(), header)
    with atomic_output(path) as fh:
        fh.write(text)


def _batch_row(name: str, d) -> dict:
    j = d.as_json()
    return {"dataset": name, "cause": j["cause"], "causes": j["causes"],
            "parameters": j["parameters"], "equivalent": [e["effect"] for e in j["equivalent"]],
            "nuisance": {"bulk_modulus_scale": j["nuisance"]["bulk_modulus_scale"]},
            "gain": j["gain"], "effect_gain": j["effect_gain"], "seconds": j["seconds"]}


def _run_folder(args, folder: Path, model, effects, say) -> int:
    if args.write_model or args.record:
        raise UserError(f"{folder}: --write-model and --record need a single dataset, "
                        "not a folder")
    files = sorted(folder.glob("*.csv"))
    if not files:
        raise UserError(f"{folder}: no *.csv datasets in the folder")
    rows, objs, failed = [], [], []
    for f in files:
        try:
            ds = read_dataset(f, model)
            d = diagnose(ds, model, effects=effects, progress=say, pairs=not args.no_pairs,
                         workers=args.workers)
        except UserError as exc:
            rows.append({"dataset": f.name, "error": str(exc)})
            failed.append(str(exc))
            continue
        rows.append(_batch_row(f.name, d))
        objs.append({"dataset": f.name, **d.as_json()})
    if args.json:
        print(json_text({"summary": rows, "datasets": objs}))
    else:
        print(format_batch(rows))
    sys.stdout.flush()
    if failed:
        print(f"hydrobiped: error: {len(failed)} of {len(files)} datasets failed; first: "
              f"{failed[0]}", file=sys.stderr)
        return 2
    return 0


def run(args) -> int:
    if args.record and not str(args.record).endswith(".rrd"):
        raise UserError(f"--record {args.record}: the recording file name must end in .rrd")
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be >= 1, got {args.workers}")
    effects = _effects_option(args.effects)
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    if Path(args.data).is_dir():
        return _run_folder(args, Path(args.data), apply_integrator(load_model(args.model), args),
                           effects, say)
    record = _recorder() if args.record else None   # fail before the long fit
    model = apply_integrator(load_model(args.model), args)
    ds = read_dataset(args.data, model)
    d = diagnose(ds, model, effects=effects, progress=say, pairs=not args.no_pairs,
                 workers=args.workers)
    if args.write_model:
        _write_model(args.write_model, args.data, d)
    if record is not None:
        # record_diagnosis(path, dataset, diagnosis, nominal model): measured,
        # nominal and extended signals
        record(args.record, ds, d, model)
    if args.json:
        print(json_text(d.as_json()))
    else:
        print(format_report(d))
        if args.write_model:
            print(f"wrote calibrated model {args.write_model}")
    sys.stdout.flush()
    return 0
