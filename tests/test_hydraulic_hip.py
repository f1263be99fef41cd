"""Hydraulic hip-pitch actuator for the walk (hydrobiped/robot/hydraulic_hip.py) with
the robot's controller gains (models/controller_robot.toml)."""
import math
from pathlib import Path

import numpy as np
import pytest

from hydrobiped.robot import walk
from hydrobiped.control.controllers import Demand, load_controller_params, make_controller
from hydrobiped.params import load_model
from hydrobiped.hydraulics.sensors import Sensors
from hydrobiped.robot.hydraulic_hip import (HIP_OFFSET_RAD, HydraulicHips,
                                      load_robot_controller_params, robot_controller_path,
                                      robot_hip_model_path)

DATA = Path(__file__).parent / "data" / "controller_commands.npz"

STEPS = 4


@pytest.fixture(scope="module")
def hyd_walk():
    hips = HydraulicHips("proposed", n_steps=STEPS * 960 + 4000)
    res = walk.run_walk(steps=STEPS, hip_actuator=hips)
    return hips, res


def test_robot_params_file_is_the_bench_structure():
    """The robot's hips: the bench's control structure (no torque servo, the
    slew-limited drive, the paper's mode selection), not the legacy design."""
    assert robot_controller_path().exists()
    p = load_robot_controller_params()
    assert p.feedback.servo_kp == p.feedback.servo_kd == 0.0
    assert p.feedback.load_model == 0.0 and p.feedback.rate_gain == 0.0
    assert p.drive.max_slew == 50000.0
    assert p.pressure_mode.side_from_demand == 1.0
    assert p.pressure_mode.valve_opening > 0.0 and p.pressure_mode.switch_dp > 0.0
    b = load_controller_params()          # the bench file: robot additions off
    assert b.feedback.servo_kp == b.feedback.servo_kd == b.feedback.compression_ff == 0.0
    assert b.feedback.torque_feedforward == 0.0 and b.drive.max_slew == 50000.0
    # the robot keeps the gains its own rule chose (fewest falls, docs/control.md
    # section 6: the former bench gains), shared by its three controllers; the bench
    # controllers now each have their own (section 5)
    assert (p.feedback.kp, p.feedback.ki) == (15.0, 5.0)
    assert p.feedback.force_gain == pytest.approx(50e-6)
    assert p.own == () and p.valves.meter_out_dp == pytest.approx(0.5e6)
    # the demand's side before the demand first moves: assumed extending on the robot
    # (standing from zero pressure), unknown on the bench (no pressure mode at rest)
    assert p.pressure_mode.rest_side == 1.0 and b.pressure_mode.rest_side == 0.0
    assert p.drive == b.drive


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
    """Measured (proposed, 4 steps, seed 0, models/controller_robot.toml: the
    bench's structure and gains, 50,000 rpm/s drive, leg-attitude ankles, the
    plan's hip-acceleration bound of robot.toml [hydraulic_hip]): no fall,
    hip max error 9.01 / 4.36 deg (L/R; 7.80 / 9.12 without the bound), RMS
    2.89 / 1.61 deg, stance knee 9.0 deg.  Thresholds: 10.5 deg (max), 3.5 deg (RMS).  The paper's
    1.6 deg is missed (test_short_walk_meets_paper_hip_error, strict xfail)."""
    _, r = hyd_walk
    assert not r.fell
    # every planned step touched down (footsteps.py, from the contacts; the
    # 5 cm placement count is test_short_hydraulic_walk_places_every_step)
    assert len(r.touchdowns) == STEPS
    assert all(t["t_touch_s"] is not None for t in r.touchdowns)
    for s in ("left", "right"):
        assert r.hip_pitch_max_err_deg[s] < 10.5
        assert r.hip_pitch_rms_err_deg[s] < 3.5
    assert r.knee_stance_max_flexion_deg < 10.0       # stretched knee


@pytest.mark.xfail(reason="issue 15: steps counted from contacts within 5 cm of the plan "
                          "(footsteps.py): 2 / 4 (steps 1 and 3 land 5.2 and 7.1 cm off, "
                          "relative to the stance foot)", strict=True)
def test_short_hydraulic_walk_places_every_step(hyd_walk):
    _, r = hyd_walk
    assert r.steps_completed == STEPS


@pytest.mark.xfail(reason="realistic hips track to 9.0 / 4.4 deg on this walk (legacy torque "
                          "servo: 0.85 / 0.90); the paper's walking figure is 1.6 deg",
                   strict=True)
