"""Steps from contacts and fall causes (issue 15, item 7)."""
import copy

import mujoco
import numpy as np
import pytest

from hydrobiped.robot import footsteps as fs
from hydrobiped.robot import gait as gt
from hydrobiped.robot import ik as ikm
from hydrobiped.robot import model as rb


@pytest.fixture(scope="module")
def planned():
    """The plan and its IK solution, played back as a perfect walk: forces
    from the plan's contacts, qpos from the IK (the truth: every step lands
    exactly on its plan, up to the IK residual < 1 mm)."""
    robot = rb.load_robot()
    plan, ikres, _ = ikm.solve_gait(robot, gt.GaitParams(steps=4))
    force = np.stack([np.where(plan.contact[s] & ~(plan.foot_pos[s][:, 2] > 0.003), 300.0, 0.0)
                      for s in rb.SIDES], 1)
    sites = {s: robot.site_id(rb.SOLE_SITES[s]) for s in rb.SIDES}
    return robot, plan, ikres, force, sites


def test_touchdown_index():
    f = np.array([300, 300, 10, 0, 0, 30, 60, 300, 300], float)
    assert fs._touchdown_index(f, 0, 5, 9) == 6
    assert fs._touchdown_index(f, 0, 2, 9) is None        # never unloaded in the window
    assert fs._touchdown_index(f, 0, 5, 6) is None        # no touchdown before the end
    # a 1-sample dip at toe-off is not a swing when 2 low samples are asked for
    g = np.array([300, 10, 300, 300, 10, 10, 10, 60, 300], float)
    assert fs._touchdown_index(g, 0, 5, 9, n_low=1) == 2
    assert fs._touchdown_index(g, 0, 5, 9, n_low=2) == 7
    assert fs._touchdown_index(g, 0, 5, 9, n_low=4) is None
    # a scuff early in the swing (down at 4, up again) is not the touchdown
    h = np.array([300, 0, 0, 0, 300, 0, 0, 0, 0, 0, 300], float)
    assert fs._touchdown_index(h, 0, 10, 11, n_low=2) == 10
    assert fs._touchdown_index(h, 0, 6, 11, n_low=2) == 4     # down at mid swing


def test_perfect_walk_counts_every_step(planned):
    robot, plan, ikres, force, sites = planned
    n, td = fs.count_steps(robot.mj_model, plan.t, ikres.qpos, force, plan, sites)
    assert n == 4 and len(td) == 4
    for t in td:
        assert t.counted
        assert t.error_m < 2e-3 and t.world_error_m < 2e-3
        assert abs(t.t_touch_s - t.t_planned_s) < 0.02


def test_shifted_robot_counts_a_misplaced_step_does_not(planned):
    robot, plan, ikres, force, sites = planned
    q = ikres.qpos.copy()
    q[:, 0] += 0.08       # the whole walk 8 cm forward: drift, not a bad step
    n, td = fs.count_steps(robot.mj_model, plan.t, q, force, plan, sites)
    assert n == 4
    assert all(abs(t.world_error_m - 0.08) < 3e-3 and t.error_m < 2e-3 for t in td)
    bad = copy.copy(plan)           # step 2 planned 6 cm further left than it lands
    bad.foot_pos = dict(plan.foot_pos)
    st = plan.footsteps[2]
    fp = plan.foot_pos[st.side].copy()
    fp[plan.t >= st.t_land - 0.05, 1] += 0.06
    bad.foot_pos[st.side] = fp
    n, td = fs.count_steps(robot.mj_model, plan.t, ikres.qpos, force, bad, sites)
    # step 2 lands 6 cm off its plan; step 3 then starts from that foot, so
    # it is 6 cm off its plan relative to it too
    assert n == 2 and td[1].counted and not td[2].counted and not td[3].counted
    assert td[2].error_m == pytest.approx(0.06, abs=3e-3)
    assert td[3].error_m == pytest.approx(0.06, abs=3e-3)
    f2 = force.copy()               # step 3's foot never lands
    f2[plan.t >= plan.footsteps[3].t_lift, 1 if plan.footsteps[3].side == "right" else 0] = 0.0
    n, td = fs.count_steps(robot.mj_model, plan.t, ikres.qpos, f2, plan, sites)
    assert n == 3 and td[3].t_touch_s is None


def test_fall_monitor_causes(planned):
    robot, plan, ikres, _, sites = planned
    m = robot.mj_model
    d = mujoco.MjData(m)
    trunk = robot.body_id("trunk")
    sid = [sites[s] for s in rb.SIDES]
    foot_plan = np.zeros((1, 2, 2))
    stance = np.ones((1, 2), bool)

    def state(z=None, pitch=0.0, dx_foot=0.0):
        d.qpos[:] = ikres.qpos[0]
        if z is not None:
            d.qpos[2] = z
        d.qpos[3:7] = [np.cos(pitch / 2), 0, np.sin(pitch / 2), 0]
        mujoco.mj_forward(m, d)
        foot_plan[0] = d.site_xpos[sid, :2]
        foot_plan[0, 0, 0] += dx_foot
        return d
    mon = fs.FallMonitor(trunk, sid, foot_plan, stance)
    assert mon.check(0, state(), np.array([300.0, 300.0])) is None
    assert mon.check(0, state(dx_foot=0.14), np.array([300.0, 300.0])) is None
    assert mon.check(0, state(dx_foot=0.16), np.array([10.0, 300.0])) is None   # unloaded
    assert mon.check(0, state(dx_foot=0.16), np.array([300.0, 300.0])) == "foot_off_plan"
    assert "off their planned relative position" in mon.detail
    fp = foot_plan.copy()
    mon = fs.FallMonitor(trunk, sid, fp, stance)
    state()
    fp[:] = foot_plan + 0.3          # both feet off the world plan alike: drift, no fall
    assert mon.check(0, d, np.array([300.0, 300.0])) is None
    st1 = np.array([[True, False]])  # single support: no relative check
    assert fs.FallMonitor(trunk, sid, foot_plan, st1).check(
        0, state(dx_foot=0.3), np.array([300.0, 300.0])) is None
    assert fs.FallMonitor(trunk, sid, foot_plan, stance).check(0, state(z=0.5)) == "pelvis_height"
    assert fs.FallMonitor(trunk, sid, foot_plan, stance).check(
        0, state(pitch=np.deg2rad(40))) == "trunk_tilt"
    assert fs.FallMonitor(trunk, sid, foot_plan, stance).check(
        0, state(pitch=np.deg2rad(30))) is None
