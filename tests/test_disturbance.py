"""Pushes on the pelvis (issue 15): parsing, exact impulse on a free body."""
import mujoco
import numpy as np
import pytest

from hydrobiped.robot.disturbance import Push, PushSchedule, parse_push

FREE_BODY = """
<mujoco><option timestep="0.001" gravity="0 0 0"/>
<worldbody><body name="b" pos="0 0 1"><freejoint/>
<geom type="sphere" size="0.1" mass="2.0"/></body></worldbody></mujoco>"""


def test_parse_push():
    assert parse_push("3:40:0:0.1") == Push(3.0, 40.0, 0.0, 0.1)
    assert parse_push("2.5:-10:30:0.05") == Push(2.5, -10.0, 30.0, 0.05)


@pytest.mark.parametrize("text,msg", [
    ("3:40:0", "expected T:FX:FY:DUR"),
    ("3:40:0:0.1:1", "expected T:FX:FY:DUR"),
    ("a:40:0:0.1", "T = 'a' is not a number"),
    ("3:40:nan:0.1", "FY must be finite"),
    ("-1:40:0:0.1", "T must be >= 0"),
    ("3:40:0:0", "DUR must be within"),
    ("3:40:0:20", "DUR must be within"),
    ("3:5000:0:0.1", "|F| must be <="),
])
def test_parse_push_rejects(text, msg):
    with pytest.raises(ValueError, match=None) as e:
        parse_push(text)
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_impulse_on_a_free_body_is_exact():
    """Two overlapping pushes on a 2 kg free body without gravity: the final
    momentum equals the schedule's impulse (closed form: F * steps * dt)."""
    m = mujoco.MjModel.from_xml_string(FREE_BODY)
    d = mujoco.MjData(m)
    sched = PushSchedule([Push(0.1, 40.0, 0.0, 0.1), Push(0.15, 0.0, -30.0, 0.1)], m.opt.timestep)
    b = m.body("b").id
    v_before = None
    for k in range(400):
        sched.apply(d, b, k)
        mujoco.mj_step(m, d)
        if k == 99:
            v_before = d.qvel[:3].copy()
    assert np.all(v_before == 0.0)                      # nothing before T
    assert np.allclose(sched.impulse(), [4.0, -3.0], atol=1e-12)
    assert np.allclose(2.0 * d.qvel[:2], sched.impulse(), rtol=1e-9, atol=1e-12)
    assert np.all(d.xfrc_applied[b] == 0.0)              # nothing left behind
    # position: closed form of a constant force (x): F/m t^2/2 then coasting
    t_push, v = 0.1, 4.0 / 2.0
    x_exp = 0.5 * (40.0 / 2.0) * t_push ** 2 + v * (0.4 - 0.2)
    assert d.qpos[0] == pytest.approx(x_exp, abs=2e-3)   # semi-implicit Euler: O(dt)


def test_force_and_arrow_series():
    sched = PushSchedule([Push(0.002, 10.0, 5.0, 0.003)], 0.001)
    f = sched.force_series(8)
    assert np.array_equal(f[:, 0], [0, 0, 10, 10, 10, 0, 0, 0])
    t = np.arange(8) * 0.001
    arr = sched.arrow_series(t, np.ones((8, 3)))
    assert np.allclose(arr["t"], [0.002, 0.003, 0.004])
    assert arr["force"].shape == arr["origin"].shape == (3, 3)
    assert np.all(arr["force"][:, :2] == (10.0, 5.0))
    assert PushSchedule([], 0.001).arrow_series(t, np.ones((8, 3))) is None
    assert not PushSchedule([], 0.001)
