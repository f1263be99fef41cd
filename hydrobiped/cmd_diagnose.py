"""hydrobiped diagnose DATA.csv [--model FILE] [--json] [--write-model OUT] [--record OUT.rrd]"""

from __future__ import annotations

import importlib
import sys

from .dataset import read_dataset
from .diagnose import DELTA_BIC, diagnose, format_report
from .effects import EFFECT_NAMES
from .errors import UserError, atomic_output
from .params import dump_model, load_model
from .runlog import json_text

HELP = "find what the model gets wrong on measured data"


def add_arguments(p):
    p.description = (
        "Replay the model on a measured dataset (SPEC 3), show where it is wrong, "
        "fit every SPEC 4 effect the data can observe (bounded least squares on the "
        "first 2/3 of the record, always together with a bulk-modulus scale as "
        "nuisance), score each on the held-out last 1/3 (BIC), name the cause or "
        f"'none' (no effect beats it by more than {DELTA_BIC:g} in BIC), and report the "
        "held-out gain of the extended model. Progress goes to stderr.")
    p.add_argument("data", help="dataset CSV (sidecar DATA.json is read when present)")
    p.add_argument("--model", help="nominal model file (default models/reference_bench.toml)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--write-model", metavar="OUT",
                   help="write the extended model (cause + fitted parameters + fitted "
                        "bulk modulus) as a model file usable with --model")
    p.add_argument("--record", metavar="OUT.rrd",
                   help="record measured vs nominal vs extended signals (Rerun)")
    p.add_argument("--effects", metavar="LIST",
                   help="comma-separated candidates to try (default: every observable one)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _recorder():
    """hydrobiped.recording.record_diagnosis, or a clear UserError."""
    try:
        rec = importlib.import_module("hydrobiped.recording")
    except ModuleNotFoundError as exc:
        if exc.name == "hydrobiped.recording":
            raise UserError("--record: recording is not available in this build "
                            "(module hydrobiped.recording missing)") from None
        raise
    fn = getattr(rec, "record_diagnosis", None)
    if fn is None:
        raise UserError("--record: hydrobiped.recording has no record_diagnosis(); "
                        "this build cannot record a diagnosis")
    return fn


def run(args) -> int:
    if args.record and not str(args.record).endswith(".rrd"):
        raise UserError(f"--record {args.record}: the recording file name must end in .rrd")
    effects = None
    if args.effects:
        effects = [s.strip() for s in args.effects.split(",") if s.strip()]
        bad = [e for e in effects if e not in EFFECT_NAMES]
        if bad:
            raise UserError(f"--effects: unknown effect {bad[0]!r} "
                            f"(known: {', '.join(EFFECT_NAMES)})")
    record = _recorder() if args.record else None   # fail before the long fit
    model = load_model(args.model)
    ds = read_dataset(args.data)
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    d = diagnose(ds, model, effects=effects, progress=say)
    if args.write_model:
        header = (f"extended model written by hydrobiped diagnose from {args.data}\n"
                  f"cause: {d.cause}"
                  + "".join(f"; {k} = {v:.6g}" for k, v in d.best.params.items())
                  + f"\nbulk modulus fitted as nuisance: x{d.best.bulk_scale:.5f} of the "
                  f"nominal\nheld-out gain {100 * d.gain:.1f} %")
        text = dump_model(d.model.replace(), header)
        with atomic_output(args.write_model) as fh:
            fh.write(text)
    if record is not None:
        # record_diagnosis(path, dataset, diagnosis, nominal model): measured,
        # nominal and extended signals (API proposed to the recording module)
        record(args.record, ds, d, model)
    if args.json:
        print(json_text(d.as_json()))
    else:
        print(format_report(d))
        if args.write_model:
            print(f"wrote extended model {args.write_model}")
    sys.stdout.flush()
    return 0
