"""hydrobiped make-data --scenario S [--effect NAME=VALUE ...] --out DATA.csv"""

from __future__ import annotations

import sys
from pathlib import Path

from hydrobiped.cli.args import check_not_inputs, check_output, print_json, seed
from hydrobiped.ident.dataset import sidecar_path, write_dataset
from hydrobiped.ident.effects import EFFECT_NAMES, SCENARIOS, get_effect, parse_effect_spec
from hydrobiped.errors import UserError
from hydrobiped.params import load_model
from hydrobiped.ident.synth import (DEFAULT_NOISE_MPA, JOINT_NOISE_DEG, PRESSURE_COLUMNS, RIG_CONSTANTS,
                    SPEED_NOISE_RPM, make_dataset)


_EFFECT_HELP = ", ".join(
    f"{e.name}=" + ",".join(p.name for p in e.params) for e in
    (get_effect(n) for n in EFFECT_NAMES))


def add_arguments(p):
    p.description = (
        "Simulate a reference-bench scenario with the model (and any catalogue effects "
        "switched on), add seeded Gaussian sensor noise and write a dataset in the "
        "data format (docs/model.md) (CSV + JSON sidecar). Scenarios: valves-closed (valves shut, "
        "pump sine with rising amplitude and frequency), bench-open-loop (valves open, "
        "pendulum load, zero-mean sum-of-cosines pump speed). Channels: p_a, p_b, p_cap, "
        "p_rod (noise --noise-mpa), joint_deg (noise "
        f"{JOINT_NOISE_DEG} deg), pump_speed_rpm (actual speed, noise {SPEED_NOISE_RPM} "
        "rpm) and the commands. The true effects are recorded in the sidecar key "
        "'synthetic' (diagnose ignores it).")
    p.add_argument("--scenario", required=True, choices=SCENARIOS)
    p.add_argument("--effect", action="append", default=[], metavar="NAME=VALUE",
                   help=f"switch an effect on, values in SI ({_EFFECT_HELP}); "
                        "repeatable, e.g. --effect motor_lag=0.03 "
                        "--effect cylinder_friction=40,200")
    p.add_argument("--noise-mpa", type=float, default=DEFAULT_NOISE_MPA,
                   help=f"pressure noise standard deviation, MPa (default {DEFAULT_NOISE_MPA})")
    p.add_argument("--seed", type=seed, default=0, help="noise seed, >= 0 (default 0)")
    p.add_argument("--duration", type=float, default=12.0, help="s (default 12)")
    p.add_argument("--rate", type=float, default=1000.0, help="sample rate, Hz (default 1000)")
    p.add_argument("--bulk-modulus-scale", type=float, default=1.0,
                   help="multiply the data model's bulk modulus (a nuisance mismatch "
                        "against the nominal model; default 1)")
    p.add_argument("--model", help="model file (default models/reference_bench.toml)")
    p.add_argument("--out", required=True, help="output CSV (sidecar written next to it)")
    p.add_argument("--json", action="store_true",
                   help="print what was written (files, samples, scenario, effects, noise, "
                        "seed) as JSON")
    _add_bench_arguments(p)


def _add_bench_arguments(p):
    """Options that make the data bench-like (issue 13)."""
    p.add_argument("--rig", action="append", default=[], metavar="NAME=FACTOR",
                   help="scale a rig constant of the data's model ("
                        + ", ".join(RIG_CONSTANTS) + "; the sidecar keeps stating the "
                        "nominal load mass); repeatable, e.g. --rig bulk_modulus=1.08")
    p.add_argument("--pressure-offset", action="append", default=[], metavar="COLUMN=MPA",
                   help="constant offset of a pressure sensor (" + ", ".join(PRESSURE_COLUMNS)
                        + "); repeatable")
    p.add_argument("--noise-tau", type=float, default=0.0, metavar="S",
                   help="correlation time of the (first-order Gauss-Markov) noise, s "
                        "(default 0: white)")
    p.add_argument("--joint-noise-deg", type=float, default=JOINT_NOISE_DEG,
                   help=f"joint angle noise sd, deg (default {JOINT_NOISE_DEG})")
    p.add_argument("--substep", type=float, default=None, metavar="S",
                   help="the data model's integration sub-step, s (default: the model "
                        "file's)")


