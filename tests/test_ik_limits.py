"""The compiled IK kernels (robot/kinematics.py) against Pinocchio and finite
differences, the bounded least-squares step, and the joint limits of the
IK (issue 15, item 6): position limits from the MJCF, speed limits between
frames, and what an active limit costs in task residual."""
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import lsq_linear

from hydrobiped.robot import gait
from hydrobiped.robot import ik
from hydrobiped.robot import kinematics as kin
from hydrobiped.robot import model as rb


@pytest.fixture(scope="module")
def robot():
    return rb.load_robot()


@pytest.fixture(scope="module")
def solver(robot):
    return ik.WholeBodyIK(robot)


def _random_q(m, rng):
    q = pin.randomConfiguration(m, -0.5 * np.ones(m.nq), 0.5 * np.ones(m.nq))
    q[3:7] = rng.normal(size=4)
    q[3:7] /= np.linalg.norm(q[3:7])
    return q


def _achieved(robot, solver, q) -> ik.PoseTargets:
    """The pose ``q`` reaches (Pinocchio's forward kinematics), as targets."""
    m = robot.pin_model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    com = pin.centerOfMass(m, d, q)
    return ik.PoseTargets(
        foot_pos={s: d.oMf[solver.sole[s]].translation.copy() for s in rb.SIDES},
        foot_rot={s: d.oMf[solver.sole[s]].rotation.copy() for s in rb.SIDES},
        pelvis_rot=d.oMi[solver.root].rotation.copy(),
        pelvis_z=float(d.oMi[solver.root].translation[2]), com_xy=com[:2].copy(), fixed={})


def test_jacobian_matches_pinocchio(robot, solver):
    m = robot.pin_model
    d = m.createData()
    rng = np.random.default_rng(0)
    tg = ik.plan_targets(gait.plan_gait(gait.GaitParams(steps=2), 0.8), 150)
    for _ in range(5):
        q = _random_q(m, rng)
        e, J = solver.task_errors(q, tg)
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        Jp = pin.getJointJacobian(m, d, solver.root, pin.LOCAL_WORLD_ALIGNED)
        ref = np.vstack([pin.getFrameJacobian(m, d, solver.sole[s], pin.LOCAL_WORLD_ALIGNED)
                         for s in rb.SIDES] + [Jp[3:6], Jp[2:3],
                                               pin.jacobianCenterOfMass(m, d, q, False)[:2]])
        np.testing.assert_allclose(J, ref[:, solver.cols], rtol=0, atol=1e-12)
        com = pin.centerOfMass(m, d, q)
        np.testing.assert_allclose(e[16:18], tg.com_xy - com[:2], rtol=0, atol=1e-12)
        np.testing.assert_allclose(e[0:3], tg.foot_pos["left"] - d.oMf[solver.sole["left"]].translation,
                                   rtol=0, atol=1e-12)


def test_jacobian_matches_central_differences(robot, solver):
    """de/dv = -J at a configuration that meets its targets, by central
    differences of the kernel's errors along each variable (the root moved
    by the kernel's SE(3) exponential)."""
    m = robot.pin_model
    q = _random_q(m, np.random.default_rng(1))
    tg = _achieved(robot, solver, q)
    e0, J = solver.task_errors(q, tg)
    assert np.abs(e0).max() < 1e-12
    h = 1e-6
    fd = np.zeros((18, 18))
    for i in range(18):
        qs = []
        for sgn in (1.0, -1.0):
            v = np.zeros(18)
            v[i] = sgn * h
            qq = q.copy()
            kin.integrate_root(qq, v)
            qq[solver.vqi] += v[6:]
            qs.append(solver.task_errors(qq, tg)[0])
        fd[:, i] = -(qs[0] - qs[1]) / (2 * h)
    np.testing.assert_allclose(fd, J, rtol=0, atol=2e-8)


def test_root_integration_and_prediction_match_pinocchio(robot, solver):
    m = robot.pin_model
    rng = np.random.default_rng(2)
    q0, q1 = _random_q(m, rng), _random_q(m, rng)
    v = np.zeros(m.nv)
    v[:6] = rng.normal(size=6) * 0.3
    qa = q0.copy()
    kin.integrate_root(qa, v[:6])
    qb = pin.integrate(m, q0, v)
    np.testing.assert_allclose(qa[:3], qb[:3], atol=1e-14)
    assert abs(abs(qa[3:7] @ qb[3:7]) - 1.0) < 1e-14          # same rotation
    out = np.empty(m.nq)
    kin.predict(q0, q1, solver.vqi, out)
    ref = pin.integrate(m, q1, pin.difference(m, q0, q1))
    np.testing.assert_allclose(out[:3], ref[:3], atol=1e-12)
    assert abs(abs(out[3:7] @ ref[3:7]) - 1.0) < 1e-12
    np.testing.assert_allclose(out[7:], ref[7:], atol=1e-12)