def test_short_walk_meets_paper_hip_error(hyd_walk):
    _, r = hyd_walk
    assert max(r.hip_pitch_max_err_deg.values()) <= 1.6


def _actuation(hips, r):
    from hydrobiped.cli.walk import walk_actuation
    return walk_actuation(r, hips, hips.model)


def test_short_walk_actuation_a_real_drive_can_do(hyd_walk):
    """What the hips asked of the drive over the scoring window (measured on
    the 4-step walk: pump reversals 1.6 / 1.0 per demand reversal, at the
    speed limit 0 %, largest slew 50,000 rpm/s: the drive's limit)."""
    from hydrobiped.control.actuation import ACTUATION_KEYS
    hips, r = hyd_walk
    act = _actuation(hips, r)
    assert set(act) == {"left", "right"}
    for a in act.values():
        assert tuple(a) == ACTUATION_KEYS
        assert a["pump_reversals_per_demand_reversal"] <= 2.0
        assert a["speed_limit_fraction"] <= 0.01
        assert a["max_cmd_slew_rpm_per_s"] <= 50000.0 * (1 + 1e-9)
        assert 0.0 < a["pressure_mode_fraction"] < 0.6


@pytest.mark.xfail(reason="proposed: 1.10 PFCV switches per demand reversal on the left hip "
                          "of the 4-step walk (20 steps: 1.02-1.03); target <= 1", strict=True)
def test_short_walk_pfcv_switches_per_reversal(hyd_walk):
    hips, r = hyd_walk
    for a in _actuation(hips, r).values():
        assert a["pfcv_switches_per_demand_reversal"] <= 1.0


