"""Short walk with servo hips: no fall, stretched knee, determinism."""
import dataclasses

import mujoco
import numpy as np
import pytest

from hydrobiped.robot import walk


@dataclasses.dataclass
class DelayedServoHipActuator:
    """Test double: a hip that tracks worse than the stiff servo, for
    robustness tests: PD (default kp 400 Nm/rad, kd 20 Nm s/rad) on a demand
    that reaches the servo ``delay`` seconds late (transport delay), torque
    saturated at ``tau_max`` (default 140 Nm, the low end of the hydraulic hip)."""

    kp: float = 400.0
    kd: float = 20.0
    tau_max: float = 140.0
    delay: float = 0.008    # s

    def __post_init__(self):
        self.reset()

    def reset(self) -> None:
        self._buf: dict = {}

    def torque(self, side, t, theta, omega, theta_demand, omega_demand, dt,
               alpha_demand=0.0, torque_ff=0.0):
        n = max(int(round(self.delay / dt)), 0)
        buf = self._buf.get(side)
        if buf is None:
            buf = self._buf[side] = [(theta_demand, omega_demand)] * n
        buf.append((theta_demand, omega_demand))
        th_d, om_d = buf.pop(0)
        tau = self.kp * (th_d - theta) + self.kd * (om_d - omega)
        return float(min(max(tau, -self.tau_max), self.tau_max))


@pytest.fixture(scope="module")
def short_walk():
    return walk.run_walk(steps=4)


def test_short_walk_does_not_fall(short_walk):
    r = short_walk
    assert not r.fell
    assert r.steps_completed == 4
    # 4 steps of 0.25 m, the last one a closing step: 0.75 m of CoM travel
    assert 0.6 < r.distance_m < 0.85


def test_short_walk_stretched_knee_and_tracking(short_walk):
    r = short_walk
    assert r.knee_stance_max_flexion_deg < 10.0
    assert r.ik_max_pos_residual_m < 1e-3
    assert r.ik_max_rot_residual_rad < 1e-2
    for s in ("left", "right"):
        assert r.hip_pitch_max_err_deg[s] < 3.0
        assert r.hip_pitch_rms_err_deg[s] < 1.0


def test_time_series_shapes(short_walk):
    r = short_walk
    n = len(r.time)
    assert r.qpos.shape == (n, 23)
    assert r.hip_demand.shape == r.hip_actual.shape == (n, 2)
    assert r.foot_force.shape == r.zmp.shape == (n, 2)
    # the feet carry the weight on average (63.9 kg * 9.81)
    assert abs(r.foot_force.sum(axis=1)[500:].mean() - 63.902 * 9.81) < 30.0


def test_contacts_support_polygon_and_score_window(short_walk):
    r = short_walk
    assert r.score_start_s == pytest.approx(1.2)
    assert not r.interrupted
    nc = len(r.t_contacts)
    assert nc == len(r.contacts) == len(r.support_polygon)
    assert nc == pytest.approx(r.time[-1] / walk.CONTACT_PERIOD, abs=2)
    assert np.all(np.diff(r.t_contacts) > 0)
    fz = []
    for (p, f), poly in zip(r.contacts, r.support_polygon):
        assert p.shape == f.shape and p.ndim == 2 and p.shape[1] == 3
        assert poly.ndim == 2 and poly.shape[1] == 3
        fz.append(f[:, 2].sum())
        if len(poly) >= 3:      # counter-clockwise hull on the ground
            x, y = poly[:, 0], poly[:, 1]
            assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
            assert np.all(poly[:, 2] == 0.0)
    # world-frame force vectors on the robot carry its weight on average
    assert abs(np.mean(fz[25:]) - 63.902 * 9.81) < 40.0


def test_keyboard_interrupt_returns_partial_result():
    class Interrupting(walk.ServoHipActuator):
        def torque(self, side, t, *a, **k):
            if t >= 1.5:
                raise KeyboardInterrupt
            return super().torque(side, t, *a, **k)

    r = walk.run_walk(steps=2, hip_actuator=Interrupting())
    assert r.interrupted and not r.fell
    assert r.time[-1] == pytest.approx(1.5, abs=2e-3)
    n = len(r.time)
    assert r.qpos.shape[0] == r.hip_torque.shape[0] == n
    assert np.all(r.t_contacts < r.time[-1] + 1e-9)
    assert mujoco.get_mjcb_control() is None


def test_pluggable_hip_actuator_is_called_and_run_is_pure():
    calls = []

    class Recording(walk.ServoHipActuator):
        def reset(self):
            calls.clear()

        def torque(self, side, t, *a, **k):
            calls.append(side)
            return super().torque(side, t, *a, **k)

    a = walk.run_walk(steps=1, hip_actuator=Recording())
    n = len(a.time)
    assert calls.count("left") == n and calls.count("right") == n
    b = walk.run_walk(steps=1, hip_actuator=Recording())
    np.testing.assert_array_equal(a.qpos, b.qpos)
    assert mujoco.get_mjcb_control() is None


def test_balance_gains_follow_the_hip_actuator():
    """Servo hips keep the pelvis-attitude ankle PD; the hydraulic hips ask
    for the leg-attitude one (docs/control.md, "The robot's hips")."""
    from hydrobiped.robot.hydraulic_hip import HydraulicHips
    assert walk.balance_gains_for(walk.ServoHipActuator()) == walk.BalanceGains()
    assert walk.BalanceGains().ankle_leg_att == 0.0
    g = walk.balance_gains_for(HydraulicHips)
    assert g.ankle_leg_att == 1.0
    assert g == walk.BalanceGains(ankle_leg_att=1.0)