def test_box_dls_is_the_bounded_least_squares_optimum():
    """Against scipy's bounded-variable least squares on the same problem
    (min |J x - e|^2 + lam |x|^2, lo <= x <= hi), random problems with
    bounds active and not."""
    rng = np.random.default_rng(3)
    n_active = 0
    for _ in range(100):
        J = rng.normal(size=(18, 18))
        e = rng.normal(size=18)
        lam = 1e-3
        lo = -np.abs(rng.normal(size=18)) * rng.uniform(0, 1)
        hi = np.abs(rng.normal(size=18)) * rng.uniform(0, 1)
        lo[:6], hi[:6] = -np.inf, np.inf
        H = J.T @ J + lam * np.eye(18)
        x, nact = kin.box_dls(H, J.T @ e, lo, hi)
        n_active += nact > 0
        ref = lsq_linear(np.vstack([J, np.sqrt(lam) * np.eye(18)]), np.r_[e, np.zeros(18)],
                         bounds=(lo, hi), method="bvls", tol=1e-14).x
        f = lambda z: 0.5 * z @ H @ z - (J.T @ e) @ z          # noqa: E731
        assert np.all(x >= lo) and np.all(x <= hi)
        assert f(x) <= f(ref) + 1e-12 * max(1.0, abs(f(ref)))
    assert n_active > 50


def test_joint_limits_come_from_the_mjcf(robot, solver):
    mj = robot.mj_model
    for i, name in enumerate(solver.joints):
        lo, hi = mj.jnt_range[mj.joint(name).id]
        assert solver.lo[i] == lo and solver.hi[i] == hi, name


def test_target_beyond_a_joint_limit(robot, solver):
    """A foot yawed 1.2 rad against the pelvis asks the hip yaw beyond its
    0.8 rad limit: without limits the IK meets the target with the joint
    outside its range; with them the joint stays at the limit and the
    residual is what the missing 0.4 rad cost, reported by limit_report."""
    base = ik.solve_gait(robot, gait.GaitParams(steps=2))[1].q[50]   # standing
    tg = _achieved(robot, solver, base)
    tg.foot_rot["left"] = gait.rot_z(1.2) @ tg.foot_rot["left"]
    free = ik.WholeBodyIK(robot, position_limits=False, speed_limits=False)
    qf, pf, rf, _, _ = free.solve(base, tg)
    iy = solver.joints.index("left_hip_yaw")
    assert rf < 1e-6 and qf[solver.vqi[iy]] > 0.8 + 0.05     # outside the range
    q, pos, rot, it, _ = solver.solve(base, tg)
    x = q[solver.vqi]
    assert np.all(x >= solver.lo - 1e-12) and np.all(x <= solver.hi + 1e-12)
    assert x[iy] == pytest.approx(0.8, abs=1e-12)             # held at the limit
    assert 0.1 < rot <= 0.4 + 1e-9                            # the cost of the missing yaw
    res = ik.IKResult(t=np.array([0.0]), q=q[None], qpos=rb.qpos_pin_to_mj(q[None]),
                      com=np.zeros((1, 3)), pos_residual=np.array([pos]),
                      rot_residual=np.array([rot]), iterations=np.array([it]))
    rep = ik.limit_report(solver, res)
    assert rep["samples_at_limit"] == 1 and rep["joints"]["left_hip_yaw"]["position"] == 1
    assert rep["rot_residual_max_at_limit_rad"] == pytest.approx(rot)


def test_speed_limit_holds_between_frames(robot):
    """With a 2 rad/s limit (below the plan's 5.7 rad/s knee swing) every
    leg joint moves at most 2 rad/s x 10 ms between frames; the frames where
    the limit binds are reported with their residual, and where it does not
    the solution is the unlimited one."""
    p = gait.GaitParams(steps=2)
    plan, ref, _ = ik.solve_gait(robot, p)
    s = ik.WholeBodyIK(robot)
    s.vmax = np.full(12, 2.0)
    res = s.solve_plan(plan, q_init=ref.q)
    step = np.abs(np.diff(res.q[:, s.vqi], axis=0))
    assert step.max() <= 2.0 * p.dt + 1e-12
    rep = ik.limit_report(s, res)
    assert rep["samples_at_limit"] > 0 and any(v["speed"] for v in rep["joints"].values())
    bound = (res.at_limit == 2).any(axis=1)
    assert res.pos_residual[bound].max() > 1e-3               # the limit costs tracking
    assert rep["pos_residual_max_at_limit_m"] == res.pos_residual[bound].max()
    # before the first binding frame the trajectories are the unlimited pass's
    k0 = int(np.argmax(bound))
    assert k0 > 0 and np.array_equal(res.q[:k0], ref.q[:k0])


