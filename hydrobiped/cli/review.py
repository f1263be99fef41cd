"""hydrobiped review FILE.rrd: the run's summary, computed from the recording."""

from __future__ import annotations

import math
import sys

from hydrobiped.cli.args import print_json



def add_arguments(p) -> None:
    p.add_argument("file", help="recording written by 'hydrobiped walk' / 'hydrobiped bench'")
    p.add_argument("--json", action="store_true",
                   help="print the summary as JSON (same keys as the run's --json where "
                        "they overlap)")
    p.add_argument("--partial", action="store_true",
                   help="also read a recording whose writer never closed it (NAME.partial "
                        "left by a killed run): summary of the whole chunks it holds")


def _f(x, fmt="{:.3f}") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt.format(x)


def run(args) -> int:
    from hydrobiped.record import recording as R
    from hydrobiped.record.review import summarize_recording
    s = summarize_recording(args.file, allow_incomplete=args.partial)
    if args.json:
        print_json(s)
        return 0
    w = s["window_s"]
    print(f"{args.file}: {s['kind']} run, {s['duration_s']:.3f} s, {s['samples']} samples, "
          f"recording {s['recording_status']}")
    print(f"scoring window {_f(w[0])} .. {_f(w[1])} s")
    hdr = (f"{'joint':<16} {'max err':>8} {'rms err':>8} {'p-mode s':>9} {'switches':>8} "
           f"{'peak p_A':>8} {'p_B':>6} {'p_cap':>6} {'p_rod':>6}")
    print(hdr)
    print(f"{'':<16} {'deg':>8} {'deg':>8} {'':>9} {'':>8} {'MPa':>8}")
    for name, j in s["joints"].items():
        pk = j[R.K_PEAK]
        print(f"{name:<16} {_f(j[R.K_MAX_ERR]):>8} {_f(j[R.K_RMS_ERR]):>8} "
              f"{_f(j[R.K_PRESSURE_TIME]):>9} {j[R.K_SWITCHES]:>8} "
              f"{_f(pk['p_a'], '{:.2f}'):>8} {_f(pk['p_b'], '{:.2f}'):>6} "
              f"{_f(pk['p_cap'], '{:.2f}'):>6} {_f(pk['p_rod'], '{:.2f}'):>6}")
    if s["kind"] == "walk":
        fell = s.get(R.K_FELL)
        fell_s = "unknown" if fell is None else ("yes" if fell else "no")
        print(f"walk: steps completed {s.get(R.K_STEPS) if s.get(R.K_STEPS) is not None else '?'}"
              f", fell: {fell_s}")
    sys.stdout.flush()
    return 0
