"""hydrobiped.attach: hydraulic joints on plain MuJoCo models.

Checked against independent truths: the four-bar's own kinematics (torque =
F dx/dtheta), MuJoCo's actuator force and gravity torque (static hold), the
Python reference path (SensorModel.read, controller.step, Circuit.step) for
the compiled kernel, and solo runs for two models in one process.
"""

import importlib.util
import io
import math
import runpy
import sys
from contextlib import redirect_stdout
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hydrobiped
from hydrobiped.joints.attach import AttachError, _dispatch
from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED, Circuit
from hydrobiped.control.controllers import Demand, load_controller_params, make_controller
from hydrobiped.hydraulics.linkage import FourBar, LeverArm, SliderCrank
from hydrobiped.joints.mjcf import declared_joints
from hydrobiped.joints.spec import DEFAULT_CONTROLLER_FILE
from hydrobiped.params import load_model, models_dir
from hydrobiped.hydraulics.sensors import SensorModel

ROOT = Path(__file__).resolve().parent.parent
ARM = models_dir() / "hydraulic_arm.xml"


def _pendulum(joint="type=\"hinge\" axis=\"0 -1 0\"", actuator="<motor joint=\"j\" gear=\"1\"/>",
              timestep=0.001, custom=""):
    """A 2 kg, 0.25 m pendulum on joint 'j' (hinge axis -y: positive raises it)."""
    return mujoco.MjModel.from_xml_string(f"""
<mujoco><option timestep="{timestep}" integrator="implicitfast"/>
  <worldbody><body name="b"><joint name="j" {joint} damping="0.2"/>
    <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02" contype="0" conaffinity="0"/>
    <inertial pos="0.25 0 0" mass="2" diaginertia="0.001 0.001 0.001"/></body></worldbody>
  <actuator>{actuator}</actuator>{custom}</mujoco>""")


def _run(m, hyd, seconds, demand=None, d=None, forward=False):
    d = d or mujoco.MjData(m)
    if demand is not None:
        hyd.demand[next(iter(hyd.names))] = demand
    for _ in range(int(round(seconds / m.opt.timestep))):
        mujoco.mj_step(m, d)
        if forward:
            mujoco.mj_forward(m, d)
    return d


@pytest.fixture(autouse=True)
def _no_callback_left():
    yield
    mujoco.set_mjcb_control(None)


def test_example_script_tracks(monkeypatch):
    """scripts/example_attach.py: the hydraulic elbow follows a 0.3 rad sine."""
    monkeypatch.setattr(sys, "argv", ["example_attach.py", "--seconds", "3"])
    out = io.StringIO()
    with redirect_stdout(out):
        runpy.run_path(str(ROOT / "scripts" / "example_attach.py"), run_name="__main__")
    text = out.getvalue()
    max_err = float(text.split("max error ")[1].split(" deg")[0])
    assert max_err < 3.3, text        # measured 2.64 deg (0.3 rad = 17 deg amplitude; the
    #                                   former stiff unlimited-slew loop: 0.16, see below)
    pump_rev = float(text.split("pump reversals ")[1].split(",")[0])
    pfcv_sw = float(text.split("PFCV switches ")[1].split(" ")[0])
    assert pump_rev <= 2.0 and pfcv_sw <= 1.0, text     # measured 1.00 / 1.00
    assert mujoco.get_mjcb_control() is None


def test_declared_in_mjcf_and_tracking():
    m = mujoco.MjModel.from_xml_path(str(ARM))
    spec = declared_joints(m)["elbow"]
    assert spec.circuit == "robot_hip" and spec.controller == "proposed"
    with hydrobiped.attach(m) as hyd:
        _run(m, hyd, 3.0, demand=lambda t: 0.3 * math.sin(math.pi * t))
    L = hyd.log("elbow")
    assert set(L) >= {"t", "p_a", "p_b", "p_cap", "p_rod", "y", "mode", "n_cmd", "x", "force",
                      "theta", "theta_d", "tau"}
    late = L["t"] > 1.0
    assert np.ptp(L["theta"][late]) > 0.5                    # it really moves
    assert np.abs(L["theta_d"] - L["theta"])[late].max() < math.radians(3.3)   # measured 2.64 deg
    assert np.any(L["mode"] == 1)                            # the PFCV switches, pressure mode used
    act = hyd.actuation("elbow", (1.0, 3.0))
    assert act["pump_reversals_per_demand_reversal"] <= 2.0, act               # measured 1.0
    assert act["pfcv_switches_per_demand_reversal"] <= 1.0, act                # measured 1.0
    assert act["speed_limit_fraction"] <= 0.01, act                            # measured 0
    assert act["max_cmd_slew_rpm_per_s"] <= 50000.0 * (1 + 1e-6), act         # the drive's limit


