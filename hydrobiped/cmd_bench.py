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
    _record(args, _trace_runlog(tr, model, args), "valves-closed")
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


def _trace_runlog(tr, model, args):
    """RunLog of an open-loop bench trace (no controller: no demand, no prediction)."""
    from . import __version__
    from .runlog import JointLog, RunLog
    n = tr.t.size
    nan = np.full(n, np.nan)
    c = model.cylinder
    force = tr.p_c * c.cap_area - tr.p_r * c.rod_area
    j = JointLog(p_a=tr.p_a, p_b=tr.p_b, p_cap=tr.p_c, p_rod=tr.p_r, poppet_y=tr.y,
                 poppet_y_pred=nan, mode=np.zeros(n, dtype=np.int8),
                 pump_speed_cmd=tr.u[:, 0].copy(), pump_speed=tr.n, valve_1a=tr.u[:, 1].copy(),
                 valve_1b=tr.u[:, 2].copy(), x=tr.x, force=force, theta_demand=tr.theta.copy(),
                 theta=tr.theta)
    meta = {"argv": " ".join(getattr(args, "argv", [])), "case": args.case,
            "controller": "none (open loop)", "seed": args.seed,
            "package_version": __version__, "model": model.source}
    return RunLog(kind="bench", t=tr.t, joints={"hip": j}, window=(0.0, float(tr.t[-1])),
                  meta=meta, summary={})


def _record_path(args, case: str, controller: str | None = None):
    """The recording file of a run: --record (default bench-<case>.rrd); with
    several controllers in one command, one file per controller."""
    if args.no_record:
        return None
    base = args.record or f"bench-{case}.rrd"
    if controller is None:
        return base
    stem = base[:-4] if base.endswith(".rrd") else base
    return f"{stem}-{controller}.rrd"


def _record(args, runlog, case: str, controller: str | None = None) -> None:
    path = _record_path(args, case, controller)
    if path is None:
        return
    from .errors import defer_sigint
    from .recording import record_run
    with defer_sigint():
        info = record_run(runlog, path)
    print(f"recorded {path} ({info.get('bytes', 0) / 1e6:.1f} MB)", file=sys.stderr)


def _models(args):
    model = load_model(args.model)
    ctrl_model = load_model(args.controller_model) if args.controller_model else model
    from .controllers import load_controller_params
    return model, ctrl_model, load_controller_params(args.controller_params)


def _tracking(args) -> int:
    """One tracking case (sine-0.25, sine-0.5, walking) with every controller."""
    from . import experiments as ex
    model, ctrl_model, params = _models(args)
    names = ex.CONTROLLER_NAMES if args.controller == "all" else (args.controller,)
    res, runs = {}, {}
    for name in names:
        print(f"bench {args.case}: {name} ...", file=sys.stderr, flush=True)
        r = ex.run_case(args.case, name, model=model, ctrl_model=ctrl_model, params=params,
                        seed=args.seed, interruptible=True)
        r.meta["argv"] = " ".join(getattr(args, "argv", []))
        from . import __version__
        r.meta["package_version"] = __version__
        runs[name] = r
        res[f"{name}_max_err_deg"] = r.summary["max_err_deg"]
        res[f"{name}_rms_err_deg"] = r.summary["rms_err_deg"]
        _record(args, r, args.case, name if len(names) > 1 else None)
        if r.meta.get("interrupted"):
            print(f"hydrobiped: interrupted at t = {r.t[-1]:.3f} s; the recording holds "
                  "what ran", file=sys.stderr)
            return 130
    if args.out:
        r = runs["proposed" if "proposed" in runs else names[0]]
        j = r.joints["hip"]
        write_dataset(args.out, {
            "time_s": r.t, "pump_speed_cmd_rpm": j.pump_speed_cmd, "p_a_mpa": j.p_a / 1e6,
            "p_b_mpa": j.p_b / 1e6, "valve_1a_cmd": j.valve_1a, "valve_1b_cmd": j.valve_1b,
            "p_cap_mpa": j.p_cap / 1e6, "p_rod_mpa": j.p_rod / 1e6,
            "joint_deg": np.degrees(j.theta), "joint_demand_deg": np.degrees(j.theta_demand),
            "pump_speed_rpm": j.pump_speed, "pfcv_y_mm": j.poppet_y * 1e3},
            sidecar={"rig": "reference-bench", "joint0_deg": float(np.degrees(j.theta[0])),
                     "pfcv_y0_mm": float(j.poppet_y[0] * 1e3),
                     "description": f"hydrobiped bench {args.case} ({r.meta['controller']})"})
    if args.json:
        print(json.dumps({"cases": {args.case: res}}, indent=2))
        return 0
    c = ex.CASES[args.case]
    print(f"{args.case}: {c.description}; error scored over t = {c.window[0]:.2f}..{c.window[1]:.2f} s")
    for name in names:
        print(f"  {name:<9} max {res[name + '_max_err_deg']:6.2f} deg   "
              f"rms {res[name + '_rms_err_deg']:6.2f} deg   ({runs[name].meta['controller_label']})")
    if args.case in ex.PAPER:
        b, p = ex.PAPER[args.case]
        print(f"  paper     baseline {b:.1f} deg, proposed {p:.1f} deg")
    return 0


