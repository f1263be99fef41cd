"""MJCF model checks: MuJoCo and Pinocchio agree on the same file."""
import mujoco
import numpy as np
import pinocchio as pin

from hydrobiped.robot import model as rb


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


# ---- the MJCF as a MuJoCo user gets it: scene, keyframe, sensors, classes

def _home(r):
    m = r.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(rb.HOME_KEY).id)
    mujoco.mj_forward(m, d)
    return m, d


def _hold_home(r, seconds, disable_actuation=False):
    """Simulate from ``home``: servos at the keyframe ctrl, the hip pitch
    motors driven by the walk's stiff servo PD; returns (m, d)."""
    from hydrobiped.robot.walk import ServoHipActuator
    m, d = _home(r)
    if disable_actuation:
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    pd = ServoHipActuator()
    hips = [(r.joint_qpos(f"{s}_hip_pitch"), r.joint_qvel(f"{s}_hip_pitch"),
             r.actuator_id(f"{s}_hip_pitch_motor")) for s in rb.SIDES]
    q_home = [d.qpos[qa] for qa, _, _ in hips]
    for _ in range(int(round(seconds / m.opt.timestep))):
        for (qa, va, act), q0 in zip(hips, q_home):
            d.ctrl[act] = pd.torque("", d.time, d.qpos[qa], d.qvel[va], q0, 0.0,
                                    m.opt.timestep)
        mujoco.mj_step(m, d)
    return m, d


def test_robot_file_has_no_world_things_and_scene_adds_them():
    robot_only = mujoco.MjModel.from_xml_path(str(rb.MODEL_PATH))
    assert not np.any(robot_only.geom_bodyid == 0)      # no floor
    assert robot_only.nlight == 0
    r = rb.load_robot()
    m = r.mj_model
    assert r.scene_path == rb.SCENE_PATH and r.path == rb.MODEL_PATH
    floor = m.geom("floor")
    assert m.geom_bodyid[floor.id] == 0 and m.geom_type[floor.id] == mujoco.mjtGeom.mjGEOM_PLANE
    assert m.nlight >= 1 and mujoco.mjtTexture.mjTEXTURE_SKYBOX in set(m.tex_type)
    # the scene adds world things only: same bodies, joints, actuators
    assert (m.nbody, m.njnt, m.nu, m.nsensor) == (robot_only.nbody, robot_only.njnt,
                                                  robot_only.nu, robot_only.nsensor)
    assert np.array_equal(m.body_mass, robot_only.body_mass)


def test_home_keyframe_stands_on_the_floor():
    r = rb.load_robot()
    m, d = _home(r)
    soles = [g for g in range(m.ngeom) if m.geom_contype[g] and m.geom_conaffinity[g] == 0
             and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
             and m.body(m.geom_bodyid[g]).name.endswith(("_foot", "_toe_link"))]
    assert len(soles) == 12
    bottoms = np.array([d.geom_xpos[g][2] - m.geom_size[g][0] for g in soles])
    assert np.all(np.abs(bottoms) < 1e-3)        # all on the floor, none floating
    # no geom penetrates anything by more than 1 mm
    assert all(d.contact.dist[i] > -1e-3 for i in range(d.ncon))
    # every other collision geom clears the floor
    for g in range(m.ngeom):
        if m.geom_group[g] == 3 and g not in soles and m.geom_bodyid[g] != 0:
            assert mujoco.mj_geomDistance(m, d, g, m.geom("floor").id, 0.5, None) > 1e-3
    # the same configuration in Pinocchio
    home_pin = r.pin_model.referenceConfigurations[rb.HOME_KEY]
    assert np.allclose(home_pin, rb.qpos_mj_to_pin(r.home_qpos()), atol=1e-12)
    # the keyframe's servo set-points are the keyframe's joint angles
    for i in range(m.nu):
        if m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE:
            j = m.actuator_trnid[i, 0]
            assert m.key(rb.HOME_KEY).ctrl[i] == m.key(rb.HOME_KEY).qpos[m.jnt_qposadr[j]]