@pytest.mark.parametrize("sign, offset, gear", [(1.0, 0.0, 1.0), (-1.0, 0.2, 2.5)])
def test_torque_is_force_times_lever_arm(sign, offset, gear):
    """tau = sign F dx/dtheta at the logged state; MuJoCo applies exactly it;
    at rest it holds the pendulum against gravity (MuJoCo's qfrc_bias)."""
    m = _pendulum(actuator=f"<motor joint=\"j\" gear=\"{gear}\"/>")
    hold = 0.3
    spec = hydrobiped.HydraulicJoint(circuit="robot_hip", sign=sign, offset=offset)
    with hydrobiped.attach(m, {"j": spec}) as hyd:
        d = mujoco.MjData(m)
        d.qpos[0] = hold
        _run(m, hyd, 3.0, demand=hold, d=d)     # 3 s: the integrator takes up the start's sag
        #                                         (measured 0.038 / 0.004 deg off at 3 s)
    L = hyd.log("j")
    model = load_model(models_dir() / "robot_hip.toml")
    fb = FourBar(model.linkage)
    th_l = sign * (L["theta"] - offset)
    dxdth = np.array([fb.dx_dtheta(t) for t in th_l])
    np.testing.assert_allclose(L["dxdtheta"], dxdth, rtol=1e-12)
    c = model.cylinder
    np.testing.assert_allclose(L["force"], L["p_cap"] * c.cap_area - L["p_rod"] * c.rod_area,
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(L["tau"], sign * L["force"] * dxdth, rtol=1e-12)
    np.testing.assert_allclose(L["ctrl"] * gear, L["tau"], rtol=1e-15)
    assert d.qfrc_actuator[0] == pytest.approx(L["tau"][-1], rel=1e-12)
    mujoco.mj_forward(m, d)
    assert L["tau"][-1] == pytest.approx(d.qfrc_bias[0], rel=0.01)   # static: tau = gravity
    assert abs(d.qpos[0] - hold) < math.radians(0.1)


def test_kernel_equals_python_reference_path_with_noise():
    """The compiled step reads what SensorModel.read reads (noise stream, order)
    and commands what controller.step commands: bit-identical torques."""
    model = load_model(models_dir() / "robot_hip.toml").replace(
        sensors={"pressure_noise": 2e4, "angle_noise": math.radians(0.02), "speed_noise": 3.0,
                 "pressure_quantum": 1e3})
    m = _pendulum()
    spec = hydrobiped.HydraulicJoint(circuit=model, seed=7)
    hyd = hydrobiped.attach(m, {"j": spec}, n_steps=8)
    d = mujoco.MjData(m)
    hyd.demand["j"] = 0.1
    states = []
    for _ in range(5000):               # > one 4096-normal block
        states.append((d.time, d.qpos[0], d.qvel[0]))
        mujoco.mj_step(m, d)
    hyd.detach()
    c = Circuit(model, mode=MECH_PRESCRIBED)
    c.reset()
    sens = SensorModel(model, seed=7)
    ctl = make_controller("proposed", model, load_controller_params(
        models_dir() / "controller_attach.toml"))      # attach's default gains
    ctl.reset(0.0)
    taus = []
    for t, q, w in states:
        c.set_joint(q, w)
        cmd = ctl.step(sens.read(t, c.z), Demand(0.1), 0.001)
        c.step(cmd.n_cmd, cmd.valve_1a, cmd.valve_1b, 0.001)
        taus.append(c.joint_torque())
    np.testing.assert_array_equal(hyd.log("j")["tau"], np.array(taus))


def test_detach_restores_previous_callback():
    calls = []

    def mine(m, d):
        calls.append(d.time)

    m, other = _pendulum(), _pendulum(actuator="<motor joint=\"j\"/>")   # (compiling runs callbacks)
    mujoco.set_mjcb_control(mine)
    hyd = hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint()})
    assert mujoco.get_mjcb_control() is _dispatch
    mujoco.mj_step(other, mujoco.MjData(other))     # both models: the old callback still runs
    mujoco.mj_step(m, mujoco.MjData(m))
    assert calls == [0.0, 0.0]
    hyd.detach()
    assert mujoco.get_mjcb_control() is mine
    with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint()}):
        assert mujoco.get_mjcb_control() is _dispatch
    assert mujoco.get_mjcb_control() is mine


