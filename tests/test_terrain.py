"""Slope and step (issue 15, item 3): scene geometry, plan on the ground."""
import math

import mujoco
import numpy as np
import pytest

from hydrobiped.robot import gait as gt
from hydrobiped.robot import ik as ikm
from hydrobiped.cli import main
from hydrobiped.robot.terrain import Terrain

CASES = [(3.0, 0.0), (-3.0, 0.0), (0.0, 0.02), (0.0, -0.02), (2.0, 0.03)]


def test_profile_closed_form():
    t = Terrain(slope_deg=3.0, step_height_m=0.02, ramp_x_m=0.2, step_x_m=1.0)
    assert t.height(0.1) == 0.0 and t.height(0.2) == 0.0
    assert t.height(0.7) == pytest.approx(0.5 * math.tan(math.radians(3.0)))
    assert t.height(1.0) == pytest.approx(0.8 * math.tan(math.radians(3.0)) + 0.02)
    assert t.slope(0.1) == 0.0 and t.slope(2.0) == pytest.approx(math.radians(3.0))
    w = Terrain.for_walk(0.0, 0.02, 0.25)
    assert w.ramp_x_m == pytest.approx(0.185) and w.step_x_m == pytest.approx(0.935)


@pytest.mark.parametrize("slope,step", CASES)
def test_scene_matches_the_profile(slope, step):
    """MuJoCo's ground (rays cast down onto the compiled boxes) is the
    analytic profile, and the floor plane is out of the way."""
    ter = Terrain.for_walk(slope, step, 0.25)
    m = ter.mj_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    gid = np.zeros(1, np.int32)
    for x in np.r_[np.linspace(-2.0, 6.0, 33), ter.step_x_m + 1e-3, ter.step_x_m - 1e-3]:
        for y in (-0.5, 0.7):          # beside the robot (it stands at y = 0)
            dist = mujoco.mj_ray(m, d, np.array([x, y, 3.0]), np.array([0.0, 0.0, -1.0]),
                                 None, 1, -1, gid)
            assert dist > 0 and m.geom(int(gid[0])).name.startswith("ground_"), (x, y)
            assert 3.0 - dist == pytest.approx(float(ter.height(x)), abs=1e-9)


@pytest.mark.parametrize("slope,step", [(3.0, 0.0), (0.0, 0.02)])
def test_planned_feet_stand_on_the_ground(slope, step):
    """The IK solution of the plan on this ground puts every contact sphere
    of a flat stance foot on the ground (MuJoCo geometry against the
    profile), the swing foot's heel and ball spheres above it."""
    ter = Terrain.for_walk(slope, step, 0.25)
    robot = ter.robot()
    m = robot.mj_model
    d = mujoco.MjData(m)
    plan, ikres, _ = ikm.solve_gait(robot, gt.GaitParams(steps=6), ground=ter)
    assert ikres.max_pos_residual < 1e-3
    spheres = [g for g in range(m.ngeom)
               if m.geom(g).name.split("_", 1)[-1] in ("heel_l", "heel_r", "ball_l", "ball_r",
                                                       "toe_l", "toe_r")]
    assert len(spheres) == 12
    worst_stance, least_swing = 0.0, np.inf
    for k in range(0, len(plan.t), 2):
        d.qpos[:] = ikres.qpos[k]
        mujoco.mj_kinematics(m, d)
        for g in spheres:
            side = m.geom(g).name.split("_")[0]
            p = d.geom_xpos[g]
            gap = p[2] - m.geom_size[g, 0] - float(ter.height(p[0]))
            if plan.stance[side][k] and abs(plan.foot_pitch[side][k]) < 1e-9:
                worst_stance = max(worst_stance, abs(gap))
            # swing: the foot's own spheres (the passive toe's planned angle
            # is not commanded; even on flat ground the plan's toe dips 14 mm)
            if not plan.contact[side][k] and "toe" not in m.geom(g).name:
                least_swing = min(least_swing, gap)
    assert worst_stance < 2e-4
    assert least_swing > -1e-3


@pytest.mark.parametrize("argv,msg", [
    (["--slope", "20"], "--slope must be within -10..10"),
    (["--slope", "nan"], "--slope must be within"),
    (["--step-height", "0.5"], "--step-height must be within -0.1..0.1"),
])
def test_walk_terrain_bad_values(tmp_path, capsys, argv, msg):
    out = tmp_path / "w.rrd"
    assert main(["walk", "--quiet", "--record", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def _walk(hips, slope, step, steps=8):
    from hydrobiped.robot import walk as wk
    if hips == "servo":
        h = wk.ServoHipActuator()
    else:
        from hydrobiped.robot.hydraulic_hip import HydraulicHips, load_robot_controller_params
        h = HydraulicHips(hips, controller_params=load_robot_controller_params(None),
                          n_steps=steps * 960 + 4000)
    return wk.run_walk(steps=steps, hip_actuator=h, terrain=Terrain.for_walk(slope, step, 0.25))


@pytest.mark.slow
def test_servo_walk_climbs_3_deg():
    """Measured (scripts/robustness_terrain.py --hips servo): no fall, 8 / 8
    steps within 5 cm, stance knee 21.3 deg (the rear leg's reach lowers
    the pelvis on the slope)."""
    r = _walk("servo", 3.0, 0.0)
    assert not r.fell, f"fell at {r.fall_time_s} s: {r.fall_cause}"
    assert r.steps_completed == 8


@pytest.mark.slow
@pytest.mark.xfail(reason="issue 15 item 3 missed: the proposed walk falls (trunk tilt) at "
                          "5.49 s (+3 deg), 5.33 s (-3 deg), 5.42 s (+2 cm), 5.36 s (-2 cm); "
                          "scripts/robustness_terrain.py", strict=True)
@pytest.mark.parametrize("slope,step", [(3.0, 0.0), (-3.0, 0.0), (0.0, 0.02), (0.0, -0.02)],
                         ids=["up-3deg", "down-3deg", "step-up-2cm", "step-down-2cm"])
def test_proposed_walk_survives_slope_and_step(slope, step):
    r = _walk("proposed", slope, step)
    assert not r.fell, f"fell at {r.fall_time_s} s: {r.fall_cause}"