@pytest.mark.slow
def test_20_step_walk_servo_hips_does_not_fall():
    r = walk.run_walk(steps=20)
    assert not r.fell, f"fell at {r.fall_time_s} s"
    assert r.steps_completed == 20
    assert r.knee_stance_max_flexion_deg < 10.0
    assert r.ik_max_pos_residual_m < 1e-3 and r.ik_max_rot_residual_rad < 1e-2


@pytest.mark.slow
@pytest.mark.xfail(reason="balance not yet robust to a lagging, weak hip "
                          "(DCM/ZMP stabiliser: falls at 5.92 s, after 4 steps; "
                          "was 3.84 s); see the walk report", strict=True)
def test_8_step_walk_degraded_hip_does_not_fall():
    hip = DelayedServoHipActuator(kp=400.0, kd=20.0, tau_max=140.0, delay=0.008)
    r = walk.run_walk(steps=8, hip_actuator=hip)
    assert not r.fell, f"fell at {r.fall_time_s} s"


def test_delayed_hip_actuator_delays_and_saturates():
    a = DelayedServoHipActuator(kp=400.0, kd=0.0, tau_max=140.0, delay=0.005)
    taus = [a.torque("left", k * 0.001, 0.0, 0.0, 0.1 if k >= 1 else 0.0, 0.0, 0.001)
            for k in range(10)]
    assert taus[:6] == [0.0] * 6          # demand step at k=1 arrives 5 ms later
    assert taus[6] == 40.0
    assert a.torque("right", 0, 0.0, 0.0, 1.0, 0.0, 0.001) == 140.0


def test_batched_hip_step_equals_per_hip_protocol():
    """ServoHipActuator.step (both hips in one call, the walk's fast path)
    and the per-hip torque() protocol (a subclass that overrides torque)
    give the same walk to the bit."""
    class PerHip(walk.ServoHipActuator):
        def torque(self, *a, **k):
            return super().torque(*a, **k)

    assert walk._batched(walk.ServoHipActuator()) and not walk._batched(PerHip())
    a = walk.run_walk(steps=1, hip_actuator=walk.ServoHipActuator())
    b = walk.run_walk(steps=1, hip_actuator=PerHip())
    np.testing.assert_array_equal(a.qpos, b.qpos)
    np.testing.assert_array_equal(a.hip_torque, b.hip_torque)


def test_hooks_run_every_step_and_can_push_or_stop():
    """hooks(k, t, m, d) run before every mj_step: a lateral push on the
    pelvis moves the CoM; a hook raising KeyboardInterrupt stops the walk."""
    seen = []

    def push(k, t, m, d):
        seen.append(k)
        d.xfrc_applied[m.body("pelvis").id, 1] = 80.0 if 1.0 <= t < 1.1 else 0.0

    def stop(k, t, m, d):
        if t >= 1.3:
            raise KeyboardInterrupt

    r = walk.run_walk(steps=1, hooks=[push, stop])
    base = walk.run_walk(steps=1, hooks=[stop])
    assert r.interrupted and r.time[-1] == pytest.approx(1.3, abs=2e-3)
    assert seen == list(range(len(seen))) and len(seen) == len(r.time) + 1
    np.testing.assert_array_equal(r.com[:1000], base.com[:1000])      # before the push
    assert r.com[-1, 1] - base.com[-1, 1] > 1e-3                     # pushed to +y


@pytest.mark.xfail(strict=True, reason="measured: with the planned hip-acceleration bound "
                   "(hip_accel_max 100 rad/s^2) the servo-hip walk falls sideways at 6.61 s "
                   "(seed 1; 10 of 15 servo walks at 0.15-0.30 m fall, none without the "
                   "bound); the bound is off by default (docs/robot.md)")
def test_servo_walk_with_the_hip_accel_bound_does_not_fall():
    """The plan with the hips' acceleration bound (ik.accel_limited_pass) on
    the stiff servo hips, 8 steps, seed 1: it should walk as the unbounded
    plan does (test_20_step_walk_servo_hips_does_not_fall)."""
    from hydrobiped.robot import gait
    params = dataclasses.replace(gait.GaitParams(), steps=8, hip_accel_max=100.0)
    r = walk.run_walk(params=params, seed=1)
    assert not r.fell, f"fell at {r.fall_time_s} s ({r.fall_cause})"


def test_gait_for_hips_bounds_only_drive_limited_hips():
    """The plan bounds the hip-pitch acceleration for hips that declare
    ``drive_limited`` (the hydraulic hips), from robot.toml [hydraulic_hip],
    unless the gait sets its own bound; the servo hips' plan is unchanged."""
    import dataclasses
    from hydrobiped.robot import gait
    from hydrobiped.robot.hydraulic_hip import HydraulicHips
    from hydrobiped.robot.parameters import load_robot_params
    rp = load_robot_params()
    g = gait.GaitParams()
    assert g.hip_accel_max == 0.0 and rp.hydraulic_hip.hip_accel_max == 100.0
    servo = walk.ServoHipActuator(4000.0, 60.0, 300.0)
    assert walk.gait_for_hips(servo, g, rp) is g
    assert walk.gait_for_hips(HydraulicHips("proposed"), g, rp).hip_accel_max == 100.0
    own = dataclasses.replace(g, hip_accel_max=70.0)
    assert walk.gait_for_hips(HydraulicHips("proposed"), own, rp).hip_accel_max == 70.0
    none = dataclasses.replace(rp, hydraulic_hip=dataclasses.replace(rp.hydraulic_hip,
                                                                       hip_accel_max=0.0))
    assert walk.gait_for_hips(HydraulicHips("proposed"), g, none).hip_accel_max == 0.0