def test_home_holds_and_sensors_read_the_standing_robot():
    r = rb.load_robot()
    m0, d0 = _home(r)
    p0 = d0.xpos[r.body_id(rb.PELVIS_BODY)].copy()
    m, d = _hold_home(r, 3.0)
    mujoco.mj_forward(m, d)       # sensors of the current state (mj_step's are one step old)
    p = d.xpos[r.body_id(rb.PELVIS_BODY)]
    assert np.abs(p[:2] - p0[:2]).max() < 5e-3          # settles 2 mm back, no slide
    tilt = np.arccos(d.xmat[r.body_id("trunk")][8])
    assert tilt < np.deg2rad(1.0)                        # upright (0.2 deg)
    assert -4e-3 < p[2] - p0[2] < 1e-3                   # settles into the soft floor
    assert np.abs(d.qvel).max() < 1e-3                   # at rest
    weight = r.total_mass * -m.opt.gravity[2]
    touch = sum(r.sensor(d, f"{s}_{part}_touch")[0] for s in rb.SIDES
                for part in ("foot", "toe"))
    assert abs(touch - weight) < 0.01 * weight           # the floor carries the robot
    for s in rb.SIDES:                                   # shared about evenly
        f = r.sensor(d, f"{s}_foot_touch")[0] + r.sensor(d, f"{s}_toe_touch")[0]
        assert 0.4 * weight < f < 0.6 * weight
    imu_rot = d.site_xmat[r.site_id("imu")].reshape(3, 3)
    g_local = imu_rot.T @ -m.opt.gravity                 # specific force at rest
    assert np.allclose(r.sensor(d, "imu_accel"), g_local, atol=0.02)
    assert np.abs(r.sensor(d, "imu_gyro")).max() < 1e-3
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, d.site_xmat[r.site_id("imu")])
    assert np.allclose(r.sensor(d, "imu_quat"), quat, atol=1e-9)
    assert abs(r.sensor(d, "imu_quat")[0]) > np.cos(np.deg2rad(1.0) / 2)   # upright
    for j in rb.JOINT_NAMES:
        assert r.sensor(d, f"{j}_pos")[0] == d.qpos[r.joint_qpos(j)]
        assert r.sensor(d, f"{j}_vel")[0] == d.qvel[r.joint_qvel(j)]


def test_without_actuation_the_robot_falls_onto_the_floor_not_through_it():
    r = rb.load_robot()
    m, d = _hold_home(r, 2.0, disable_actuation=True)
    assert d.xpos[r.body_id(rb.PELVIS_BODY)][2] < 0.55  # it did fall
    assert all(d.contact.dist[i] > -0.02 for i in range(d.ncon))
    for b in ("pelvis", "trunk", "thorax", "head"):
        assert d.xpos[r.body_id(b)][2] > 0.0


def test_visual_and_collision_classes():
    r = rb.load_robot()
    m = r.mj_model
    robot = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
    for g in robot:
        if m.geom_group[g] == 2:      # visual: drawn, never in contact, has a material
            assert m.geom_contype[g] == m.geom_conaffinity[g] == 0
            assert m.geom_matid[g] >= 0
        else:                         # collision: group 3, collides with something
            assert m.geom_group[g] == 3
            assert m.geom_contype[g] | m.geom_conaffinity[g]
    bodies_with = {grp: {m.geom_bodyid[g] for g in robot if m.geom_group[g] == grp}
                   for grp in (2, 3)}
    assert bodies_with[2] == bodies_with[3]   # every body is drawn and collides


def _collide_pair(m, d, b1, b2):
    mujoco.mj_forward(m, d)
    ids = {m.body(b1).id, m.body(b2).id}
    return [i for i in range(d.ncon)
            if {m.geom_bodyid[g] for g in d.contact.geom[i]} == ids]


def _geom_gap(m, d, g1, g2):
    return mujoco.mj_geomDistance(m, d, m.geom(g1).id, m.geom(g2).id, 0.5, None)


def test_legs_collide_with_each_other_and_the_body_adjacent_bodies_do_not():
    r = rb.load_robot()
    m, d = _home(r)
    assert not any(m.geom_bodyid[d.contact.geom[i]].min() for i in range(d.ncon))
    # the thigh's top sits in the pelvis block in every pose: excluded pair
    assert _geom_gap(m, d, "pelvis_collision", "left_thigh_collision") < -0.01
    # hip roll towards the other leg: the feet and shanks cross
    d.qpos[r.joint_qpos("left_hip_roll")] = -0.08
    d.qpos[r.joint_qpos("right_hip_roll")] = 0.08
    assert _collide_pair(m, d, "left_foot", "right_foot")
    assert _collide_pair(m, d, "left_shank", "right_shank")
    # full hip flexion: the thigh meets the trunk, never the pelvis
    m, d = _home(r)
    d.qpos[r.joint_qpos("left_hip_pitch")] = 2.0
    assert _collide_pair(m, d, "left_thigh", "trunk")
    assert not _collide_pair(m, d, "left_thigh", "pelvis")


