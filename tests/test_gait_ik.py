"""Gait planner and whole-body IK reach their targets."""
import numpy as np
import pinocchio as pin
import pytest

from hydrobiped.robot import gait
from hydrobiped.robot import ik
from hydrobiped.robot import model as rb


@pytest.fixture(scope="module")
def solved():
    r = rb.load_robot()
    p = gait.GaitParams(steps=4)
    plan, res, info = ik.solve_gait(r, p)
    return r, p, plan, res, info


def test_ik_residuals_below_target(solved):
    r, p, plan, res, info = solved
    assert res.max_pos_residual < 1e-3
    assert res.max_rot_residual < 1e-2
    assert res.pos_residual.mean() < 1e-5
    assert info["pelvis_xy_change"] < 5e-3


def test_ik_solution_matches_targets_by_fk(solved):
    """Independent check: FK of the solved q against the plan."""
    r, p, plan, res, info = solved
    m = r.pin_model
    d = m.createData()
    worst_p, worst_r = 0.0, 0.0
    for k in range(0, len(plan.t), 7):
        q = res.q[k]
        pin.framesForwardKinematics(m, d, q)
        for s in rb.SIDES:
            oMf = d.oMf[r.pin_frame(rb.SOLE_SITES[s])]
            worst_p = max(worst_p, np.abs(oMf.translation - plan.foot_pos[s][k]).max())
            worst_r = max(worst_r, np.linalg.norm(pin.log3(oMf.rotation.T @ plan.foot_rot[s][k])))
        com = pin.centerOfMass(m, d, q)
        worst_p = max(worst_p, np.abs(com[:2] - plan.com[k]).max(), abs(q[2] - plan.pelvis_z[k]))
    assert worst_p < 1e-3 and worst_r < 1e-2


def test_stretched_knee_plan(solved):
    r, p, plan, res, info = solved
    for s in rb.SIDES:
        knee = np.rad2deg(res.q[:, r.pin_q_index(f"{s}_knee")])
        support = plan.contact[s] & (plan.foot_pitch[s] <= 1e-4)
        assert knee[support].max() < 10.0          # stretched knee in stance
        assert knee[support].min() > 1.0           # but never locked straight
        assert knee[~plan.contact[s]].max() > 30.0  # swing leg folds


def test_heel_contact_toe_off_and_waist(solved):
    r, p, plan, res, info = solved
    pitch = np.rad2deg(plan.foot_pitch["left"])
    assert pitch.min() < -0.9 * np.rad2deg(p.heel_strike_angle)   # toe up at heel contact
    assert pitch.max() > 0.9 * np.rad2deg(p.toe_off_angle)        # heel up at toe-off
    assert np.abs(np.rad2deg(plan.pelvis_yaw)).max() > 4.0
    np.testing.assert_allclose(plan.waist["waist_yaw"], -plan.pelvis_yaw)
    # trunk stays upright: pelvis rotation times waist rotation = identity
    k = int(np.argmax(np.abs(plan.pelvis_yaw)))
    Rt = plan.pelvis_rot[k] @ gait.rot_z(-plan.pelvis_yaw[k]) @ gait.rot_x(-plan.pelvis_roll[k])
    np.testing.assert_allclose(Rt, np.eye(3), atol=1e-12)


def test_preview_control_tracks_zmp():
    p = gait.GaitParams(steps=6)
    plan = gait.plan_gait(p, 0.84)
    _, _, zmp = gait.preview_com(plan.zmp_ref, p.dt, 0.84, p.preview_time)
    err = np.abs(zmp - plan.zmp_ref).max()
    assert err < 0.02
    # the CoM ends over the centre of the final feet
    assert abs(plan.com[-1, 1]) < 0.005
    assert abs(plan.com[-1, 0] - (p.steps - 1) * p.step_length) < 0.02


def test_preview_gains_translation_invariant():
    """The truncated preview sum plus its tail equals the CoM position gain,
    so a shifted reference gives a shifted CoM (no lag growing with the
    distance walked)."""
    _, _, _, K, f = gait.preview_gains(0.01, 0.84, 160)
    assert abs(f.sum() - K[0]) < 1e-9 * K[0]


