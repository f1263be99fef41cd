"""hydrobiped bench CASE: experiments on the reference bench (docs/model.md, Bench)."""

from __future__ import annotations

import sys

import numpy as np

from hydrobiped.hydraulics.openloop import poppet_switches, simulate, static_state, valves_closed_inputs
from hydrobiped.cli.args import (Progress, add_integrator_argument, apply_integrator, count, number,
                      print_json, seed)
from hydrobiped.ident.dataset import write_dataset
from hydrobiped.params import load_model
from hydrobiped.runlog import columns_from_joint, columns_from_trace



def _valves_closed(args) -> int:
    """The paper's Fig. 7 test: valves 1a/1b closed, pump speed a sine with
    rising amplitude and frequency; prints poppet switch times and peaks."""
    model = apply_integrator(load_model(args.model), args)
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
        write_dataset(args.out, columns_from_trace(t, tr, u),
                      sidecar={"rig": "reference-bench", "description": "hydrobiped bench valves-closed",
                     "joint0_deg": 0.0, "pfcv_y0_mm": 0.0})
    _record(args, _trace_runlog(tr, model, args), "valves-closed")
    if args.json:
        print_json({"case": "valves-closed", "switches": rows, **peaks})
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
    from hydrobiped import __version__
    from hydrobiped.runlog import JointLog, RunLog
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
    from hydrobiped.errors import defer_sigint
    from hydrobiped.record.recording import record_run
    with defer_sigint():
        info = record_run(runlog, path)
    print(f"recorded {path} ({info.get('bytes', 0) / 1e6:.1f} MB)", file=sys.stderr)


def _models(args):
    base = load_model(args.model)
    model = apply_integrator(base, args)
    ctrl_model = load_model(args.controller_model) if args.controller_model else base
    from hydrobiped.control.controllers import load_controller_params
    return model, ctrl_model, load_controller_params(args.controller_params)


def _tracking(args) -> int:
    """One tracking case (sine-0.25, sine-0.5, walking) with every controller."""
    from hydrobiped.control import experiments as ex
    model, ctrl_model, params = _models(args)
    names = ex.CONTROLLER_NAMES if args.controller == "all" else (args.controller,)
    res, runs = {}, {}
    prog = Progress(f"bench {args.case}", len(names), quiet=args.quiet)
    for name in names:
        r = ex.run_case(args.case, name, model=model, ctrl_model=ctrl_model, params=params,
                        seed=args.seed, interruptible=True)
        r.meta["argv"] = " ".join(getattr(args, "argv", []))
        from hydrobiped import __version__
        r.meta["package_version"] = __version__
        runs[name] = r
        prog.advance(f"{name} done")
        _record(args, r, args.case, name if len(names) > 1 else None)
        if r.meta.get("interrupted"):
            print(f"hydrobiped: interrupted at t = {r.t[-1]:.3f} s; the recording holds "
                  "what ran", file=sys.stderr)
            return 130
    res = ex.case_result(runs)
    if args.plot:
        _plot(args.plot, args.case, runs)
    if args.out:
        r = runs["proposed" if "proposed" in runs else names[0]]
        j = r.joints["hip"]
        write_dataset(args.out, columns_from_joint(r.t, j),
                      sidecar={"rig": "reference-bench", "joint0_deg": float(np.degrees(j.theta[0])),
                     "pfcv_y0_mm": float(j.poppet_y[0] * 1e3),
                     "description": f"hydrobiped bench {args.case} ({r.meta['controller']})"})
    prog.close()
    if args.json:
        print_json({"cases": {args.case: res}})
        return 0
    c = ex.CASES[args.case]
    print(f"{args.case}: {c.description}; error scored over t = {c.window[0]:.2f}..{c.window[1]:.2f} s")
    for name in names:
        print(f"  {name:<9} max {res[name + '_max_err_deg']:6.2f} deg   "
              f"rms {res[name + '_rms_err_deg']:6.2f} deg   ({runs[name].meta['controller_label']})")
    _print_actuation(res["actuation"])
    if args.case in ex.PAPER:
        b, p = ex.PAPER[args.case]
        print(f"  paper     baseline {b:.1f} deg, proposed {p:.1f} deg")
    return 0


def _plot(path, case: str, runs: dict) -> None:
    from hydrobiped.record.plots import plot_joint_runs
    from hydrobiped.control import experiments as ex
    err = {k: r.summary["max_err_deg"] for k, r in runs.items()}
    plot_joint_runs(runs, path, f"bench {case}: {ex.CASES[case].description}", max_err=err)
    print(f"wrote {path}", file=sys.stderr)