def test_two_models_do_not_mix_state():
    """Two models stepped in turn give the same logs as each run alone."""
    def make(mass):
        m = _pendulum()
        m.body_mass[1] = mass
        return m

    def solo(mass, dem):
        m = make(mass)
        with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint(circuit="robot_hip")}) as h:
            _run(m, h, 0.5, demand=dem)
        return h.log("j")

    ma, mb = make(2.0), make(4.0)
    ha = hydrobiped.attach(ma, {"j": hydrobiped.HydraulicJoint(circuit="robot_hip")})
    hb = hydrobiped.attach(mb, {"j": hydrobiped.HydraulicJoint(circuit="robot_hip",
                                                               controller="baseline")})
    ha.demand["j"] = 0.2
    hb.demand["j"] = lambda t: -0.1 * t
    da, db = mujoco.MjData(ma), mujoco.MjData(mb)
    for _ in range(500):
        mujoco.mj_step(ma, da)
        mujoco.mj_step(mb, db)
    ha.detach()
    hb.detach()
    ref_a = solo(2.0, 0.2)
    m = make(4.0)
    with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint(circuit="robot_hip",
                                                              controller="baseline")}) as h:
        _run(m, h, 0.5, demand=lambda t: -0.1 * t)
    for k in ("tau", "p_cap", "theta", "y"):
        np.testing.assert_array_equal(ha.log("j")[k], ref_a[k])
        np.testing.assert_array_equal(hb.log("j")[k], h.log("j")[k])


def test_forward_between_steps_changes_nothing():
    """mj_forward at the time of the coming step does that step's hydraulics;
    the mj_step at the same time then only rewrites the torque."""
    m = _pendulum()
    logs = []
    for forward in (False, True):
        with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint()}) as hyd:
            _run(m, hyd, 0.3, demand=0.2, forward=forward)
        logs.append(hyd.log("j")["tau"])
    # the forward after the last step already stepped the circuit for the next one
    assert logs[1].size == logs[0].size + 1
    np.testing.assert_array_equal(logs[0], logs[1][:-1])


def _sine_on_pendulum(timestep):
    m = _pendulum(timestep=timestep)
    with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint(circuit="robot_hip")}) as hyd:
        _run(m, hyd, 3.0, demand=lambda t: 0.2 * math.sin(math.pi * t))
    L = hyd.log("j")
    return L, math.degrees(np.abs(L["theta_d"] - L["theta"])[L["t"] > 1.0].max())


@pytest.mark.parametrize("timestep", [0.0005, 0.002])
def test_timestep_other_than_control_period(timestep):
    """h = T/2 (controller every 2nd step, command held) and h = 2T (two
    controller periods per step): tracks like h = T (the reference: measured
    3.20 / 3.08 deg against 3.16 deg max error), torque identity holds."""
    L, err = _sine_on_pendulum(timestep)
    _, ref = _sine_on_pendulum(0.001)
    assert L["t"].size == int(round(3.0 / timestep))
    assert err < 4.0 and abs(err - ref) < 0.3, (err, ref)
    np.testing.assert_allclose(L["tau"], L["force"] * L["dxdtheta"], rtol=1e-12)


# ---------------------------------------------------------------- guards

def _attach_error(m, spec, match):
    with pytest.raises(AttachError, match=match):
        hydrobiped.attach(m, {"j": spec})
    assert mujoco.get_mjcb_control() is None       # nothing installed on refusal


def test_guard_fourbar_toggle_point():
    model = load_model().replace(**{"linkage.theta_max": math.radians(80.0)})
    _attach_error(_pendulum(), hydrobiped.HydraulicJoint(circuit=model),
                  r"joint 'j': four-bar toggle point at theta = 7\d\.\d deg")


