"""hydrobiped.attach: hydraulic joints on plain MuJoCo models.

Checked against independent truths: the four-bar's own kinematics (torque =
F dx/dtheta), MuJoCo's actuator force and gravity torque (static hold), the
Python reference path (SensorModel.read, controller.step, Circuit.step) for
the compiled kernel, and solo runs for two models in one process.
"""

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
    assert max_err < 0.5, text        # measured 0.16 deg (0.3 rad = 17 deg amplitude)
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
    assert np.abs(L["theta_d"] - L["theta"])[late].max() < math.radians(0.5)
    assert np.any(L["mode"] == 1)                            # the PFCV switches, pressure mode used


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
        _run(m, hyd, 2.0, demand=hold, d=d)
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


@pytest.mark.parametrize("timestep", [0.0005, 0.002])
def test_timestep_other_than_control_period(timestep):
    """h = T/2 (controller every 2nd step, command held) and h = 2T (two
    controller periods per step): still tracks, torque identity holds."""
    m = _pendulum(timestep=timestep)
    with hydrobiped.attach(m, {"j": hydrobiped.HydraulicJoint(circuit="robot_hip")}) as hyd:
        _run(m, hyd, 1.5, demand=0.3)
    L = hyd.log("j")
    assert L["t"].size == int(round(1.5 / timestep))
    assert abs(L["theta"][-1] - 0.3) < math.radians(0.2)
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

