"""Hydraulic hip-pitch actuator for the walk (hydrobiped/hydraulic_hip.py) with
the robot's controller gains (models/controller_robot.toml)."""
import math
from pathlib import Path

import numpy as np
import pytest

from hydrobiped import walk
from hydrobiped.controllers import Demand, load_controller_params, make_controller
from hydrobiped.params import load_model
from hydrobiped.sensors import Sensors
from hydrobiped.hydraulic_hip import (HIP_OFFSET_RAD, HydraulicHips,
                                      load_robot_controller_params, robot_controller_path,
                                      robot_hip_model_path)

DATA = Path(__file__).parent / "data" / "controller_commands.npz"

STEPS = 4


@pytest.fixture(scope="module")
def hyd_walk():
    hips = HydraulicHips("proposed", n_steps=STEPS * 960 + 4000)
    res = walk.run_walk(steps=STEPS, hip_actuator=hips)
    return hips, res


def test_robot_params_file_and_bench_defaults_off():
    assert robot_controller_path().exists()
    p = load_robot_controller_params()
    assert p.feedback.load_model == 0.0
    assert p.feedback.servo_kp > 0.0 and p.feedback.compression_ff > 0.0
    b = load_controller_params()          # the bench file: robot additions off
    assert b.feedback.servo_kp == b.feedback.servo_kd == b.feedback.compression_ff == 0.0
    assert b.feedback.torque_feedforward == 0.0 and b.drive.max_slew == 50000.0


def test_torque_identity_on_logged_state(hyd_walk):
    hips, res = hyd_walk
    for i, side in enumerate(HydraulicHips.SIDES):
        L = hips.raw_log(side)
        dxdth = np.array([hips.lever_arm(th - HIP_OFFSET_RAD) for th in L["theta"]])
        np.testing.assert_allclose(L["tau"], L["force"] * dxdth, rtol=1e-12, atol=1e-12)
        # the walk applied exactly the returned torques
        np.testing.assert_array_equal(res.hip_torque[:, i], L["tau"][:res.time.size])


def _drive(hips, n=400):
    hips.reset()
    for k in range(n):
        t = k * 1e-3
        for j, side in enumerate(HydraulicHips.SIDES):
            th = 0.3 * math.sin(2 * math.pi * 1.2 * t + j)
            om = 0.3 * 2 * math.pi * 1.2 * math.cos(2 * math.pi * 1.2 * t + j)
            hips.torque(side, t, th + 0.002, om, th, om, 1e-3)
    return {s: hips.raw_log(s) for s in HydraulicHips.SIDES}


@pytest.mark.parametrize("ctl", ["baseline", "proposed", "improved"])
def test_two_runs_identical(ctl):
    h = HydraulicHips(ctl, seed=3)
    a = _drive(h)
    b = _drive(h)                       # reset() rebuilds all state
    c = _drive(HydraulicHips(ctl, seed=3))
    for s in HydraulicHips.SIDES:
        for k in a[s]:
            np.testing.assert_array_equal(a[s][k], b[s][k])
            np.testing.assert_array_equal(a[s][k], c[s][k])


def test_short_hydraulic_walk_tracking(hyd_walk):
    """Measured (proposed, 4 steps, seed 0, models/controller_robot.toml tuned
    on 20-step walks: servo_kp 4000, servo_kd 80, force_gain 2 mm/s/N,
    rate_lowpass 0): no fall, hip max error 0.85 / 0.90 deg (L/R), RMS
    0.15 / 0.15 deg; the paper's walking target is 1.6 deg.  Thresholds:
    1.05 deg (max; set at 0.97 deg measured before the planner speed-up), 0.2 deg (RMS)."""
    _, r = hyd_walk
    assert not r.fell
    assert r.steps_completed == STEPS
    for s in ("left", "right"):
        assert r.hip_pitch_max_err_deg[s] < 1.05
        assert r.hip_pitch_rms_err_deg[s] < 0.2
    assert r.knee_stance_max_flexion_deg < 10.0       # stretched knee (measured 8.6)


@pytest.mark.slow
def test_20_step_hydraulic_walk_proposed():
    """Proposed controller, 20 steps, seed 0, models/controller_robot.toml:
    measured no fall, hip max error 0.86 / 0.90 deg (L/R), RMS 0.18 / 0.19 deg:
    the paper's 1.6 deg walking target is met (also on seeds 1, 2: worst
    1.13 deg).  Falls are chaotic in the gains and the seed, so this
    checks one deterministic walk; thresholds: measured + ~0.1 deg."""
    hips = HydraulicHips("proposed", seed=0, n_steps=20 * 960 + 4000)
    r = walk.run_walk(steps=20, hip_actuator=hips, seed=0)
    assert not r.fell, f"fell at {r.fall_time_s} s"
    assert r.steps_completed == 20
    for s in ("left", "right"):
        assert r.hip_pitch_max_err_deg[s] < 1.05
        assert r.hip_pitch_rms_err_deg[s] < 0.25
    assert r.knee_stance_max_flexion_deg < 10.0
    assert r.distance_m > 4.5