def test_guard_slider_crank_dead_centre():
    sc = SliderCrank(theta_range=(-1.0, 1.7))       # dead centre at theta = pi/2
    _attach_error(_pendulum(), hydrobiped.HydraulicJoint(linkage=sc),
                  r"joint 'j': slider-crank toggle point at theta = 90\.\d deg")


def test_guard_cylinder_stroke_end():
    lever = LeverArm(radius=0.1, x_at_zero=0.066, theta_range=(-1.0, 1.0))
    _attach_error(_pendulum(), hydrobiped.HydraulicJoint(linkage=lever),
                  r"joint 'j': the lever arm puts the piston at x = -34\.0 mm .*stroke end")


def test_guard_joint_outside_working_range():
    m = _pendulum()
    with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint()}):
        d = mujoco.MjData(m)
        d.qpos[0] = math.radians(50.0)
        with pytest.raises(AttachError, match=r"joint 'j': angle 50\.00 deg at t = 0\.0000 s "
                                              r"is outside the four-bar's working range "
                                              r"-60\.00\.\.45\.00 deg"):
            mujoco.mj_step(m, d)


def test_guard_not_a_hinge_and_no_actuator():
    _attach_error(_pendulum(joint="type=\"slide\" axis=\"1 0 0\""), hydrobiped.HydraulicJoint(),
                  r"joint 'j': is a slide joint; a hydraulic joint needs a hinge")
    _attach_error(_pendulum(actuator=""), hydrobiped.HydraulicJoint(),
                  r"joint 'j': has no actuator to write")
    _attach_error(_pendulum(actuator="<position joint=\"j\" kp=\"10\"/>"),
                  hydrobiped.HydraulicJoint(), r"joint 'j': actuator .* is not a torque motor")
    with pytest.raises(AttachError, match=r"joint 'k': no such joint"):
        hydrobiped.attach(_pendulum(), {"k": hydrobiped.HydraulicJoint()})


def test_guard_timestep_ratio_and_bad_declaration():
    _attach_error(_pendulum(timestep=0.0007), hydrobiped.HydraulicJoint(),
                  r"joint 'j': timestep 0.0007 s and control period 0.001 s")
    bad = '<custom><text name="hydrobiped:j" data="circuit=reference_bench colour=red"/></custom>'
    with pytest.raises(AttachError, match=r"joint 'j' \(MJCF text hydrobiped:j\): unknown key 'colour'"):
        hydrobiped.attach(_pendulum(custom=bad))


def test_declaration_linkages_and_overrides():
    text = ('<custom><text name="hydrobiped:j" data="linkage=slider_crank crank=0.05 rod=0.2 '
            'x0=0.07 range_deg=-40,40 offset_deg=10 sign=-1 seed=3 controller=improved '
            'feedback.servo_kp=2500"/></custom>')
    spec = declared_joints(_pendulum(custom=text))["j"]
    assert spec.linkage == SliderCrank(crank=0.05, rod=0.2, x_at_zero=0.07,
                                       theta_range=(math.radians(-40), math.radians(40)))
    assert (spec.offset, spec.sign, spec.seed, spec.controller) == (math.radians(10), -1.0, 3,
                                                                    "improved")
    assert spec.overrides == {"feedback.servo_kp": 2500.0}


@pytest.mark.parametrize("controller", ["baseline", "proposed"])
def test_mujoco_copy_of_the_bench_reproduces_the_bench(controller):
    """The bench's pendulum as a MuJoCo model (hydrobiped.record.live) with the
    hydraulic joint attached tracks sine-0.25 like the bench, whose circuit
    integrates the pendulum itself (one-step explicit coupling, circuit
    starting at rest: measured 1.52 vs 1.58 deg baseline, 0.86 vs 0.93 proposed)."""
    from hydrobiped.control import experiments as ex
    from hydrobiped.record.live import bench_pendulum_xml
    model = load_model()
    m = mujoco.MjModel.from_xml_string(bench_pendulum_xml(model))
    case = ex.CASES["sine-0.25"]
    spec = hydrobiped.HydraulicJoint(circuit=model, controller=controller, gains="controller")
    with hydrobiped.attach(m, {"hip": spec}) as hyd:
        _run(m, hyd, case.duration, demand=case.demand)
    L = hyd.log("hip")
    mx, _ = ex.error_stats(L["t"], L["theta_d"] - L["theta"], case.window)
    bench = ex.run_case("sine-0.25", controller).summary["max_err_deg"]
    assert abs(mx - bench) < 0.15, (mx, bench)