@pytest.mark.slow
def test_ik_residuals_20_steps():
    """Long plans used to fail near the end (CoM lagging 0.9 % of the
    distance, stance leg over-stretched)."""
    r = rb.load_robot()
    p = gait.GaitParams(steps=20)
    plan, res, info = ik.solve_gait(r, p)
    assert res.max_pos_residual < 1e-3
    assert res.max_rot_residual < 1e-2
    # the CoM plan keeps its place relative to the feet over the whole walk
    assert abs(plan.com[-1, 0] - (p.steps - 1) * p.step_length) < 0.005


_POS = np.r_[0:3, 6:9, 15:18]


def _errors(solver, q, tg, with_jac: bool):
    """The IK's task errors (feet pose, pelvis attitude and height, CoM xy)
    and their Jacobian, written plainly with Pinocchio: the reference the
    compiled WholeBodyIK.solve is checked against."""
    m = solver.model
    d = m.createData()
    if with_jac:
        pin.computeJointJacobians(m, d, q)
    else:
        pin.forwardKinematics(m, d, q)
    pin.updateFramePlacements(m, d)
    com = pin.centerOfMass(m, d, q, False)
    e = np.zeros(18)
    J = np.zeros((18, m.nv)) if with_jac else None
    for i, s in enumerate(rb.SIDES):
        oMf = d.oMf[solver.sole[s]]
        e[6 * i:6 * i + 3] = tg.foot_pos[s] - oMf.translation
        e[6 * i + 3:6 * i + 6] = pin.log3(tg.foot_rot[s] @ oMf.rotation.T)
        if with_jac:
            J[6 * i:6 * i + 6] = pin.getFrameJacobian(m, d, solver.sole[s],
                                                      pin.LOCAL_WORLD_ALIGNED)
    oMp = d.oMi[solver.root]
    e[12:15] = pin.log3(tg.pelvis_rot @ oMp.rotation.T)
    e[15] = tg.pelvis_z - oMp.translation[2]
    e[16:18] = tg.com_xy - com[:2]
    if with_jac:
        Jp = pin.getJointJacobian(m, d, solver.root, pin.LOCAL_WORLD_ALIGNED)
        J[12:15] = Jp[3:6]
        J[15] = Jp[2]
        J[16:18] = pin.jacobianCenterOfMass(m, d, q, False)[:2]
    return e, J, com


def _residuals(e):
    pos = float(np.abs(e[_POS]).max())
    rot = float(np.sqrt((e[[3, 4, 5, 9, 10, 11, 12, 13, 14]].reshape(3, 3) ** 2)
                        .sum(axis=1).max()))
    return pos, rot


def _reference_solve(solver, q0, tg):
    """The original (slow, readable) DLS loop built on _errors, without
    joint limits (none binds on these samples)."""
    q = q0.copy()
    for name, val in tg.fixed.items():
        q[solver.fixed_idx[name]] = val
    v = np.zeros(solver.model.nv)
    it = 0
    while True:
        e, J, com = _errors(solver, q, tg, with_jac=True)
        pos, rot = _residuals(e)
        if max(pos, rot) < solver.tol or it >= solver.max_iter:
            return q, pos, rot, it, com
        Jc = J[:, solver.cols]
        lam = solver.damping + 1e-2 * float(e @ e)
        dq = Jc.T @ np.linalg.solve(Jc @ Jc.T + lam * np.eye(18), e)
        nrm = np.abs(dq).max()
        if nrm > 0.2:
            dq *= 0.2 / nrm
        v[:] = 0.0
        v[solver.cols] = dq
        q = pin.integrate(solver.model, q, v)
        q[solver.knees] = np.maximum(q[solver.knees], ik.KNEE_BRANCH_RAD)
        it += 1