def _all(args) -> int:
    """The table of every tracking case."""
    from . import experiments as ex
    model, ctrl_model, params = _models(args)
    out = ex.bench_all(model=model, ctrl_model=ctrl_model, params=params, seed=args.seed)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{'case':<10} | {'baseline':>8} | {'proposed':>8} | {'improved':>8} | "
          f"{'paper baseline':>14} | {'paper proposed':>14}   (max error, deg)")
    for c, e in out["cases"].items():
        print(f"{c:<10} | {e['baseline_max_err_deg']:8.2f} | {e['proposed_max_err_deg']:8.2f} | "
              f"{e['improved_max_err_deg']:8.2f} | {e['paper_baseline_max_err_deg']:14.1f} | "
              f"{e['paper_proposed_max_err_deg']:14.1f}")
    print("rms error, deg: " + "; ".join(
        f"{c} {e['baseline_rms_err_deg']:.2f}/{e['proposed_rms_err_deg']:.2f}/"
        f"{e['improved_rms_err_deg']:.2f}" for c, e in out["cases"].items()))
    return 0


def _tune(args) -> int:
    """Sweep eq. 11's V0/K over the paper's range on sine-0.25."""
    from . import experiments as ex
    model, _, _ = _models(args)
    out = ex.tune_v0k(model=model, progress=ex.stderr_progress, workers=None)  # Ray, all cores
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"tune-v0k on {out['case']} ({out['controller']}): V0/K mm^3/MPa -> max / rms error deg")
    for c in out["curve"]:
        print(f"  {c['v0_over_k_mm3_per_mpa']:7.1f}  {c['max_err_deg']:7.3f}  {c['rms_err_deg']:7.3f}")
    print(f"optimum {out['optimum_v0_over_k_mm3_per_mpa']:.1f} mm^3/MPa "
          f"(max error {out['optimum_max_err_deg']:.3f} deg); paper 86.7")
    return 0


def _robust(args) -> int:
    """Errors under plant/controller mismatch, seeded samples."""
    from . import experiments as ex
    model, _, _ = _models(args)
    out = ex.robustness(samples=args.samples, seed=args.seed or 1, model=model,
                        progress=ex.stderr_progress, workers=None)  # Ray, all cores
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"robustness: {out['samples']} samples, poppet mass/friction and bulk modulus "
          f"x U(0.7, 1.3), pressure noise {out['pressure_noise_mpa']} MPa; max error deg "
          "median / worst")
    print(f"{'case':<10} | {'baseline':>13} | {'proposed':>13} | {'improved':>13}")
    for c, e in out["cases"].items():
        cells = [f"{e[k + '_max_err_deg_median']:5.2f} / {e[k + '_max_err_deg_worst']:5.2f}"
                 for k in ex.CONTROLLER_NAMES]
        print(f"{c:<10} | " + " | ".join(cells))
    return 0


CASES = {"valves-closed": _valves_closed, "sine-0.25": _tracking, "sine-0.5": _tracking,
         "walking": _tracking, "all": _all, "tune-v0k": _tune, "robustness": _robust}


def add_arguments(p):
    p.add_argument("case", choices=list(CASES) , help="experiment to run")
    p.add_argument("--model", help="model file (default models/reference_bench.toml)")
    p.add_argument("--controller-model", help="the controllers' own model file "
                   "(default: the plant's)")
    p.add_argument("--controller-params", help="controller gains file "
                   "(default models/controller.toml)")
    p.add_argument("--controller", default="all",
                   choices=["all", "baseline", "proposed", "improved"],
                   help="tracking cases: which controller (default all)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    p.add_argument("--samples", type=int, default=20, help="robustness: number of samples")
    p.add_argument("--record", metavar="FILE.rrd",
                   help="Rerun recording of the run (default bench-CASE.rrd; with several "
                        "controllers FILE-CONTROLLER.rrd each). The studies all, tune-v0k and "
                        "robustness are not recorded: record their cases one by one")
    p.add_argument("--no-record", action="store_true", help="do not write a recording")
    p.add_argument("--out", help="write the run's signals as a dataset CSV (SPEC 3 columns)")
    p.add_argument("--duration", type=float, default=12.0, help="valves-closed: duration, s")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args) -> int:
    if not args.no_record and args.case not in ("all", "tune-v0k", "robustness"):
        from . import recording  # noqa: F401  (import rerun before the run, not after)
    return CASES[args.case](args)