def _print_actuation(act: dict) -> None:
    print("  actuation (per demand reversal: pump reversals, PFCV switches; fraction of time "
          "in pressure mode, at the speed limit; max command slew):")
    for name, a in act.items():
        print(f"    {name:<9} {a['pump_reversals_per_demand_reversal']:5.2f} "
              f"{a['pfcv_switches_per_demand_reversal']:5.2f}   "
              f"{a['pressure_mode_fraction']:6.3f} {a['speed_limit_fraction']:6.3f}   "
              f"{a['max_cmd_slew_rpm_per_s']:8.0f} rpm/s")


def _all(args) -> int:
    """The table of every tracking case."""
    from hydrobiped.control import experiments as ex
    model, ctrl_model, params = _models(args)
    runs = {} if args.plot else None
    out = ex.bench_all(model=model, ctrl_model=ctrl_model, params=params, seed=args.seed,
                       keep_runs=runs)
    if args.plot:
        import os
        os.makedirs(args.plot, exist_ok=True)
        for c, rr in runs.items():
            _plot(os.path.join(args.plot, f"bench-{c}.png"), c, rr)
    if args.json:
        print_json(out)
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
    print("baseline on an ideal PFCV (max error, deg): " + ", ".join(
        f"{c} {e['baseline_max_err_deg']:.2f}" for c, e in out["ideal_pfcv"].items()))
    for c, e in out["cases"].items():
        print(f"{c}:")
        _print_actuation(e["actuation"])
    return 0


def _tune(args) -> int:
    """Sweep eq. 11's V0/K over the paper's range on sine-0.25."""
    from hydrobiped.study import builtin
    model, _, _ = _models(args)
    with Progress("tune-v0k", 12, quiet=args.quiet) as prog:
        out = builtin.tune_v0k(model=model, controller=args.controller, progress=prog.counted,
                          workers=None)     # Ray, all cores
    if args.json:
        print_json(out)
        return 0
    print(f"tune-v0k on {out['case']} ({out['controller']}): V0/K mm^3/MPa -> max / rms error deg")
    for c in out["curve"]:
        print(f"  {c['v0_over_k_mm3_per_mpa']:7.1f}  {c['max_err_deg']:7.3f}  {c['rms_err_deg']:7.3f}")
    print(f"optimum {out['optimum_v0_over_k_mm3_per_mpa']:.1f} mm^3/MPa "
          f"(max error {out['optimum_max_err_deg']:.3f} deg); paper 86.7")
    return 0


def _robust(args) -> int:
    """Errors under plant/controller mismatch, seeded samples."""
    from hydrobiped.control import experiments as ex
    from hydrobiped.study import builtin
    model, _, _ = _models(args)
    names = ex.CONTROLLER_NAMES if args.controller == "all" else (args.controller,)
    kw = {} if args.seed is None else {"seed": args.seed}    # default: the study's own
    with Progress("robustness", args.samples, quiet=args.quiet) as prog:
        out = builtin.robustness(samples=args.samples, model=model, controllers=names,
                            progress=prog.counted, workers=None, **kw)   # Ray, all cores
    if args.json:
        print_json(out)
        return 0
    print(f"robustness: {out['samples']} samples, poppet mass/friction and bulk modulus "
          f"x U(0.7, 1.3), pressure noise {out['pressure_noise_mpa']} MPa; max error deg "
          "median / worst")
    print(f"{'case':<10} | " + " | ".join(f"{k:>13}" for k in names))
    for c, e in out["cases"].items():
        cells = [f"{e[k + '_max_err_deg_median']:5.2f} / {e[k + '_max_err_deg_worst']:5.2f}"
                 for k in names]
        print(f"{c:<10} | " + " | ".join(cells))
    return 0


CASES = {"valves-closed": _valves_closed, "sine-0.25": _tracking, "sine-0.5": _tracking,
         "walking": _tracking, "all": _all, "tune-v0k": _tune, "robustness": _robust}

