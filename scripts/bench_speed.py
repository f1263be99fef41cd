"""Benchmark: speed of the reference circuit on the bench (issue 2).

Measures, as medians over repeats in one run:
* the cost of one plant step (``Circuit.step``, 1 ms control period) in us;
* simulated seconds per wall-clock second of the bench open-loop
  (``bench.simulate``, compiled loop) and driven step by step from Python
  (how a controller drives it);
* a baseline measured in the same run: one ``mujoco.mj_step`` of a small
  pendulum model (1 ms), so ratios survive a noisy machine;
* the bench open loop also per CPU second of this process (process time),
  which a loaded machine disturbs less than wall time;
* each of the above (except mj_step) with both integrators, explicit (the
  reference) and implicit (docs/circuit.md, "Integrators"), in the same run,
  and the ratio implicit / explicit.

    python scripts/bench_speed.py [--repeats 7] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco
import numpy as np

from hydrobiped.hydraulics.openloop import simulate, valves_closed_inputs
from hydrobiped.hydraulics.circuit import Circuit, with_integrator
from hydrobiped.control.experiments import CASES, run_case
from hydrobiped.params import load_model

PENDULUM = """<mujoco><option timestep="0.001"/><worldbody>
<body><joint type="hinge" axis="0 1 0" damping="0.5"/>
<geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" mass="10"/></body>
</worldbody></mujoco>"""


def median_time(fn, repeats, clock=time.perf_counter):
    ts = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        ts.append(clock() - t0)
    return statistics.median(ts)


def measure(model, repeats, t, u, n_steps, cmds):
    """Medians (s) of the bench open loop, the stepped plant and the closed
    loop sine-0.25 of each controller, for one model."""
    simulate(model, t[:10], u[:10])            # compile
    c = Circuit(model)

    def stepped():
        c.reset()
        for k in range(n_steps):
            c.step(cmds[k], 0.6, 0.6)
    stepped()
    run_case("walking", "proposed", model=model)          # compile
    closed = {name: median_time(lambda name=name: run_case("sine-0.25", name, model=model),
                                repeats)
              for name in ("baseline", "proposed", "improved")}
    return {"sim": median_time(lambda: simulate(model, t, u), repeats),
            "sim_cpu": median_time(lambda: simulate(model, t, u), repeats, time.process_time),
            "step": median_time(stepped, repeats), "closed": closed}


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--model", help="model file")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    a = ap.parse_args()
    model = load_model(a.model)
    t, u = valves_closed_inputs(duration=12.0)
    n_steps = 5000
    cmds = 800.0 * np.sin(np.arange(n_steps) * 2e-3 * np.pi)
    mm = mujoco.MjModel.from_xml_string(PENDULUM)
    md = mujoco.MjData(mm)

    def mj():
        for _ in range(n_steps):
            mujoco.mj_step(mm, md)

    res = {name: measure(with_integrator(model, name), a.repeats, t, u, n_steps, cmds)
           for name in ("explicit", "implicit")}
    mj_wall = median_time(mj, a.repeats)
    dur = CASES["sine-0.25"].duration
    out = {"repeats": a.repeats, "mj_step_us": mj_wall / n_steps * 1e6}
    for name, r in res.items():
        out[f"bench_open_loop_rtf_{name}"] = 12.0 / r["sim"]
        out[f"bench_open_loop_rtf_cpu_{name}"] = 12.0 / r["sim_cpu"]
        out[f"plant_step_us_{name}"] = r["step"] / n_steps * 1e6
        out[f"plant_step_over_mj_step_{name}"] = r["step"] / mj_wall
        for c, w in r["closed"].items():
            out[f"closed_loop_sine025_rtf_{c}_{name}"] = dur / w
    out["bench_open_loop_rtf"] = out["bench_open_loop_rtf_explicit"]
    out["bench_open_loop_ratio_implicit_over_explicit"] = res["explicit"]["sim"] / res["implicit"]["sim"]
    out["plant_step_ratio_implicit_over_explicit"] = res["explicit"]["step"] / res["implicit"]["step"]
    if a.json:
        print(json.dumps(out, indent=1))
        return
    sub = int(np.ceil(model.integration.control_period / model.integration.max_substep))
    print(f"reference circuit, control period {model.integration.control_period * 1e3:g} ms; "
          f"explicit: {sub} sub-steps of {model.integration.max_substep * 1e6:g} us, implicit: "
          f"TR-BDF2 sub-steps of <= 1 ms; medians of {a.repeats}")
    for name in ("explicit", "implicit"):
        print(f"  [{name}] bench open-loop (compiled loop): "
              f"{out[f'bench_open_loop_rtf_{name}']:8.1f} x real time")
        print(f"  [{name}] the same per CPU second:         "
              f"{out[f'bench_open_loop_rtf_cpu_{name}']:8.1f} x (process time; less "
              "sensitive to a loaded machine)")
        print(f"  [{name}] plant step from Python:          {out[f'plant_step_us_{name}']:8.2f} "
              f"us/step = {1e3 / out[f'plant_step_us_{name}']:6.1f} x real time")
        for c in ("baseline", "proposed", "improved"):
            print(f"  [{name}] closed loop sine-0.25, {c:<9} "
                  f"{out[f'closed_loop_sine025_rtf_{c}_{name}']:8.1f} x real time")
    print(f"  baseline mj_step (pendulum):     {out['mj_step_us']:8.2f} us/step")
    print(f"  ratio plant step / mj_step:      explicit {out['plant_step_over_mj_step_explicit']:.1f}, "
          f"implicit {out['plant_step_over_mj_step_implicit']:.1f}")
    print(f"  speed-up implicit / explicit:    bench open loop "
          f"{out['bench_open_loop_ratio_implicit_over_explicit']:.2f}x, plant step "
          f"{out['plant_step_ratio_implicit_over_explicit']:.2f}x")


if __name__ == "__main__":
    main()