def test_within_one_leg_nothing_meets_inside_the_joint_ranges():
    """Why no exclusion is needed inside a leg: shank / foot (not a
    parent-child pair) stay apart over the ankle's whole range, and the foot
    stays off the thigh at full knee flexion."""
    r = rb.load_robot()
    m, d = _home(r)
    worst = np.inf
    for knee in (0.0, 2.4):
        for ap in np.linspace(-1.0, 1.0, 11):
            for ar in np.linspace(-0.6, 0.6, 7):
                d.qpos[r.joint_qpos("left_knee")] = knee
                d.qpos[r.joint_qpos("left_ankle_pitch")] = ap
                d.qpos[r.joint_qpos("left_ankle_roll")] = ar
                mujoco.mj_kinematics(m, d)
                for a_, b_ in (("shank", "foot"), ("shank", "toe"), ("thigh", "foot"),
                               ("thigh", "toe")):
                    worst = min(worst, _geom_gap(m, d, f"left_{a_}_collision",
                                                 f"left_{b_}_collision"))
    assert worst > 5e-3      # 9 mm: shank to foot at full plantar flexion and roll


def test_every_actuator_is_ctrl_limited():
    r = rb.load_robot()
    m = r.mj_model
    assert np.all(m.actuator_ctrllimited == 1)
    for i in range(m.nu):
        j = m.actuator_trnid[i, 0]
        if m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE:   # position servo
            assert np.allclose(m.actuator_ctrlrange[i], m.jnt_range[j], rtol=0, atol=1e-12)
    # enforced: a torque demand beyond the range is clipped
    m, d = _home(r)
    act = r.actuator_id("left_hip_pitch_motor")
    d.ctrl[act] = 1e4
    mujoco.mj_forward(m, d)
    assert d.actuator_force[act] == m.actuator_ctrlrange[act, 1]


def test_hip_motor_range_covers_the_hydraulic_hip():
    """The hip pitch ctrlrange must not clip the cylinder: the largest torque
    the circuit can push is the pump relief pressure on the cap area at the
    four-bar's largest lever arm over its working range."""
    from hydrobiped.robot.hydraulic_hip import robot_hip_model_path
    from hydrobiped.hydraulics.linkage import geometry_array, kinematics
    from hydrobiped.params import load_model
    hm = load_model(robot_hip_model_path())
    g = geometry_array(hm.linkage)
    th = np.linspace(hm.linkage.theta_min, hm.linkage.theta_max, 1001)
    lever = max(abs(kinematics(g, t)[1]) for t in th)
    tau_max = hm.pump_relief.set_pressure * np.pi / 4 * hm.cylinder.bore ** 2 * lever
    assert 350 < tau_max < 500                            # about 413 N m
    r = rb.load_robot()
    for s in rb.SIDES:
        lo, hi = r.mj_model.actuator_ctrlrange[r.actuator_id(f"{s}_hip_pitch_motor")]
        assert -lo >= 1.25 * tau_max and hi >= 1.25 * tau_max


def test_sensors_named_for_what_they_measure():
    r = rb.load_robot()
    m = r.mj_model
    S = mujoco.mjtSensor
    want = {"imu_quat": (S.mjSENS_FRAMEQUAT, 4), "imu_gyro": (S.mjSENS_GYRO, 3),
            "imu_accel": (S.mjSENS_ACCELEROMETER, 3)}
    for s in rb.SIDES:
        for part in ("foot", "toe"):
            want[f"{s}_{part}_touch"] = (S.mjSENS_TOUCH, 1)
    for j in rb.JOINT_NAMES:
        want[f"{j}_pos"] = (S.mjSENS_JOINTPOS, 1)
        want[f"{j}_vel"] = (S.mjSENS_JOINTVEL, 1)
    assert m.nsensor == len(want)
    for name, (typ, dim) in want.items():
        sen = m.sensor(name)
        assert sen.type[0] == typ and sen.dim[0] == dim, name
        if typ in (S.mjSENS_JOINTPOS, S.mjSENS_JOINTVEL):
            assert m.joint(sen.objid[0]).name == name.rsplit("_", 1)[0]
    imu = m.site("imu")
    assert m.site_bodyid[imu.id] == r.body_id(rb.PELVIS_BODY)


def test_every_site_agrees_with_pinocchio():
    r = rb.load_robot()
    m = r.mj_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    qpos = _random_qpos(rng, r)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    pin.framesForwardKinematics(r.pin_model, r.pin_data, rb.qpos_mj_to_pin(qpos))
    for s in range(m.nsite):
        oMf = r.pin_data.oMf[r.pin_frame(m.site(s).name)]
        assert np.abs(d.site_xpos[s] - oMf.translation).max() < 1e-9
        assert np.abs(d.site_xmat[s].reshape(3, 3) - oMf.rotation).max() < 1e-9