def test_live_bench_and_walk_with_a_stand_in_viewer():
    """hydrobiped view's loops, headless: the viewer is synced, closing it ends the run."""
    from hydrobiped.record import live
    from hydrobiped.robot.walk import ServoHipActuator

    class Viewer:
        def __init__(self, m, d, closes_after=10**9):
            self.syncs, self.left = 0, closes_after

        def is_running(self):
            self.left -= 1
            return self.left > 0

        def sync(self):
            self.syncs += 1

        def close(self):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            pass

    opened = []
    hyd = live.run_bench("sine-0.25", "proposed", lambda m, d: opened.append(Viewer(m, d)) or opened[-1],
                         seconds=0.2)
    assert hyd.log("hip")["t"].size == 200 and opened[0].syncs == 12
    assert mujoco.get_mjcb_control() is None
    res = live.run_walk_live(lambda m, d: Viewer(m, d, closes_after=3), steps=2,
                             hip_actuator=ServoHipActuator())
    assert res.interrupted and mujoco.get_mjcb_control() is None


def test_reset_after_time_goes_back_and_tuple_demand():
    """mj_resetData without reset() is refused; after reset() the run repeats
    bit for bit; a constant (angle, rate, acceleration) demand works."""
    m = _pendulum()
    with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint()}) as hyd:
        d = _run(m, hyd, 0.2, demand=(0.2, 0.0, 0.0))
        first = hyd.log("j")["tau"]
        mujoco.mj_resetData(m, d)
        with pytest.raises(AttachError, match=r"joint 'j': time went back .* call reset\(\)"):
            mujoco.mj_step(m, d)
        hyd.reset()
        _run(m, hyd, 0.2, d=d)
        np.testing.assert_array_equal(hyd.log("j")["tau"], first)
    with pytest.raises(KeyError, match="no hydraulic joint 'k'"):
        hyd.demand["k"] = 0.0



# ------------------------------------------------- the default gains (issue 11)

