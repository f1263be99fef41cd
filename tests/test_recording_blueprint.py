"""The default layout of a walk recording, read back from the .rrd file: the
3D eye frames the robot and follows the pelvis; every joint has its angle,
demand and torque; the cylinder force is in each hydraulic joint's tab."""
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from hydrobiped.record import recording as R
from hydrobiped.robot import model as rb
from hydrobiped.cli.walk import walk_joint_series
from hydrobiped.runlog import JointLog, RunLog

HYD = ("left_hip_pitch", "right_hip_pitch")


def _fake_walk(n=200):
    """A WalkResult-like object: standing at home, hips swaying."""
    m = mujoco.MjModel.from_xml_path(str(rb.SCENE_PATH))
    t = np.arange(n) * 1e-3
    qpos = np.tile(m.key(rb.HOME_KEY).qpos, (n, 1))
    qpos[:, 0] = 0.2 * t                           # walks forward
    sway = 0.1 * np.sin(20 * t)
    hip = np.stack([sway, -sway], 1)
    for k, j in enumerate(HYD):
        qpos[:, m.jnt_qposadr[m.joint(j).id]] = hip[:, k]
    return SimpleNamespace(time=t, qpos=qpos, hip_demand=hip + 0.01, hip_actual=hip,
                           hip_torque=50 * hip, zmp=np.zeros((n, 2))), m


def _walk_runlog(res):
    joints = {}
    for k, j in enumerate(HYD):
        jl = JointLog.empty(res.time.size)
        jl.theta, jl.theta_demand = res.hip_actual[:, k], res.hip_demand[:, k]
        jl.force = 1e3 * res.hip_actual[:, k]
        joints[j] = jl
    robot = {"mjcf": str(rb.SCENE_PATH), "qpos": res.qpos, "t3d": res.time,
             "joint_series": walk_joint_series(res, rb.SCENE_PATH)}
    return RunLog(kind="walk", t=res.time, joints=joints, window=(0.0, res.time[-1]),
                  meta={"command_line": "test"}, summary={"fell": False}, robot=robot)


def _read_blueprint(path):
    """{entity: {component: last value}} of the blueprint stored in the file."""
    from rerun.chunk import RrdReader
    reader = RrdReader(str(path))
    (store,) = reader.blueprints()
    out = {}
    for ch in reader.stream(store=store):
        rbatch = ch.to_record_batch()
        row = out.setdefault(ch.entity_path.lstrip("/"), {})
        for name in rbatch.schema.names:
            if ":" in name:
                row[name.split(":", 1)[1]] = rbatch.column(name).to_pylist()[-1]
    return out


def _views(bp):
    return {e: (v["class_identifier"][0], v["display_name"][0], v["space_origin"][0])
            for e, v in bp.items() if "class_identifier" in v}


def _views_under(bp, container):
    """Views inside a container, recursively."""
    found = []
    for child in bp[container]["contents"]:
        found += _views_under(bp, child) if child.startswith("container/") else [child]
    return found


def _container(bp, name):
    (c,) = [e for e, v in bp.items() if e.startswith("container/")
            and (v.get("display_name") or [None])[0] == name]
    return c


def _scalar_entities(path):
    from rerun.chunk import RrdReader
    reader = RrdReader(str(path))
    return {ch.entity_path.lstrip("/") for ch in reader.stream(store=reader.recordings()[0])
            if "Scalars:scalars" in ch.to_record_batch().schema.names}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    res, m = _fake_walk()
    path = tmp_path_factory.mktemp("bp") / "walk.rrd"
    R.record_run(_walk_runlog(res), path)
    return path, res, m