def _pairs(items, option: str, known, lo: float, hi: float) -> dict:
    out = {}
    for spec in items:
        name, sep, val = spec.partition("=")
        name = name.strip()
        if name not in known or not sep:
            raise UserError(f"{option} {spec}: expected NAME=VALUE with NAME one of "
                            f"{', '.join(known)}")
        try:
            v = float(val)
        except ValueError:
            raise UserError(f"{option} {spec}: not a number: {val!r}") from None
        if not (lo <= v <= hi):
            raise UserError(f"{option} {spec}: {v:g} out of range {lo:g}..{hi:g}")
        out[name] = v
    return out


def _bench_options(args) -> dict:
    if not (0.0 <= args.noise_tau <= 1.0):
        raise UserError(f"--noise-tau must be in 0..1 s, got {args.noise_tau:g}")
    if not (0.0 <= args.joint_noise_deg < 10.0):
        raise UserError(f"--joint-noise-deg must be in 0..10 deg, got {args.joint_noise_deg:g}")
    if args.substep is not None and not (1e-7 <= args.substep <= 1e-4):
        raise UserError(f"--substep must be in 1e-7..1e-4 s, got {args.substep:g}")
    return {"rig": _pairs(args.rig, "--rig", RIG_CONSTANTS, 0.2, 5.0),
            "offsets_mpa": _pairs(args.pressure_offset, "--pressure-offset",
                                  PRESSURE_COLUMNS, -10.0, 10.0),
            "noise_tau": args.noise_tau, "joint_noise_deg": args.joint_noise_deg,
            "max_substep": args.substep}


def run(args) -> int:
    effects = {}
    for spec in args.effect:
        try:
            e, vals = parse_effect_spec(spec)
        except ValueError as exc:
            raise UserError(f"--effect {spec}: {exc}") from None
        if e.name in effects:
            raise UserError(f"--effect {spec}: effect {e.name!r} given twice")
        effects[e.name] = vals
    if not (args.noise_mpa >= 0.0 and args.noise_mpa < 10.0):
        raise UserError(f"--noise-mpa must be in 0..10 MPa, got {args.noise_mpa:g}")
    if not (0.1 <= args.duration <= 600.0):
        raise UserError(f"--duration must be in 0.1..600 s, got {args.duration:g}")
    if not (10.0 <= args.rate <= 10000.0):
        raise UserError(f"--rate must be in 10..10000 Hz, got {args.rate:g}")
    if not (0.2 <= args.bulk_modulus_scale <= 5.0):
        raise UserError(f"--bulk-modulus-scale must be in 0.2..5, got "
                        f"{args.bulk_modulus_scale:g}")
    if not str(args.out).endswith(".csv"):
        raise UserError(f"--out {args.out}: the dataset file name must end in .csv")
    bench = _bench_options(args)
    check_output("--out", args.out)
    check_not_inputs({"--out": args.out, "--out sidecar": sidecar_path(Path(args.out))},
                     {"--model": args.model})
    model = load_model(args.model)
    cols, side, _ = make_dataset(model, args.scenario, effects, args.noise_mpa, args.seed,
                                 args.duration, 1.0 / args.rate, args.bulk_modulus_scale,
                                 args.out, **bench)
    _check_plausible(args, cols, model)
    write_dataset(args.out, cols, side)
    if args.json:
        print_json({"out": str(args.out), "sidecar": str(sidecar_path(Path(args.out))),
                    "samples": len(cols["time_s"]), "duration_s": args.duration,
                    "scenario": args.scenario, "effects": effects,
                    "noise_mpa": args.noise_mpa, "seed": args.seed})
        return 0
    eff = ", ".join(f"{k}(" + ", ".join(f"{n}={v:g}" for n, v in d.items()) + ")"
                    for k, d in effects.items()) or "none"
    print(f"wrote {args.out} ({len(cols['time_s'])} samples, {args.duration:g} s, "
          f"scenario {args.scenario}, effects: {eff}, noise {args.noise_mpa:g} MPa, "
          f"seed {args.seed})")
    sys.stdout.flush()
    return 0


def _check_plausible(args, cols, model) -> None:
    """The data must pass the checks replay and diagnose apply when reading it
    (e.g. a large --noise-mpa can push pressures past the relief margin)."""
    from hydrobiped.ident.plausible import first_violation, limits_of
    bad = first_violation(cols, limits_of(model))
    if bad is not None:
        c, k, v, lo, hi = bad
        raise UserError(f"--out {args.out}: not written: the generated column {c!r} reaches "
                        f"{v:g} at sample {k} (t = {cols['time_s'][k]:g} s), outside the "
                        f"plausible {lo:.4g}..{hi:.4g} that reading a dataset checks; "
                        f"lower --noise-mpa ({args.noise_mpa:g}) or the effects")