def test_walk_json_has_actuation(tmp_path, monkeypatch, capsys):
    """`walk --json` keeps its keys and adds actuation.left / actuation.right."""
    import json
    from hydrobiped.control.actuation import ACTUATION_KEYS
    from hydrobiped.cli import main
    monkeypatch.chdir(tmp_path)
    assert main(["walk", "--steps", "1", "--json", "--quiet", "--no-record"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("fell", "steps_completed", "hip_pitch_max_err_deg", "controller"):
        assert k in out
    assert set(out["actuation"]) == {"left", "right"}
    for side in ("left", "right"):
        assert tuple(out["actuation"][side]) == ACTUATION_KEYS
        assert out["actuation"][side]["max_cmd_slew_rpm_per_s"] <= 50000.0 * (1 + 1e-9)


class _StopAt(HydraulicHips):
    """Hips that stop the walk (KeyboardInterrupt) at ``t_stop``."""
    t_stop = 2.5

    def torque(self, side, t, *a, **k):
        if t >= self.t_stop:
            raise KeyboardInterrupt
        return super().torque(side, t, *a, **k)


@pytest.mark.parametrize("leg_att", [0.0, 1.0])
def test_standing_needs_leg_attitude_ankles(leg_att):
    """Standing 2.5 s on the realistic hips.  The ankles' pitch PD on the
    pelvis attitude closes through the compliant hips and rings up (measured:
    falls at 2.21 s, hip error 19 deg); on each stance leg's attitude
    (ankle_leg_att = 1, the hydraulic hips' default) the hips hold the
    standing pose to 0.39 / 0.43 deg."""
    import dataclasses
    from hydrobiped.robot import gait
    gains = dataclasses.replace(walk.balance_gains_for(HydraulicHips), ankle_leg_att=leg_att)
    r = walk.run_walk(steps=1, hip_actuator=_StopAt("proposed"), gains=gains,
                      params=gait.GaitParams(steps=1, start_time=3.0))
    err = np.degrees(np.abs(r.hip_demand - r.hip_actual)).max()
    if leg_att:
        assert not r.fell and r.time[-1] == pytest.approx(2.5, abs=2e-3)
        assert err < 0.6
    else:
        assert r.fell or err > 5.0


@pytest.mark.slow
def test_20_step_hydraulic_walk_proposed():
    """Proposed controller, 20 steps, seed 0, models/controller_robot.toml,
    the plan's hip-acceleration bound (robot.toml [hydraulic_hip]): measured
    no fall, hip max error 7.32 / 5.61 deg (L/R; 8.46 / 9.12 without the
    bound), RMS 2.32 / 2.14 deg, stance knee 9.3 deg, PFCV switches 0.80 /
    0.75 and pump reversals 0.89 / 0.77 per demand reversal.  Falls are
    chaotic in the gains and the seed, so this checks one deterministic
    walk; thresholds: measured + ~10-20 %."""
    hips = HydraulicHips("proposed", seed=0, n_steps=20 * 960 + 4000)
    r = walk.run_walk(steps=20, hip_actuator=hips, seed=0)
    assert not r.fell, f"fell at {r.fall_time_s} s"
    # every planned step touched down (from the contacts); the 5 cm
    # placement count (13 / 20 measured) is a strict xfail below
    assert sum(t["t_touch_s"] is not None for t in r.touchdowns) == 20
    for s in ("left", "right"):
        assert r.hip_pitch_max_err_deg[s] < 8.5
        assert r.hip_pitch_rms_err_deg[s] < 2.7
    assert r.knee_stance_max_flexion_deg < 10.0
    assert r.distance_m > 4.5
    for a in _actuation(hips, r).values():
        assert a["pump_reversals_per_demand_reversal"] <= 2.0
        assert a["pfcv_switches_per_demand_reversal"] <= 0.9     # issue 9: at most 1
        assert a["speed_limit_fraction"] <= 0.01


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
def test_attached_kernel_equals_python_path(ctl):
    """The hips' attach kernel (sensors + controller + circuit + torque + log
    in one compiled step) against the Python path (SensorModel.read,
    controller.step, Circuit.step, force x lever arm): bit-identical."""
    from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED, Circuit
    from hydrobiped.hydraulics.sensors import SensorModel
    h = HydraulicHips(ctl, seed=1)
    a = _drive(h, 300)
    for j, side in enumerate(HydraulicHips.SIDES):
        c = Circuit(h.model, mode=MECH_PRESCRIBED)
        c.reset()
        sens = SensorModel(h.model, seed=2 * 1 + j)
        ctl_py = make_controller(ctl, h.model, h.cparams)
        ctl_py.reset(0.0)
        taus = []
        for k in range(300):
            t = k * 1e-3
            th = 0.3 * math.sin(2 * math.pi * 1.2 * t + j)
            om = 0.3 * 2 * math.pi * 1.2 * math.cos(2 * math.pi * 1.2 * t + j)
            c.set_joint(th + 0.002 - HIP_OFFSET_RAD, om)
            cmd = ctl_py.step(sens.read(t, c.z), Demand(th - HIP_OFFSET_RAD, om), 1e-3)
            c.step(cmd.n_cmd, cmd.valve_1a, cmd.valve_1b, 1e-3)
            taus.append(c.force() * c.piston()[2])
        np.testing.assert_array_equal(a[side]["tau"], np.array(taus))


def test_hips_step_equals_per_hip_torque():
    """HydraulicHips.step (both hips, one kernel call from MjData) gives the
    same torques as two torque() calls on the same states."""
    import mujoco
    from hydrobiped.robot.model import SCENE_PATH
    m = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    d = mujoco.MjData(m)
    a, b = HydraulicHips("proposed", seed=2), HydraulicHips("proposed", seed=2)
    a.bind(m)
    b.bind(m)
    qa = [m.jnt_qposadr[m.joint(f"{s}_hip_pitch").id] for s in a.SIDES]
    va = [m.jnt_dofadr[m.joint(f"{s}_hip_pitch").id] for s in a.SIDES]
    for k in range(200):
        t = k * 1e-3
        dem = np.array([[0.1 * math.sin(7 * t + j), 0.7 * math.cos(7 * t + j), 0.0, 0.0]
                        for j in range(2)])
        d.qpos[qa] = 0.1 * np.sin(7 * t + np.arange(2)) + 0.003
        d.qvel[va] = 0.7 * np.cos(7 * t + np.arange(2))
        a.step(d, t, dem)
        for j, side in enumerate(b.SIDES):
            tau = b.torque(side, t, d.qpos[qa[j]], d.qvel[va[j]], dem[j, 0], dem[j, 1], 1e-3)
            assert tau == d.ctrl[m.actuator(f"{side}_hip_pitch_motor").id]
    for side in a.SIDES:
        for key, v in a.raw_log(side).items():
            np.testing.assert_array_equal(v, b.raw_log(side)[key])


def test_log_grows_past_preallocation():
    h = HydraulicHips("proposed", n_steps=10)
    _drive(h, 25)
    L = h.raw_log("left")
    assert L["t"].size == 25 and np.all(np.isfinite(L["tau"]))


def test_hip_outside_its_working_range_ends_the_walk_as_a_fall():
    """The attach kernel refuses a joint angle outside the four-bar's working
    range; in the walk that is a fall (the hips were mounted 69 deg off, so
    the standing pose is outside: fell at t = 0, nothing recorded)."""
    hips = HydraulicHips("proposed", offset=math.radians(69.0))
    r = walk.run_walk(steps=1, hip_actuator=hips)
    assert r.fell and r.fall_time_s == 0.0 and r.time.size == 0


@pytest.mark.slow
@pytest.mark.xfail(reason="issue 15: the 20-step proposed walk places 13 / 20 steps within 5 cm "
                          "of the plan (relative to the stance foot; worst 12.3 cm)", strict=True)
def test_20_step_hydraulic_walk_places_every_step():
    hips = HydraulicHips("proposed", seed=0, n_steps=20 * 960 + 4000)
    r = walk.run_walk(steps=20, hip_actuator=hips, seed=0)
    assert r.steps_completed == 20


@pytest.mark.parametrize("hips", ["servo", "proposed"])
def test_standing_after_a_short_walk(hips):
    """Two steps, then 4 s standing (the default walk stands only 1.5 s after
    its last step).  The servo hips stand.  The hydraulic hips stand since the
    plan bounds their hip-pitch acceleration (robot.toml [hydraulic_hip];
    seeds 0-2 stand).  Without the bound the robot tipped backward as one body
    (trunk tilt over 35 deg at 5.88 s, seed 0; 4.99 s, seed 1) while the hips
    held their demand to within a few degrees (docs/control.md, "The robot's
    hips"; issue 15)."""
    import dataclasses
    from hydrobiped.robot import gait
    params = dataclasses.replace(gait.GaitParams(), steps=2, end_time=4.0)
    act = None if hips == "servo" else HydraulicHips(hips)
    r = walk.run_walk(params=params, hip_actuator=act)
    assert not r.fell, f"fell at {r.fall_time_s} s ({r.fall_cause})"


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["proposed", "improved"])
@pytest.mark.xfail(strict=True, reason="measured: proposed falls at 6.02 s, improved at "
                   "10.86 s (trunk_tilt; seeds 1, 2: 4.93 / 6.68 and 13.05 / 10.42 s)")
def test_20_step_walk_with_motor_lag_and_bulk_modulus_mismatch(controller):
    """Issue 15 item 4: the plant's drive has the catalog's motor_lag (20 ms)
    and its oil is 5 % stiffer than the controllers' model (the predictor and
    the pressure mode keep the nominal file).  Measured, seeds 0-2: every
    walk falls (trunk tilt), proposed at 4.9-6.7 s, improved at 10.4-13.1 s
    with the plan's hip-acceleration bound (6.8-8.7 and 13.5-20.4 s without
    it; before the IK's rounding changed, improved walked the 20 steps on
    the three seeds: the margin is thin, docs/control.md)."""
    base = load_model(robot_hip_model_path())
    plant = base.replace(**{"effects.motor_lag": 0.02,
                            "oil.bulk_modulus": base.oil.bulk_modulus * 1.05})
    hips = HydraulicHips(controller, model=plant, controller_model=base)
    r = walk.run_walk(steps=20, hip_actuator=hips, seed=0)
    assert not r.fell, f"fell at {r.fall_time_s} s ({r.fall_cause})"
    assert r.sim_time_s == pytest.approx(1.2 + 20 * 0.96 + 1.5, abs=2e-3)   # the whole plan


def test_hip_accel_bound_cuts_the_touchdown_error_and_stands():
    """The plan's hip-acceleration bound (GaitParams.hip_accel_max = 100
    rad/s^2, the hydraulic hips' default through robot.toml [hydraulic_hip];
    docs/robot.md "A gait the hydraulic hip can follow"), proposed hips, seed 0.  Measured: 4 steps, hip max error 7.88 /
    9.12 deg without the bound, 9.01 / 4.36 with it (the right hip's error
    was the first touchdown's lag); 2 steps and 4 s standing: falls at 5.88 s
    without (test_standing_after_a_short_walk), stands with it."""
    import dataclasses
    from hydrobiped.robot import gait
    p = dataclasses.replace(gait.GaitParams(), steps=4, hip_accel_max=100.0)
    r = walk.run_walk(params=p, hip_actuator=HydraulicHips("proposed"), seed=0)
    assert not r.fell
    assert r.hip_pitch_max_err_deg["right"] < 6.0
    assert r.hip_pitch_max_err_deg["left"] < 10.5
    p = dataclasses.replace(gait.GaitParams(), steps=2, end_time=4.0, hip_accel_max=100.0)
    r = walk.run_walk(params=p, hip_actuator=HydraulicHips("proposed"), seed=0)
    assert not r.fell, f"fell at {r.fall_time_s} s ({r.fall_cause})"
