"""MJCF model checks: MuJoCo and Pinocchio agree on the same file."""
import mujoco
import numpy as np
import pinocchio as pin

from hydrobiped import robot as rb


def _random_qpos(rng, r):
    qpos = r.neutral_qpos()
    qpos[0:3] = rng.uniform(-0.5, 0.5, 3) + [0, 0, 0.9]
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[7:] = rng.uniform(-0.6, 0.6, r.mj_model.nq - 7)
    return qpos


def test_joint_names_and_order_agree():
    r = rb.load_robot()
    mj_names = [r.mj_model.joint(i).name for i in range(r.mj_model.njnt)]
    assert mj_names == ["root", *rb.JOINT_NAMES]
    assert list(r.pin_model.names)[1:] == mj_names
    assert r.mj_model.nq == r.pin_model.nq == 23
    assert r.mj_model.nv == r.pin_model.nv == 22
    for name in rb.JOINT_NAMES:  # same addresses (qpos addr - 0, pin idx_q)
        assert r.joint_qpos(name) == r.pin_q_index(name)
        assert r.joint_qvel(name) == r.pin_v_index(name)


def test_mass_and_height_like_wabian():
    r = rb.load_robot()
    assert abs(r.total_mass - pin.computeTotalMass(r.pin_model)) < 1e-9
    assert 62.0 < r.total_mass < 66.0
    d = mujoco.MjData(r.mj_model)
    d.qpos[:] = r.neutral_qpos()
    mujoco.mj_kinematics(r.mj_model, d)
    sole_z = d.site_xpos[r.site_id("left_sole")][2]
    head_top = d.xpos[r.body_id("head")][2] + 0.19
    assert 1.43 < head_top - sole_z < 1.53


def test_foot_kinematics_agree_random_configurations():
    r = rb.load_robot()
    d = mujoco.MjData(r.mj_model)
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(20):
        qpos = _random_qpos(rng, r)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(r.mj_model, d)
        oMf = r.pin_sole_placements(rb.qpos_mj_to_pin(qpos))
        for side in rb.SIDES:
            sid = r.site_id(rb.SOLE_SITES[side])
            worst = max(worst, np.abs(d.site_xpos[sid] - oMf[side].translation).max())
            R_mj = d.site_xmat[sid].reshape(3, 3)
            assert np.abs(R_mj - oMf[side].rotation).max() < 1e-9
    assert worst < 1e-9


def test_velocity_conversion_matches_site_velocity():
    r = rb.load_robot()
    m = r.mj_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    qpos = _random_qpos(rng, r)
    qvel = rng.normal(size=m.nv)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    sid = r.site_id("left_sole")
    vel6 = np.zeros(6)  # [rot; lin] in world frame
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, sid, vel6, 0)
    q, v = rb.qpos_mj_to_pin(qpos), rb.qvel_mj_to_pin(qpos, qvel)
    pin.forwardKinematics(r.pin_model, r.pin_data, q, v)
    pin.updateFramePlacements(r.pin_model, r.pin_data)
    fv = pin.getFrameVelocity(r.pin_model, r.pin_data, r.pin_frame("left_sole"),
                              pin.LOCAL_WORLD_ALIGNED)
    assert np.allclose(fv.linear, vel6[3:], atol=1e-9)
    assert np.allclose(fv.angular, vel6[:3], atol=1e-9)
    assert np.allclose(rb.qvel_pin_to_mj(q, v), qvel, atol=1e-12)
    assert np.allclose(rb.qpos_pin_to_mj(q), qpos)
