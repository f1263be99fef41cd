"""hydrobiped replay DATA.csv [--model FILE] --out SIM.csv"""

from __future__ import annotations

import sys

import numpy as np

from .dataset import read_dataset, write_dataset
from .params import load_model
from .replay import SETTLE_S, replay, simulated_columns

HELP = "simulate a measured dataset's inputs with the model"


def add_arguments(p):
    p.description = ("Read a dataset in the SPEC section 3 format (CSV + optional JSON "
                     "sidecar), simulate the model from its inputs (pump speed command, "
                     "valve commands, initial joint angle) and write a CSV with the same "
                     "column names holding the simulated values.")
    p.add_argument("data", help="dataset CSV (sidecar DATA.json is read when present)")
    p.add_argument("--model", help="model file (default models/reference_bench.toml)")
    p.add_argument("--out", required=True, help="output CSV of simulated values")
    p.add_argument("--settle", type=float, default=SETTLE_S,
                   help=f"settle time before the run, s (default {SETTLE_S})")


def run(args) -> int:
    model = load_model(args.model)
    ds = read_dataset(args.data)
    tr = replay(ds, model, args.settle)
    cols = simulated_columns(ds, tr, model)
    write_dataset(args.out, cols)
    res = {}
    for c in ("p_a_mpa", "p_b_mpa", "p_cap_mpa", "p_rod_mpa", "joint_deg"):
        if ds.has(c):
            r = cols[c] - ds.columns[c]
            res[c] = float(np.sqrt(np.mean(r * r)))
    print(f"replayed {len(ds.t)} samples ({ds.t[-1] - ds.t[0]:.3f} s) -> {args.out}")
    for c, v in res.items():
        print(f"  RMS residual {c:<12} {v:.4g}")
    sys.stdout.flush()
    return 0
