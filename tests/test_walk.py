"""Short walk with servo hips: no fall, stretched knee, determinism."""
import mujoco
import numpy as np
import pytest

from hydrobiped import walk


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
    from hydrobiped.hydraulic_hip import HydraulicHips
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
    hip = walk.DelayedServoHipActuator(kp=400.0, kd=20.0, tau_max=140.0, delay=0.008)
    r = walk.run_walk(steps=8, hip_actuator=hip)
    assert not r.fell, f"fell at {r.fall_time_s} s"


def test_delayed_hip_actuator_delays_and_saturates():
    a = walk.DelayedServoHipActuator(kp=400.0, kd=0.0, tau_max=140.0, delay=0.005)
    taus = [a.torque("left", k * 0.001, 0.0, 0.0, 0.1 if k >= 1 else 0.0, 0.0, 0.001)
            for k in range(10)]
    assert taus[:6] == [0.0] * 6          # demand step at k=1 arrives 5 ms later
    assert taus[6] == 40.0
    assert a.torque("right", 0, 0.0, 0.0, 1.0, 0.0, 0.001) == 140.0
