"""A hydraulic elbow on a two-link arm, in plain MuJoCo.

    python scripts/example_attach.py [--controller proposed] [--seconds 4]

The arm (hydrobiped/models/hydraulic_arm.xml) has a position-servoed shoulder
and a torque motor on the elbow.  hydrobiped.attach() puts the hydraulic
circuit and its controller behind that motor; then every mujoco.mj_step()
steps the circuit too.  The elbow follows a 0.5 Hz sine while the shoulder
swings, and the script prints the tracking error, what the drive was asked
and the peak pressures (default gains: models/controller_attach.toml, a
50,000 rpm/s drive tuned for this arm by scripts/tune_attach.py).
"""

import argparse
import math

import mujoco
import numpy as np

import hydrobiped

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--controller", default="proposed", choices=("baseline", "proposed", "improved"))
ap.add_argument("--seconds", type=float, default=4.0)
args = ap.parse_args()

m = mujoco.MjModel.from_xml_path(str(hydrobiped.models_dir() / "hydraulic_arm.xml"))
d = mujoco.MjData(m)
shoulder = m.actuator("shoulder_servo").id

elbow = hydrobiped.HydraulicJoint(circuit="robot_hip", controller=args.controller)
with hydrobiped.attach(m, {"elbow": elbow}) as hyd:    # attach(m) alone reads the MJCF's <custom>
    hyd.demand["elbow"] = lambda t: 0.3 * math.sin(math.pi * t)
    while d.time < args.seconds:
        d.ctrl[shoulder] = 0.4 * math.sin(0.5 * math.pi * d.time)
        mujoco.mj_step(m, d)
log = hyd.log("elbow")

after = log["t"] > 1.0                                  # after the first second
err = np.degrees(log["theta_d"] - log["theta"])[after]
print(f"elbow, {args.controller}: {args.seconds:g} s, max error {np.abs(err).max():.3f} deg, "
      f"RMS {np.sqrt(np.mean(err ** 2)):.3f} deg")
act = hyd.actuation("elbow", (1.0, args.seconds))        # what the drive was asked
print(f"pump reversals {act['pump_reversals_per_demand_reversal']:.2f}, PFCV switches "
      f"{act['pfcv_switches_per_demand_reversal']:.2f} per demand reversal; "
      f"{100 * act['speed_limit_fraction']:.1f}% at the speed limit, "
      f"max slew {act['max_cmd_slew_rpm_per_s']:.0f} rpm/s")
print(f"peak cap / rod pressure {log['p_cap'].max() / 1e6:.2f} / {log['p_rod'].max() / 1e6:.2f} MPa, "
      f"torque {log['tau'].min():.1f}..{log['tau'].max():.1f} N m, "
      f"pressure mode {100 * np.mean(log['mode'] == 1):.0f}% of the time")