def test_eye_frames_the_robot_and_follows_the_pelvis(recorded):
    path, res, m = recorded
    bp = _read_blueprint(path)
    views3d = [e for e, v in _views(bp).items() if v[0] == "3D"]
    assert len(views3d) == 1
    eye = bp[f"{views3d[0]}/EyeControls3D"]
    assert eye["tracking_entity"] == [f"{R.E_BODIES}/pelvis"]
    pos, look = np.array(eye["position"][0]), np.array(eye["look_target"][0])
    # at the start the eye looks at the robot's hips from 2-4 m, from above
    d = mujoco.MjData(m)
    d.qpos[:] = res.qpos[0]
    mujoco.mj_kinematics(m, d)
    pelvis = d.xpos[m.body("pelvis").id]
    assert np.linalg.norm(look[:2] - pelvis[:2]) < 0.1 and 0.5 < look[2] < 1.0
    dist = np.linalg.norm(pos - look)
    assert 2.0 < dist < 4.0
    # the whole robot (soles to head top, 1.47 m) spans 25-45 deg of the view
    top = d.xpos[m.body("head").id] + [0, 0, 0.19]
    foot = np.array([pelvis[0], pelvis[1], 0.0])
    cosang = (top - pos) @ (foot - pos) / np.linalg.norm(top - pos) / np.linalg.norm(foot - pos)
    assert 25 < np.degrees(np.arccos(cosang)) < 45
    assert pos[2] > look[2]


def test_walk_plays_on_open(recorded):
    bp = _read_blueprint(recorded[0])
    panel = bp["time_panel"]
    assert panel["timeline"] == [R.TIMELINE]
    from rerun.blueprint.components import LoopMode, PlayState
    assert panel["play_state"] == [PlayState.Playing.value]
    assert panel["loop_mode"] == [LoopMode.All.value]


def test_hydraulic_tabs_show_angle_torque_and_cylinder_force(recorded):
    path = recorded[0]
    bp = _read_blueprint(path)
    views = _views(bp)
    data = _scalar_entities(path)
    for j in HYD:
        inside = {views[v][2] for v in _views_under(bp, _container(bp, j))}
        for sig in ("angle", "error", "torque", "cylinder/force", "pressure", "poppet"):
            assert R.joint_entity(j, sig) in inside, (j, sig)
            assert R.joint_entity(j, sig) in data, (j, sig)


def test_other_joints_in_one_compact_tab(recorded):
    path, res, m = recorded
    bp = _read_blueprint(path)
    views = _views(bp)
    data = _scalar_entities(path)
    tab = _container(bp, "other joints")
    origins = [views[v][2] for v in _views_under(bp, tab)]
    others = [n for n in walk_joint_series(res, rb.SCENE_PATH)["names"] if n not in HYD]
    assert len(others) == 14
    assert sorted(origins) == sorted(R.joint_entity(j, s) for j in others
                                     for s in ("angle", "torque"))
    assert all(o in data for o in origins)
    # compact: the tab is grids, one small plot per joint
    kinds = {bp[c]["container_kind"][0] for c in bp[tab]["contents"]}
    assert kinds == {4}                                   # ContainerKind.Grid


def test_joint_series_of_a_walk():
    res, m = _fake_walk(50)
    s = walk_joint_series(res, rb.SCENE_PATH)
    names = s["names"]
    assert names == list(rb.JOINT_NAMES)
    for k in ("theta", "theta_demand", "tau"):
        assert s[k].shape == (50, len(names))
    i = names.index("left_hip_pitch")
    assert np.array_equal(s["theta_demand"][:, i], res.hip_demand[:, 0])
    assert np.array_equal(s["tau"][:, i], res.hip_torque[:, 0])
    knee = names.index("left_knee")
    assert np.array_equal(s["theta"][:, knee], res.qpos[:, m.jnt_qposadr[m.joint("left_knee").id]])
    assert np.isnan(s["theta_demand"][:, knee]).all()     # the walk kept no set-points
    toe = names.index("left_toe")
    assert np.isnan(s["theta_demand"][:, toe]).all()      # passive: no demand
    assert np.allclose(s["tau"][:, toe], 0.0)             # spring at rest
    # with the servo set-points and actuator forces kept, they land on their joints
    res.ctrl = np.arange(50 * m.nu, dtype=float).reshape(50, m.nu)
    res.actuator_force = -res.ctrl
    s = walk_joint_series(res, rb.SCENE_PATH)
    a = m.actuator("left_knee_servo").id
    assert np.array_equal(s["theta_demand"][:, knee], res.ctrl[:, a])
    assert np.array_equal(s["tau"][:, knee], -res.ctrl[:, a])
    assert np.array_equal(s["tau"][:, i], res.hip_torque[:, 0])   # hips: the hip actuator's