def test_compiled_solver_equals_reference_loop(solved):
    """WholeBodyIK.solve (the compiled kernels of robot/kinematics.py)
    reproduces the Pinocchio-based DLS loop: converging samples (no limit
    binds on them) with the same iterations and the same solution to 1e-10
    (the step is solved in the primal form (J'J + lam I) dq = J'e, the
    reference in the dual form, so not bit for bit).  An unreachable pelvis
    height (30 iterations without convergence, the knee at its branch
    rule): without the joint limits the same to 1e-6 rad after 30 steps on
    all but one sample, which drifts to 9e-4 rad (rounding grows over
    non-converging steps: bounded here at 1e-2 rad and 1e-4 m of residual);
    with them, where a limit
    binds the path differs and the solution stays inside the limits.
    On the 0.15 / 0.25 / 0.30 m 20-step plans the whole solve_gait moves
    the joint trajectories by at most 5e-11 rad (docs/robot.md, IK)."""
    r, p, plan, res, info = solved
    solver = ik.WholeBodyIK(r)
    free = ik.WholeBodyIK(r, position_limits=False, speed_limits=False)
    n_capped = n_close = 0
    for k in range(0, len(plan.t), 23):
        tg = ik.plan_targets(plan, k)
        for q0 in (ik.standing_guess(r, plan.pelvis_z[k]), res.q[max(k - 5, 0)]):
            a = _reference_solve(solver, q0, tg)
            b = solver.solve(q0, tg)
            assert a[3] == b[3]                                   # iterations
            assert np.abs(a[0] - b[0]).max() < 1e-10
            assert np.abs(a[4] - b[4]).max() < 1e-10
            assert abs(a[1] - b[1]) < 1e-10 and abs(a[2] - b[2]) < 1e-10
        # an unreachable pelvis height: max_iter without convergence
        tg.pelvis_z += 0.05
        q0 = res.q[k]
        a, b = _reference_solve(solver, q0, tg), free.solve(q0, tg)
        n_capped += a[3] == solver.max_iter
        dq = np.abs(a[0] - b[0]).max()
        n_close += dq < 1e-6
        assert a[3] == b[3] and dq < 1e-2 and abs(a[1] - b[1]) < 1e-4
        c = solver.solve(q0, tg)[0][solver.vqi]
        assert np.all(c >= solver.lo) and np.all(c <= solver.hi)
    assert n_capped > 0 and n_close >= n_capped - 1


def _stance_knee_max(r, plan, res) -> float:
    """The plan's stance knee, deg, over the samples the walk's measure
    counts (gait.stance_knee_samples)."""
    fl = gait.stance_knee_samples(plan.contact, plan.foot_pitch)
    return max(float(np.rad2deg(res.q[fl[s], r.pin_q_index(f"{s}_knee")]).max())
               for s in rb.SIDES)


def test_knee_max_stretches_the_stance_knee_at_long_steps():
    """Issue 15, item 5: at 0.30 m the height plan's knee_max bound lowers
    the stance knee below 10 deg (from 11.4 without it) with the IK still
    on its targets and the pelvis height as smooth as the reach allows
    (second difference at most 1.5x the unbounded plan's)."""
    import dataclasses
    r = rb.load_robot()
    p = gait.GaitParams(steps=8, step_length=0.30)
    assert np.rad2deg(p.knee_max) == pytest.approx(9.0)
    plan, res, _ = ik.solve_gait(r, p)
    plan0, res0, _ = ik.solve_gait(r, dataclasses.replace(p, knee_max=np.pi))
    k, k0 = _stance_knee_max(r, plan, res), _stance_knee_max(r, plan0, res0)
    assert k0 > 11.0 and k < 10.0
    assert res.max_pos_residual < 1e-3 and res.max_rot_residual < 1e-2
    acc = np.abs(np.diff(plan.pelvis_z, 2)).max()
    acc0 = np.abs(np.diff(plan0.pelvis_z, 2)).max()
    assert acc < 1.5 * acc0


def test_knee_max_leaves_the_025_plan_alone():
    """Where the bound does not bind (0.25 m steps) the plan is the one
    without it, bit for bit."""
    import dataclasses
    r = rb.load_robot()
    p = gait.GaitParams(steps=8, step_length=0.25)
    plan, res, _ = ik.solve_gait(r, p)
    plan0, res0, _ = ik.solve_gait(r, dataclasses.replace(p, knee_max=np.pi))
    assert np.array_equal(plan.pelvis_z, plan0.pelvis_z)
    assert np.array_equal(res.q, res0.q)