# -- the compiled controller kernel against the former pure-Python controllers -----

# the former bench gains and laws (before the realistic-drive redesign): the
# legacy options of the controller file reproduce them
FORMER_BENCH = {
    "feedback.kp": 90.0, "feedback.ki": 20.0, "feedback.force_gain": 1e-3,
    "feedback.force_highpass": 0.0, "feedback.load_model": 1.0, "valves.meter_out_dp": 2e6,
    "pressure_mode.v0_over_k": 86.7e-15, "pressure_mode.valve_opening": 0.0,
    "pressure_mode.switch_dp": 0.0, "pressure_mode.side_from_demand": 0.0,
    "drive.max_slew": 1e12, "improved.leak_at_measured": 0.0,
    "improved.seat_anticipation": 0.0, "improved.expected_load_damping": 0.0,
    "improved.load_compression_ff": 0.0}


def _recorded_params(case):
    """The gains the recording was made with: the former bench file, and for
    the robot cases the robot additions of the former models/controller_robot.toml."""
    p = load_controller_params().replace(**FORMER_BENCH)
    if case == "bench":
        return load_model(), p
    p = p.replace(**{
        "feedback.force_gain": 3e-3, "feedback.load_model": 0.0,
        "feedback.servo_kp": 4000.0, "feedback.servo_kd": 80.0,
        "feedback.rate_lowpass": 0.002, "feedback.compression_ff": 1.0})
    if case == "robot_lm":
        p = p.replace(**{"improved.leak_at_measured": 1.0})
    return load_model(robot_hip_model_path()), p


@pytest.mark.parametrize("case,name", [(c, n) for c in ("bench", "robot")
                                       for n in ("baseline", "proposed", "improved")]
                         + [("robot_lm", "improved")])
def test_kernel_reproduces_recorded_python_commands(case, name):
    """tests/data/controller_commands.npz: sensor readings, demands and the
    commands (n, u1a, u1b, mode, y_pred, P_d) of the pure-Python controllers
    (before the kernel), 400 steps of a closed loop on the circuit with a
    1.5 Hz sine (robot cases: in pressure mode 70-80 % of the time).  With the
    legacy options (command-side mode selection, flow-law valve opening, no
    switching pressure, unlimited slew) the kernel gives the same commands to
    the last bits (measured: at most 1.8e-12 rpm apart, from the re-ordered
    arithmetic of the split kernel)."""
    R = np.load(DATA)
    S, D, C = (R[f"{case}_{name}_{k}"] for k in ("sensors", "demand", "commands"))
    m, p = _recorded_params(case)
    c = make_controller(name, m, p)
    c.reset(0.0)
    out = []
    for s, d in zip(S, D):
        cmd = c.step(Sensors(*s), Demand(*d), 1e-3)
        out.append((cmd.n_cmd, cmd.valve_1a, cmd.valve_1b, cmd.mode, cmd.y_pred, cmd.p_demand))
    np.testing.assert_allclose(np.array(out), C, rtol=1e-14, atol=1e-10)


@pytest.mark.parametrize("ctl", ["baseline", "proposed", "improved"])
def test_fused_kernel_equals_python_path(ctl):
    """hip_step (sensors + controller + circuit + torque + log in one kernel)
    against the Python path (SensorModel.read, controller.step, Circuit.step)."""
    h = HydraulicHips(ctl, seed=1)
    a = _drive(h, 300)
    h._fused = False
    b = {}
    h.reset()
    h._fused = False
    for k in range(300):
        t = k * 1e-3
        for j, side in enumerate(HydraulicHips.SIDES):
            th = 0.3 * math.sin(2 * math.pi * 1.2 * t + j)
            om = 0.3 * 2 * math.pi * 1.2 * math.cos(2 * math.pi * 1.2 * t + j)
            h.torque(side, t, th + 0.002, om, th, om, 1e-3)
    b = {s: h.raw_log(s) for s in HydraulicHips.SIDES}
    for s in HydraulicHips.SIDES:
        for k in a[s]:
            np.testing.assert_array_equal(a[s][k], b[s][k])


def test_log_grows_past_preallocation():
    h = HydraulicHips("proposed", n_steps=10)
    _drive(h, 25)
    L = h.raw_log("left")
    assert L["t"].size == 25 and np.all(np.isfinite(L["tau"]))