def test_shipped_gait_is_inside_the_limits(robot):
    """On the shipped gait no limit binds in the walk's pass, so the limits
    change nothing there (docs/robot.md, IK)."""
    plan, res, info = ik.solve_gait(robot, gait.GaitParams(steps=4))
    assert info["ik_limits"]["fine_2"]["samples_at_limit"] == 0
    assert res.max_pos_residual < 1e-3 and res.max_rot_residual < 1e-2
    s = ik.WholeBodyIK(robot)
    x = res.q[:, s.vqi]
    assert np.all(x >= s.lo) and np.all(x <= s.hi)
    assert np.all(np.abs(np.diff(x, axis=0)) <= s.vmax * plan.params.dt)


def _slsqp_accel_limited(h, a_step):
    """The same problem as ik.accel_limited, solved directly in the samples
    by SLSQP (an independent formulation): min |x - h|^2 with the first two
    and last two samples held and |x[k+1] - 2 x[k] + x[k-1]| <= a_step."""
    from scipy.optimize import minimize
    n = len(h)
    D = np.zeros((n - 2, n))
    for k in range(n - 2):
        D[k, k:k + 3] = (1.0, -2.0, 1.0)
    cons = [{"type": "ineq", "fun": lambda x: a_step - D @ x, "jac": lambda x: -D},
            {"type": "ineq", "fun": lambda x: a_step + D @ x, "jac": lambda x: D},
            {"type": "eq", "fun": lambda x: x[[0, 1, -2, -1]] - h[[0, 1, -2, -1]],
             "jac": lambda x: np.eye(n)[[0, 1, -2, -1]]}]
    r = minimize(lambda x: np.sum((x - h) ** 2), h.copy(), jac=lambda x: 2 * (x - h),
                 constraints=cons, method="SLSQP", options={"ftol": 1e-14, "maxiter": 500})
    assert r.success
    return r.x


def test_accel_limited_is_the_bounded_least_squares_optimum():
    """ik.accel_limited (bounded least squares in the second differences,
    BVLS) against SLSQP in the samples: the same optimum; the bound holds;
    a trajectory within the bound comes back unchanged, bit for bit."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 41)
    h = 0.1 * np.sin(2 * np.pi * t) + np.where(np.abs(t - 0.5) < 0.03, 0.05, 0.0)
    h += 1e-3 * rng.normal(size=t.size)
    a_step = 0.004
    x = ik.accel_limited(h, a_step, margin=40)
    assert np.abs(np.diff(x, 2)).max() <= a_step * (1 + 1e-6)
    ref = _slsqp_accel_limited(h, a_step)
    assert np.abs(np.diff(ref, 2)).max() <= a_step * (1 + 1e-6)
    assert np.sum((x - h) ** 2) == pytest.approx(np.sum((ref - h) ** 2), rel=1e-4)
    assert np.abs(x - ref).max() < 1e-4 * np.abs(h - ref).max() + 1e-9
    smooth = 0.1 * np.sin(2 * np.pi * t)
    assert np.array_equal(ik.accel_limited(smooth, a_step, margin=5), smooth)


def test_hip_accel_bound_in_the_walks_pass(robot):
    """GaitParams.hip_accel_max (ik.accel_limited_pass): on the plan's grid
    both hip pitches keep their second differences within the bound, which
    binds on this plan (without it the hips reach several times the
    bound); the feet stay on their targets (< 1 mm, 0.01 rad) while the
    pelvis attitude and height, the soft tasks, give; the samples the pass
    did not pin are the unbounded pass's, bit for bit."""
    a_max = 60.0
    plan0, res0, _ = ik.solve_gait(robot, gait.GaitParams(steps=3, hip_accel_max=0.0))
    plan, res, info = ik.solve_gait(robot, gait.GaitParams(steps=3, hip_accel_max=a_max))
    s = ik.WholeBodyIK(robot)
    dt = plan.params.dt
    cols = [s.vqi[c] for c in ik.HIP_PITCH_COLS]
    acc0 = np.abs(np.diff(res0.q[:, cols], 2, axis=0)).max() / dt ** 2
    acc = np.abs(np.diff(res.q[:, cols], 2, axis=0)).max() / dt ** 2
    assert acc0 > 3 * a_max                      # the bound binds on this plan
    assert acc <= a_max * (1 + 1e-6)
    n = info["hip_accel"]["samples_pinned"]
    assert 0 < n < len(plan.t) // 2
    E = np.array([s.task_errors(res.q[k], ik.plan_targets(plan, k))[0]
                  for k in range(len(plan.t))])
    assert np.abs(E[:, [0, 1, 2, 6, 7, 8]]).max() < 1e-3
    assert max(np.linalg.norm(E[:, 3:6], axis=1).max(),
               np.linalg.norm(E[:, 9:12], axis=1).max()) < 1e-2
    assert np.abs(E[:, 15]).max() > 1e-5         # the pelvis height gave
    same = np.all(res.q == res0.q, axis=1)
    assert same.sum() >= len(plan.t) - n
