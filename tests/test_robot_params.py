"""models/robot.toml: typed, range-checked robot parameters (hydrobiped/robot/parameters.py)."""
import dataclasses
import math

import numpy as np
import pytest

from hydrobiped.robot import ik
from hydrobiped.robot import walk
from hydrobiped.robot import model as rb
from hydrobiped.robot.gait import GaitParams
from hydrobiped.params import ModelFileError
from hydrobiped.robot.parameters import (FallLimits, ServoHip, load_robot_params,
                                     robot_params_path)
from hydrobiped.robot.balance import BalanceGains


def test_shipped_file_equals_the_dataclass_defaults():
    """The walk's defaults come from models/robot.toml; the dataclasses'
    own defaults (GaitParams(), BalanceGains(), ...) are held equal to it."""
    p = load_robot_params()
    assert p.gait == GaitParams() and p.balance == BalanceGains()
    for f in dataclasses.fields(GaitParams):
        assert getattr(p.gait, f.name) == getattr(GaitParams(), f.name), f.name
    assert isinstance(p.gait.steps, int) and isinstance(p.balance.foot_relative, bool)
    assert p.servo_hip == ServoHip(4000.0, 60.0, 300.0)
    assert p.fall == FallLimits(0.55, np.deg2rad(35.0))
    s = walk.ServoHipActuator()
    assert (s.kp, s.kd, s.tau_max) == (4000.0, 60.0, 300.0)
    assert "[gait]" in p.source


def test_base_file_and_overrides(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('base = "robot.toml"\n[gait]\nstep_length_m = 0.2\nheel_strike_angle_deg = 5\n'
                 '[fall]\ntilt_max_deg = 20\n')
    p = load_robot_params(f)
    assert p.gait.step_length == 0.2
    assert p.gait.heel_strike_angle == pytest.approx(math.radians(5.0), rel=1e-15)
    assert p.gait.step_time == 0.96 and p.balance == BalanceGains()
    assert p.fall.tilt_max == pytest.approx(math.radians(20.0), rel=1e-15)


@pytest.mark.parametrize("text,msg", [
    ("[gait]\nstep_length = 0.2\n", "[gait].step_length: unknown key"),
    ("[gait]\nstep_length_m = 0.9\n", "[gait].step_length_m: 0.9 out of range"),
    ("[gait]\nsteps = 2.5\n", "[gait].steps: expected a whole number"),
    ("[balance]\nzmp_leak_s = 0\n", "[balance].zmp_leak_s: 0 out of range"),
    ("[balance]\nfoot_relative = true\n", "[balance].foot_relative: expected a number"),
    ("[servo_hip]\nkp_nm_per_rad = -1\n", "[servo_hip].kp_nm_per_rad: -1 out of range"),
    ("[walk]\nx = 1\n", "[walk]: unknown section"),
    ("base = 3\n", "base: expected a file name"),
    ("[gait\n", "not valid TOML"),
])
def test_errors_name_file_section_and_key(tmp_path, text, msg):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ModelFileError) as e:
        load_robot_params(f)
    assert str(f) in str(e.value) and msg in str(e.value)
    assert "\n" not in str(e.value)


def test_own_base_is_refused(tmp_path):
    f = tmp_path / "loop.toml"
    f.write_text('base = "loop.toml"\n')
    with pytest.raises(ModelFileError, match="its own base"):
        load_robot_params(f)


def test_leg_lengths_are_read_from_the_mjcf():
    """ik.standing_com's leg lengths come from models/wabian.xml (they were
    hard-coded): the MJCF's thigh, shank and hip drop, exactly."""
    r = rb.load_robot()
    L = ik.leg_lengths(r)
    m = r.mj_model
    assert L["thigh"] == -m.body("left_shank").pos[2] == 0.369
    assert L["shank"] == -m.body("left_ankle_link").pos[2] == 0.370
    assert L["hip_drop"] == 0.084
    assert ik.leg_lengths(r, "right") == L


def test_fall_limits_reach_the_walk():
    """A pelvis limit above the standing height: the walk stops at its first
    fall check (t = 0), so the file's [fall] is what the loop uses."""
    p = load_robot_params()
    p = dataclasses.replace(p, fall=FallLimits(pelvis_z_min=0.95, tilt_max=p.fall.tilt_max))
    r = walk.run_walk(steps=1, robot_params=p)
    assert r.fell and r.fall_time_s == 0.0
    assert robot_params_path().name == "robot.toml"
