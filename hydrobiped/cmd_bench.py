"""hydrobiped bench CASE: experiments on the reference bench (SPEC 2)."""

from __future__ import annotations

import json
import sys

import numpy as np

from .bench import poppet_switches, simulate, static_state, valves_closed_inputs
from .dataset import write_dataset
from .params import load_model

HELP = "run a reference-bench experiment"


def _valves_closed(args) -> int:
    """The paper's Fig. 7 test: valves 1a/1b closed, pump speed a sine with
    rising amplitude and frequency; prints poppet switch times and peaks."""
    model = load_model(args.model)
    t, u = valves_closed_inputs(duration=args.duration)
    tr = simulate(model, t, u, static_state(model))
    n = u[:, 0]
    rev = t[1:][np.sign(n[1:]) != np.sign(n[:-1])]
    sw = poppet_switches(t, tr.y, model.pfcv.stroke)
    rows = []
    for ts, seat in sw:
        prev = rev[rev <= ts]
        lag = ts - prev[-1] if prev.size else float("nan")
        rows.append({"time_s": ts, "seat": seat, "after_reversal_ms": lag * 1e3})
    peaks = {"p_a_max_mpa": float(tr.p_a.max() / 1e6), "p_b_max_mpa": float(tr.p_b.max() / 1e6),
             "p_a_min_mpa": float(tr.p_a.min() / 1e6), "p_b_min_mpa": float(tr.p_b.min() / 1e6)}
    if args.out:
        write_dataset(args.out, {
            "time_s": t, "pump_speed_cmd_rpm": n, "p_a_mpa": tr.p_a / 1e6,
            "p_b_mpa": tr.p_b / 1e6, "valve_1a_cmd": u[:, 1], "valve_1b_cmd": u[:, 2],
            "p_cap_mpa": tr.p_c / 1e6, "p_rod_mpa": tr.p_r / 1e6,
            "joint_deg": np.degrees(tr.theta), "pump_speed_rpm": tr.n,
            "pfcv_y_mm": tr.y * 1e3},
            sidecar={"rig": "reference-bench", "description": "hydrobiped bench valves-closed",
                     "joint0_deg": 0.0, "pfcv_y0_mm": 0.0})
    if args.json:
        print(json.dumps({"case": "valves-closed", "switches": rows, **peaks}, indent=2))
        return 0
    print(f"valves-closed: {args.duration:.1f} s, pump sine 300->2000 rpm, 0.2->1.0 Hz")
    print(f"{'time s':>8} {'seated':>7} {'after reversal ms':>18}")
    for r in rows:
        print(f"{r['time_s']:8.3f} {r['seat']:>7} {r['after_reversal_ms']:18.1f}")
    print(f"peak p_A {peaks['p_a_max_mpa']:.2f} MPa, peak p_B {peaks['p_b_max_mpa']:.2f} MPa, "
          f"min p_A {peaks['p_a_min_mpa']:.3f}, min p_B {peaks['p_b_min_mpa']:.3f} MPa")
    if args.out:
        print(f"wrote {args.out}")
    sys.stdout.flush()
    return 0


CASES = {"valves-closed": _valves_closed}


def add_arguments(p):
    p.add_argument("case", choices=list(CASES) , help="experiment to run")
    p.add_argument("--model", help="model file (default models/reference_bench.toml)")
    p.add_argument("--out", help="write the run's signals as a dataset CSV (SPEC 3 columns)")
    p.add_argument("--duration", type=float, default=12.0, help="valves-closed: duration, s")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args) -> int:
    return CASES[args.case](args)