def _tuning():
    """scripts/tune_attach.py as a module: the tuning rule's figures and its loads."""
    spec = importlib.util.spec_from_file_location("tune_attach", ROOT / "scripts" / "tune_attach.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_default_gains_are_a_realistic_drive():
    """attach's defaults: the bench's structure on a slew-limited drive; no torque
    servo, no stiff force loop, the paper's mode selection (docs/api.md, Gains)."""
    shipped = load_controller_params(models_dir() / f"{DEFAULT_CONTROLLER_FILE}.toml")
    for name in ("baseline", "proposed", "improved"):
        p = shipped.for_controller(name)
        fb, pm = p.feedback, p.pressure_mode
        assert fb.servo_kp == 0.0 and fb.servo_kd == 0.0 and fb.torque_feedforward == 0.0
        assert fb.rate_gain == 0.0 and fb.compression_ff == 0.0 and fb.force_highpass == 0.0
        assert 0.0 < fb.force_gain <= 2e-4    # <= 200 mm/s per kN (the former loop: 2000)
        assert p.drive.max_slew == 50000.0
        assert pm.side_from_demand == 1.0 and pm.valve_opening > 0.0 and pm.switch_dp > 0.0
        assert pm.rest_side == 0.0


@pytest.mark.parametrize("controller, max_err", [("proposed", 3.5),    # measured 2.83 deg
                                                 ("baseline", 6.5)])   # measured 5.35 deg
def test_defaults_meet_the_tuning_rule_on_the_example(controller, max_err):
    """The shipped file under scripts/tune_attach.py's rule (docs/api.md, Gains):
    damping, growth with a 10 ms motor lag, actuation (pump reversals, PFCV
    switches per demand reversal, speed-limit fraction, max slew) and quiet holds."""
    T = _tuning()
    o = T.evaluate(T.params(), controller)
    assert o["err"] < max_err, o                          # max error on 1-6 s
    assert min(o["zeta"], o["zeta_lag"]) >= 0.35, o
    assert o["err_lag"] <= 1.25 * o["err"], o
    assert o["pump_rev"] <= 2.0 and o["pfcv_sw"] <= 1.0, o     # counts per demand reversal
    assert o["at_limit"] <= 0.01, o
    assert o["max_slew"] <= 50000.0 * (1 + 1e-6), o
    assert max(o["hold_ptp"], o["hold_ptp_heavy"]) <= 0.5, o


@pytest.mark.xfail(strict=True, reason="the former stiff, unlimited-slew loop tracked the example "
                   "within 0.16 deg; a 50,000 rpm/s drive with the bench's structure: "
                   "2.83 deg, the PFCV transit at the lower reversal (docs/api.md)")
def test_example_tracks_within_half_a_degree():
    T = _tuning()
    err, _, _ = T.example_run(T.params())
    assert err < 0.5, err


# the defaults on other loads (scripts/tune_attach.py loads): the heavy link's hold
# is in the tuning rule; the light link and the joint without gravity load are not

def test_defaults_on_a_joint_without_gravity_load():
    """A vertical hinge (no gravity torque, 3 kg at 0.22 m): tracks the example's
    sine within the actuation limits and holds a constant demand without a limit
    cycle (measured: 2.28 deg; 1.0 / 1.0 per reversal; hold 0.059 deg p-p at 12-16 s,
    no pump reversal, no chamber at the cavitation floor)."""
    T = _tuning()
    xml = T.LOADS["no gravity load: vertical axis, 3 kg at 0.22 m"]
    err, act = T.sine_figures(xml)
    assert err < 2.9, (err, act)
    assert act["pump_reversals_per_demand_reversal"] <= 2.0, act
    assert act["pfcv_switches_per_demand_reversal"] <= 1.0, act
    assert act["speed_limit_fraction"] <= 0.01, act
    hold = T.hold_figures(xml, seconds=16.0, window=(12.0, 16.0))
    assert hold["err_ptp_deg"] < 0.3 and hold["at_cavitation_floor"] == 0.0, hold
    assert hold["pump_reversals_per_s"] <= 0.5, hold


def test_defaults_on_a_heavy_and_a_light_link_track():
    """10 kg at 0.3 m holds (measured 0.076 deg p-p, part of the rule); 1 kg at
    0.1 m tracks the example's sine (measured 1.81 deg, 1.0 / 1.0 per reversal)."""
    T = _tuning()
    hold = T.hold_figures(T.LOADS["heavy: 10 kg at 0.3 m"])
    assert hold["err_ptp_deg"] < 0.5 and hold["at_cavitation_floor"] == 0.0, hold
    err, act = T.sine_figures(T.LOADS["light: 1 kg at 0.1 m"])
    assert err < 2.3, (err, act)
    assert act["pump_reversals_per_demand_reversal"] <= 2.0, act
    assert act["pfcv_switches_per_demand_reversal"] <= 1.0, act


@pytest.mark.xfail(strict=True, reason="measured 15.6 deg max error and 2.8 pump reversals per "
                   "demand reversal: the defaults, tuned on the 3 kg arm, are too slow for a "
                   "10 kg link on a 17 deg 0.5 Hz sine (docs/api.md, Gains)")
def test_heavy_link_tracks_the_example_sine_within_the_actuation_limits():
    T = _tuning()
    err, act = T.sine_figures(T.LOADS["heavy: 10 kg at 0.3 m"])
    assert err < 5.0 and act["pump_reversals_per_demand_reversal"] <= 2.0, (err, act)


@pytest.mark.xfail(strict=True, reason="limit cycle: a 1 kg, 0.1 m link holding 0.2 rad cycles "
                   "at 0.5 Hz, 5.5 deg peak-to-peak, one pump reversal per second (chambers "
                   "above the cavitation floor; docs/api.md, Gains)")
def test_light_link_holds_without_a_limit_cycle():
    T = _tuning()
    hold = T.hold_figures(T.LOADS["light: 1 kg at 0.1 m"], seconds=16.0, window=(12.0, 16.0))
    assert hold["err_ptp_deg"] < 0.5, hold