CASE_HELP = {
    "valves-closed": "valves 1a/1b closed, pump sine of rising amplitude and frequency "
                     "(paper Fig. 7): poppet switch times, peak pressures",
    "sine-0.25": "closed loop, 20 deg sine at 0.25 Hz: max / RMS joint error per controller",
    "sine-0.5": "closed loop, 20 deg sine at 0.5 Hz",
    "walking": "closed loop, WABIAN-like hip-pitch pattern, 0.96 s per step",
    "all": "table of the three closed-loop cases, every controller, with the paper's figures",
    "tune-v0k": "sweep the pressure mode's V0/K over the paper's range on sine-0.25",
    "robustness": "errors under plant/controller mismatch (poppet mass, poppet friction, "
                  "bulk modulus x U(0.7, 1.3)), seeded samples",
}
TRACKING = ("sine-0.25", "sine-0.5", "walking")
# option -> the cases that use it; any other case given the option is an error
USED_BY = {
    "--duration": ("valves-closed",),
    "--samples": ("robustness",),
    "--seed": TRACKING + ("all", "robustness"),
    "--controller": TRACKING + ("tune-v0k", "robustness"),
    "--controller-model": TRACKING + ("all",),
    "--controller-params": TRACKING + ("all",),
    "--record": ("valves-closed",) + TRACKING,
    "--out": ("valves-closed",) + TRACKING,
    "--plot": TRACKING + ("all",),
}


def add_arguments(p):
    p.description = ("Experiments on the reference bench (the circuit and pendulum load of "
                     "models/reference_bench.toml). An option that the chosen case does not "
                     "use is an error.")
    p.epilog = "cases:\n" + "\n".join(f"  {k:<14} {v}" for k, v in CASE_HELP.items())
    p.add_argument("case", choices=list(CASES), metavar="CASE",
                   help="experiment to run: " + ", ".join(CASES) + " (see below)")
    p.add_argument("--model", help="plant model file (default models/reference_bench.toml)")
    p.add_argument("--controller-model", help="the controllers' own model file (default: "
                   "the plant's; cases " + ", ".join(USED_BY["--controller-model"]) + ")")
    p.add_argument("--controller-params", help="controller gains file "
                   "(default models/controller.toml; cases "
                   + ", ".join(USED_BY["--controller-params"]) + ")")
    p.add_argument("--controller", choices=["all", "baseline", "proposed", "improved"],
                   help="which controller (default all; tune-v0k: proposed, or improved)")
    p.add_argument("--seed", type=seed, help="sensor-noise seed, >= 0 (default 0; "
                   "robustness: 1, its samples' seeds are derived from it)")
    p.add_argument("--samples", type=count(1, 10000, "sample count"),
                   help="robustness: number of mismatch samples, >= 1 (default 20)")
    p.add_argument("--duration", type=number(0.1, 600.0, "s"),
                   help="valves-closed: duration, 0.1..600 s (default 12)")
    p.add_argument("--record", metavar="FILE.rrd",
                   help="Rerun recording of the run (default bench-CASE.rrd; with several "
                        "controllers FILE-CONTROLLER.rrd each). The studies all, tune-v0k and "
                        "robustness are not recorded: record their cases one by one")
    p.add_argument("--no-record", action="store_true", help="do not write a recording")
    p.add_argument("--out", metavar="DATA.csv",
                   help="write the run's signals as a dataset (CSV + JSON sidecar)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_integrator_argument(p)
    p.add_argument("--plot", metavar="FILE.png|DIR",
                   help="tracking cases: figure (angle, error, pump, poppet; pressure mode "
                        "shaded) of every controller; with all: a directory of "
                        "bench-CASE.png")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _resolve(args) -> None:
    """Reject options the case does not use; fill in the defaults."""
    from hydrobiped.cli.args import check_not_inputs, check_output, check_suffix, reject_unused
    from hydrobiped.errors import UserError
    reject_unused(args, "bench", args.case, USED_BY)
    if args.case == "tune-v0k" and args.controller in ("all", "baseline"):
        raise UserError(f"--controller {args.controller}: tune-v0k tunes the pressure mode's "
                        "V0/K, which only proposed and improved have")
    check_suffix("--out", args.out, ".csv", "dataset")
    check_suffix("--record", args.record, ".rrd", "recording")
    check_output("--out", args.out)
    if args.case in USED_BY["--record"]:
        check_output("--record", _record_path(args, args.case))
    side = str(args.out)[:-4] + ".json" if args.out else None
    check_not_inputs({"--out": args.out, "--out sidecar": side, "--record": args.record},
                     {"--model": args.model, "--controller-model": args.controller_model,
                      "--controller-params": args.controller_params})
    args.controller = args.controller or ("proposed" if args.case == "tune-v0k" else "all")
    args.duration = 12.0 if args.duration is None else args.duration
    args.samples = 20 if args.samples is None else args.samples
    if args.seed is None and args.case != "robustness":
        args.seed = 0


def run(args) -> int:
    _resolve(args)
    if not args.no_record and args.case not in ("all", "tune-v0k", "robustness"):
        from hydrobiped.record import recording  # noqa: F401  (import rerun before the run, not after)
    return CASES[args.case](args)
