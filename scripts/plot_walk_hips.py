#!/usr/bin/env python
"""Hip-pitch figure of a walk: demand and actual hip angle, error, pump
command and PFCV poppet (predicted and actual, pressure mode shaded) for
several hip controllers side by side, from the shipped robot configuration
(models/robot_hip.toml, models/controller_robot.toml).

    python scripts/plot_walk_hips.py                       # docs/img/walk-hips.png
    python scripts/plot_walk_hips.py --steps 8 --side right --out /tmp/h.png
    python scripts/plot_walk_hips.py --controllers baseline,proposed,improved

Each controller walks the same plan (same seed); a controller whose robot
falls is drawn up to its fall (the title says so).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hydrobiped.robot import walk as wk  # noqa: E402
from hydrobiped.cli.walk import build_runlog, walk_summary  # noqa: E402
from hydrobiped.robot.hydraulic_hip import HydraulicHips  # noqa: E402
from hydrobiped.record.plots import plot_joint_runs  # noqa: E402

CONTROLLERS = ("baseline", "proposed", "improved")


def _args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=20, help="steps per walk (default 20)")
    p.add_argument("--seed", type=int, default=0, help="walk seed (default 0)")
    p.add_argument("--side", choices=("left", "right"), default="left",
                   help="hip to draw (default left)")
    p.add_argument("--controllers", default="baseline,proposed",
                   help="comma-separated controllers (default baseline,proposed)")
    p.add_argument("--out", default=str(ROOT / "docs" / "img" / "walk-hips.png"),
                   help="PNG to write (default docs/img/walk-hips.png)")
    a = p.parse_args(argv)
    names = [c for c in a.controllers.split(",") if c]
    bad = [c for c in names if c not in CONTROLLERS]
    if bad or not names:
        p.error(f"--controllers: unknown {', '.join(bad) or '(none)'} "
                f"(known: {', '.join(CONTROLLERS)})")
    if a.steps < 1:
        p.error("--steps must be >= 1")
    a.names = names
    return a


def walk_runlog(name: str, steps: int, seed: int):
    """(RunLog, summary) of one walk with the shipped hydraulic hips."""
    hips = HydraulicHips(name, seed=seed, n_steps=steps * 960 + 4000)
    res = wk.run_walk(steps=steps, hip_actuator=hips, seed=seed)
    s = walk_summary(res, name, "hydraulic")
    return build_runlog(res, hips, s, {"controller": name, "seed": seed},
                        res.score_start_s), s


def main(argv=None) -> int:
    a = _args(argv)
    runs, err, notes = {}, {}, []
    for name in a.names:
        log, s = walk_runlog(name, a.steps, a.seed)
        runs[name] = log
        err[name] = s["hip_pitch_max_err_deg"][a.side]
        if s["fell"]:
            notes.append(f"{name} fell at {s['fall_time_s']:.2f} s")
        print(f"{name}: fell {s['fell']}, steps {s['steps_completed']}, hip max error "
              f"{err[name]:.2f} deg ({a.side})", file=sys.stderr)
    title = f"walk, {a.steps} steps, seed {a.seed}: {a.side} hip pitch"
    if notes:
        title += " (" + "; ".join(notes) + ")"
    # the longest walk first: the figure draws the demand of the first run
    runs = dict(sorted(runs.items(), key=lambda kv: -kv[1].t.size))
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    plot_joint_runs(runs, out, title, joint=f"{a.side}_hip_pitch", max_err=err)
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
