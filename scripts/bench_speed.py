"""Benchmark: speed of the reference circuit on the bench (issue 2).

Measures, as medians over repeats in one run:
* the cost of one plant step (``Circuit.step``, 1 ms control period) in us;
* simulated seconds per wall-clock second of the bench open-loop
  (``bench.simulate``, compiled loop) and driven step by step from Python
  (how a controller drives it);
* a baseline measured in the same run: one ``mujoco.mj_step`` of a small
  pendulum model (1 ms), so ratios survive a noisy machine.

    python scripts/bench_speed.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from hydrobiped.bench import simulate, valves_closed_inputs
from hydrobiped.circuit import Circuit
from hydrobiped.experiments import CASES, run_case
from hydrobiped.params import load_model

PENDULUM = """<mujoco><option timestep="0.001"/><worldbody>
<body><joint type="hinge" axis="0 1 0" damping="0.5"/>
<geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" mass="10"/></body>
</worldbody></mujoco>"""


def median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--model", help="model file")
    a = ap.parse_args()
    model = load_model(a.model)
    t, u = valves_closed_inputs(duration=12.0)
    simulate(model, t[:10], u[:10])            # compile

    c = Circuit(model)
    n_steps = 5000
    cmds = 800.0 * np.sin(np.arange(n_steps) * 2e-3 * np.pi)

    def stepped():
        c.reset()
        for k in range(n_steps):
            c.step(cmds[k], 0.6, 0.6)
    stepped()

    mm = mujoco.MjModel.from_xml_string(PENDULUM)
    md = mujoco.MjData(mm)

    def mj():
        for _ in range(n_steps):
            mujoco.mj_step(mm, md)

    run_case("walking", "proposed", model=model)          # compile
    closed = {name: median_time(lambda name=name: run_case("sine-0.25", name, model=model),
                                a.repeats)
              for name in ("baseline", "proposed", "improved")}
    sim_wall = median_time(lambda: simulate(model, t, u), a.repeats)
    step_wall = median_time(stepped, a.repeats)
    mj_wall = median_time(mj, a.repeats)
    sub = int(np.ceil(model.integration.control_period / model.integration.max_substep))
    print(f"reference circuit, control period {model.integration.control_period * 1e3:g} ms, "
          f"{sub} sub-steps of {model.integration.max_substep * 1e6:g} us; medians of "
          f"{a.repeats}")
    print(f"  bench open-loop (compiled loop): {12.0 / sim_wall:8.1f} x real time")
    print(f"  plant step from Python:          {step_wall / n_steps * 1e6:8.2f} us/step "
          f"= {n_steps * 1e-3 / step_wall:6.1f} x real time")
    dur = CASES["sine-0.25"].duration
    for name, w in closed.items():
        print(f"  closed loop sine-0.25, {name:<9} {dur / w:8.1f} x real time "
              f"({w / (dur * 1e3) * 1e6:.1f} us per 1 ms step incl. controller and logging)")
    print(f"  baseline mj_step (pendulum):     {mj_wall / n_steps * 1e6:8.2f} us/step")
    print(f"  ratio plant step / mj_step:      {step_wall / mj_wall:8.1f}")


if __name__ == "__main__":
    main()
