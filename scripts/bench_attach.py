"""Per-step cost of hydrobiped.attach with the walk's two hydraulic hips.

    python scripts/bench_attach.py [--steps 5000] [--repeats 5]

The robot (hydrobiped/models/wabian.xml) without gravity, both hip-pitch
joints attached (robot_hip circuit, proposed controller, robot gains), the
demand a 0.2 rad sine.  Prints medians over the repeats of: plain mj_step,
mj_step with the two attached hips (one mjcb_control call, one compiled call
for both), and, for comparison, the walk's per-hip protocol
(HydraulicHips.torque, twice per step: since issue 11 the same attach kernel,
one joint per call) on the same joint motion and demands.
The cost of the circuit and controller depends on what they do (pressure
mode, relief valves), so compare figures from one run only.
"""

import argparse
import math
import statistics
import time

import mujoco
import numpy as np

import hydrobiped
from hydrobiped.robot.hydraulic_hip import HydraulicHips

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--steps", type=int, default=5000)
ap.add_argument("--repeats", type=int, default=5)
args = ap.parse_args()

m = mujoco.MjModel.from_xml_path(str(hydrobiped.models_dir() / "wabian.xml"))
m.opt.gravity[:] = 0.0
HIPS = ("left_hip_pitch", "right_hip_pitch")


def plain():
    d = mujoco.MjData(m)
    t0 = time.perf_counter()
    for _ in range(args.steps):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / args.steps


LOGS = {}


def attached():
    d = mujoco.MjData(m)
    joint = hydrobiped.HydraulicJoint(circuit="robot_hip", controller="proposed")
    with hydrobiped.attach(m, {h: joint for h in HIPS}, n_steps=args.steps) as hyd:
        for h in HIPS:
            hyd.demand[h] = lambda t: (0.2 * math.sin(t), 0.2 * math.cos(t), -0.2 * math.sin(t))
        t0 = time.perf_counter()
        for _ in range(args.steps):
            mujoco.mj_step(m, d)
        dt = (time.perf_counter() - t0) / args.steps
    LOGS.update({h: hyd.log(h) for h in HIPS})
    return dt


def fused_hips():
    """The same joint motion and demands (from the attached run's log)."""
    hips = HydraulicHips("proposed", n_steps=args.steps)
    t = np.arange(args.steps) * 1e-3
    rows = [(s, np.concatenate([[0.0], LOGS[h]["theta"][:-1]]), LOGS[h]["theta_d"])
            for s, h in zip(("left", "right"), HIPS)]
    t0 = time.perf_counter()
    for k in range(args.steps):
        for side, th, thd in rows:
            hips.torque(side, t[k], th[k], 0.0, thd[k], 0.0, 1e-3)
    return (time.perf_counter() - t0) / args.steps


attached()        # compile / load the kernels
res = {f.__name__: statistics.median(f() for _ in range(args.repeats))
       for f in (plain, attached, fused_hips)}
print(f"plain mj_step                      {res['plain'] * 1e6:7.1f} us/step")
print(f"mj_step + 2 attached hips          {res['attached'] * 1e6:7.1f} us/step "
      f"(hydraulics {1e6 * (res['attached'] - res['plain']):.1f} us)")
print(f"HydraulicHips.torque, both hips    {res['fused_hips'] * 1e6:7.1f} us/step")
