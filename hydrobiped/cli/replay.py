"""hydrobiped replay DATA.csv [--model FILE] --out SIM.csv [--json]"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hydrobiped.cli.args import (add_integrator_argument, apply_integrator, check_not_inputs,
                      check_output, number, print_json)
from hydrobiped.ident.dataset import read_dataset, sidecar_path, write_dataset
from hydrobiped.params import load_model
from hydrobiped.runlog import PRESSURE_COLUMNS
from hydrobiped.ident.replay import SETTLE_S, replay, simulated_columns



def add_arguments(p):
    p.description = ("Read a dataset (CSV + optional JSON sidecar, the format in the "
                     "README), check that the model's circuit can produce it, simulate the "
                     "model from its inputs (pump speed command, valve commands, initial "
                     "joint angle) and write a CSV with the same column names holding the "
                     "simulated values. The input files are never written.")
    p.add_argument("data", help="dataset CSV (sidecar DATA.json is read when present)")
    p.add_argument("--model", help="model file (default models/reference_bench.toml)")
    p.add_argument("--out", required=True, help="output CSV of simulated values")
    p.add_argument("--settle", type=number(0.0, 60.0, "s"), default=SETTLE_S,
                   help=f"settle time before the run, 0..60 s (default {SETTLE_S})")
    p.add_argument("--json", action="store_true",
                   help="print the summary (samples, duration, RMS residuals) as JSON")
    add_integrator_argument(p)


def run(args) -> int:
    check_not_inputs({"--out": args.out}, {"DATA": args.data,
                                           "DATA sidecar": sidecar_path(Path(args.data)),
                                           "--model": args.model})
    check_output("--out", args.out)
    model = apply_integrator(load_model(args.model), args)
    ds = read_dataset(args.data, model)
    tr = replay(ds, model, args.settle)
    cols = simulated_columns(ds, tr, model)
    write_dataset(args.out, cols)
    res = {}
    for c in PRESSURE_COLUMNS + ("joint_deg",):
        if ds.has(c):
            r = cols[c] - ds.columns[c]
            res[c] = float(np.sqrt(np.mean(r * r)))
    if args.json:
        print_json({"data": str(args.data), "out": str(args.out), "samples": int(len(ds.t)),
                    "duration_s": float(ds.t[-1] - ds.t[0]), "settle_s": args.settle,
                    "rms_residual": res})
        return 0
    print(f"replayed {len(ds.t)} samples ({ds.t[-1] - ds.t[0]:.3f} s) -> {args.out}")
    for c, v in res.items():
        print(f"  RMS residual {c:<12} {v:.4g}")
    sys.stdout.flush()
    return 0

