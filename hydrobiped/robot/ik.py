"""Whole-body inverse kinematics with Pinocchio (damped least squares).

Tasks (18 equations) solved exactly for the 18 free variables (free-flyer and
the 12 leg joints hip yaw/roll/pitch, knee, ankle pitch/roll):

* each sole site: 6D pose (position + orientation);
* pelvis (root) orientation (3) and height (1);
* whole-body CoM x, y (2).

The toe joints and the 2 waist joints are prescribed by the gait (toe keeps
the toe segment flat during toe-off, waist cancels the pelvis rotation).
Each sample is warm-started from the previous solution; Newton steps
``dq = J^T (J J^T + lambda I)^-1 e`` until the error is below ``tol``.
Residuals reported: position (feet, pelvis height, CoM) in m and
orientation (feet, pelvis) in rad, max over the trajectory.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hydrobiped.robot import model as rb
from hydrobiped.robot.gait import GaitPlan

ACTIVE_LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


@dataclass
class PoseTargets:
    foot_pos: dict          # side -> (3,)
    foot_rot: dict          # side -> (3, 3)
    pelvis_rot: np.ndarray  # (3, 3)
    pelvis_z: float
    com_xy: np.ndarray      # (2,)
    fixed: dict             # joint name -> angle (toe, waist)


@dataclass
class IKResult:
    t: np.ndarray
    q: np.ndarray            # (n, nq) Pinocchio configurations
    qpos: np.ndarray         # (n, nq) MuJoCo configurations
    com: np.ndarray          # (n, 3) CoM of the solution
    pos_residual: np.ndarray  # (n,) m
    rot_residual: np.ndarray  # (n,) rad
    iterations: np.ndarray    # (n,)

    @property
    def max_pos_residual(self) -> float:
        return float(self.pos_residual.max())

    @property
    def max_rot_residual(self) -> float:
        return float(self.rot_residual.max())


class WholeBodyIK:
    def __init__(self, robot: rb.Robot, damping: float = 1e-10,
                 tol: float = 1e-6, max_iter: int = 30):
        self.robot = robot
        self.model = robot.pin_model
        self.data = self.model.createData()
        self.damping = damping
        self.tol = tol
        self.max_iter = max_iter
        self.sole = {s: robot.pin_frame(rb.SOLE_SITES[s]) for s in rb.SIDES}
        self.root = self.model.getJointId(rb.ROOT)
        self.fixed_idx = {n: robot.pin_q_index(n)
                          for n in ("left_toe", "right_toe", "waist_yaw", "waist_roll")}
        self.eye = np.eye(18)
        self.knees = [robot.pin_q_index(f"{s}_knee") for s in rb.SIDES]
        self.cols = np.array(list(range(6)) + [
            robot.pin_v_index(rb.leg_joint(s, j)) for s in rb.SIDES for j in ACTIVE_LEG])
        # work arrays of the solver loop
        self._v = np.zeros(self.model.nv)
        # rows of [J_left; J_right; J_pelvis; J_com] (6 + 6 + 6 + 3) in the
        # order of the task vector
        self._rows = np.r_[0:12, 15:18, 14, 18:20]

    def solve(self, q0: np.ndarray, tg: PoseTargets):
        """Returns (q, pos_residual, rot_residual, iterations, com)."""
        q = q0.copy()
        for name, val in tg.fixed.items():
            q[self.fixed_idx[name]] = val
        return self._solve(q, tg.foot_pos["left"], tg.foot_rot["left"],
                           tg.foot_pos["right"], tg.foot_rot["right"],
                           tg.pelvis_rot, float(tg.pelvis_z), tg.com_xy)

    def _solve(self, q, pl, Rl, pr, Rr, Rp, pz, cxy):
        """The Newton / LM loop of :meth:`solve` (the readable reference
        loop it reproduces bit for bit is in tests/test_gait_ik.py).  ``q``
        has the fixed joints set; targets: left / right sole position and
        rotation, pelvis rotation and height, CoM xy."""
        m, d = self.model, self.data
        fl, fr, root = self.sole["left"], self.sole["right"], self.root
        cols, (k0, k1), rows = self.cols, self.knees, self._rows
        oMf, oMi = d.oMf, d.oMi
        v = self._v
        tol, max_iter, damping = self.tol, self.max_iter, self.damping
        log3, lwa = pin.log3, pin.LOCAL_WORLD_ALIGNED
        cJJ, ufp = pin.computeJointJacobians, pin.updateFramePlacement
        gfj, gjj, jcom = pin.getFrameJacobian, pin.getJointJacobian, pin.jacobianCenterOfMass
        integrate, cat, solve = pin.integrate, np.concatenate, np.linalg.solve
        comf, POSITION = pin.centerOfMass, pin.KinematicLevel.POSITION
        # position targets in the order of the task-error rows (tests/test_gait_ik.py)
        tpos = cat((pl, pr, (pz,), cxy))
        it = 0
        while True:
            cJJ(m, d, q)
            ufp(m, d, fl)
            ufp(m, d, fr)
            com = comf(m, d, POSITION, False).copy()   # from cJJ's placements
            Ml, Mr, Mp = oMf[fl], oMf[fr], oMi[root]
            epos = tpos - cat((Ml.translation, Mr.translation, Mp.translation[2:], com[:2]))
            wl = log3(Rl @ Ml.rotation.T)
            wr = log3(Rr @ Mr.rotation.T)
            wp = log3(Rp @ Mp.rotation.T)
            pos = float(np.abs(epos).max())
            w = cat((wl, wr, wp)).reshape(3, 3)
            rot = float(np.sqrt((w ** 2).sum(axis=1).max()))
            if max(pos, rot) < tol or it >= max_iter:
                return q, pos, rot, it, com
            # task-error rows: left (pos, rot), right, pelvis
            # rot, pelvis z, CoM xy
            e = cat((epos[0:3], wl, epos[3:6], wr, wp, epos[6:9]))
            # J[:, cols] of the task errors (same memory layout, so that the matrix
            # products below round exactly as there)
            Jc = cat((gfj(m, d, fl, lwa), gfj(m, d, fr, lwa), gjj(m, d, root, lwa),
                      jcom(m, d, False)))[rows][:, cols]
            lam = damping + 1e-2 * float(e @ e)   # Levenberg-Marquardt style
            A = Jc @ Jc.T
            A.flat[::19] += lam                   # + lam * I
            dq = Jc.T @ solve(A, e)
            nrm = np.abs(dq).max()
            if nrm > 0.2:
                dq *= 0.2 / nrm
            v[cols] = dq
            q = integrate(m, q, v)
            # stay on the knee-forward branch (the straight knee is singular)
            if q[k0] < 1e-3:
                q[k0] = 1e-3
            if q[k1] < 1e-3:
                q[k1] = 1e-3
            it += 1

    def solve_plan(self, plan: GaitPlan, q0: np.ndarray | None = None,
                   q_init: np.ndarray | None = None) -> IKResult:
        """Solve every sample of ``plan``; warm start from the previous
        sample, or from ``q_init[k]`` (e.g. a previous pass) if given."""
        n = len(plan.t)
        nq = self.model.nq
        Q = np.zeros((n, nq))
        com = np.zeros((n, 3))
        pres = np.zeros(n)
        rres = np.zeros(n)
        its = np.zeros(n, dtype=int)
        q = standing_guess(self.robot, plan.pelvis_z[0]) if q0 is None else q0.copy()
        # the targets of plan_targets(plan, k), as arrays
        fixed_names = [f"{s}_toe" for s in rb.SIDES] + list(plan.waist)
        fidx = [self.fixed_idx[nm] for nm in fixed_names]
        fval = np.stack([plan.toe_angle[s] for s in rb.SIDES]
                        + [plan.waist[nm] for nm in plan.waist], axis=1)
        pl, pr = plan.foot_pos["left"], plan.foot_pos["right"]
        Rl, Rr = plan.foot_rot["left"], plan.foot_rot["right"]
        Rp, pz, cxy = plan.pelvis_rot, plan.pelvis_z.astype(float), plan.com
        model, integrate, difference = self.model, pin.integrate, pin.difference
        for k in range(n):
            if q_init is not None:
                q = q_init[k].copy()
            elif k >= 2:   # first-order prediction from the last two solutions
                q = integrate(model, Q[k - 1], difference(model, Q[k - 2], Q[k - 1]))
            else:
                q = q.copy()
            q[fidx] = fval[k]
            q, pres[k], rres[k], its[k], com[k] = self._solve(
                q, pl[k], Rl[k], pr[k], Rr[k], Rp[k], float(pz[k]), cxy[k])
            Q[k] = q
        return IKResult(t=plan.t.copy(), q=Q, qpos=rb.qpos_pin_to_mj(Q), com=com,
                        pos_residual=pres, rot_residual=rres, iterations=its)


def plan_targets(plan: GaitPlan, k: int) -> PoseTargets:
    fixed = {f"{s}_toe": plan.toe_angle[s][k] for s in rb.SIDES}
    fixed.update({n: a[k] for n, a in plan.waist.items()})
    return PoseTargets(
        foot_pos={s: plan.foot_pos[s][k] for s in rb.SIDES},
        foot_rot={s: plan.foot_rot[s][k] for s in rb.SIDES},
        pelvis_rot=plan.pelvis_rot[k], pelvis_z=float(plan.pelvis_z[k]),
        com_xy=plan.com[k], fixed=fixed)


def standing_guess(robot: rb.Robot, pelvis_z: float, knee: float = 0.15) -> np.ndarray:
    """A bent-knee standing configuration to start the IK from."""
    q = pin.neutral(robot.pin_model)
    q[2] = pelvis_z
    for s in rb.SIDES:
        q[robot.pin_q_index(f"{s}_hip_pitch")] = knee / 2
        q[robot.pin_q_index(f"{s}_knee")] = knee
        q[robot.pin_q_index(f"{s}_ankle_pitch")] = knee / 2
    return q


def standing_com(robot: rb.Robot, pelvis_z: float, knee: float):
    """Solve a symmetric standing pose with the given knee flexion; return
    (q, com) (used for the LIPM height and the pelvis-CoM offset)."""
    from hydrobiped.robot.gait import SOLE, leg_reach
    m = robot.pin_model
    d = m.createData()
    q = standing_guess(robot, pelvis_z, knee)
    # feet flat under the hips, pelvis height from the leg reach
    legs = leg_lengths(robot)
    q[2] = -SOLE[2] + leg_reach(legs["thigh"], legs["shank"], knee) + legs["hip_drop"]
    h = knee / 2
    for s in rb.SIDES:
        q[robot.pin_q_index(f"{s}_hip_pitch")] = h
        q[robot.pin_q_index(f"{s}_ankle_pitch")] = knee - h
    com = pin.centerOfMass(m, d, q).copy()
    return q, com


def _drop(m, parent: str, child: str) -> float:
    """Length of the straight vertical chain of bodies from ``parent``'s
    frame down to ``child``'s (their offsets along -z in the zero pose)."""
    b, z = m.body(child).id, 0.0
    while b != m.body(parent).id:
        pos = m.body_pos[b]
        if pos[0] != 0.0 or pos[1] != 0.0 or np.any(m.body_quat[b] != (1.0, 0.0, 0.0, 0.0)):
            raise ValueError(f"MJCF: the leg from {parent} to {child} is not a straight "
                             f"vertical chain (body {m.body(b).name})")
        z += pos[2]
        b = m.body_parentid[b]
    return -z


def leg_lengths(robot: rb.Robot, side: str = "left") -> dict:
    """Leg segment lengths read from the MJCF (m): ``thigh`` (hip pitch to
    knee), ``shank`` (knee to ankle pitch) and ``hip_drop`` (pelvis origin
    down to the hip centre)."""
    m = robot.mj_model

    def body_of(joint):
        return m.body(m.jnt_bodyid[m.joint(f"{side}_{joint}").id]).name
    return {"thigh": _drop(m, body_of("hip_pitch"), body_of("knee")),
            "shank": _drop(m, body_of("knee"), body_of("ankle_pitch")),
            "hip_drop": -float(m.body_pos[m.body(body_of("hip_yaw")).id][2])}


COARSE_B_ITER = 8   # iteration cap of the second coarse pass (see solve_gait)


def solve_gait(robot: rb.Robot, params, coarse_dt: float = 0.02, zmp_passes: int | None = None,
               ground=None):
    """Gait plan + IK for ``params`` (a GaitParams) on ``ground`` (a
    terrain.Terrain or None: flat): :func:`solve_gait_uncached` through the
    plan cache (:mod:`hydrobiped.robot.plancache`).  The result is a pure function
    of the robot's Pinocchio model, its hip offsets and leg lengths, the
    arguments and the package sources, which make the cache key; a later run
    with the same key loads it (bit for bit the same arrays) instead of
    solving the IK again.  A ``ground`` that is not a dataclass (no faithful
    repr for the key) is solved without the cache.
    Returns (plan, IKResult, info dict)."""
    import dataclasses

    from hydrobiped.robot import plancache
    if ground is not None and not dataclasses.is_dataclass(ground):
        return solve_gait_uncached(robot, params, coarse_dt, zmp_passes, ground)
    parts = (type(params).__qualname__, repr(params), repr(float(coarse_dt)),
             repr(zmp_passes), type(ground).__qualname__, repr(ground), robot_key(robot))
    return plancache.cached("gait", parts, lambda: solve_gait_uncached(
        robot, params, coarse_dt, zmp_passes, ground))


def robot_key(robot: rb.Robot) -> bytes:
    """What of ``robot`` the gait solution depends on, as bytes: its
    Pinocchio model (serialised: joints, placements, inertias, limits,
    frames), the hip offsets and the leg lengths (from the MuJoCo model)."""
    import pickle
    hips = hip_offsets(robot)
    legs = leg_lengths(robot)
    return pickle.dumps(robot.pin_model) + b"".join(
        np.asarray(hips[s], np.float64).tobytes() for s in rb.SIDES) + repr(
        sorted(legs.items())).encode()


def solve_gait_uncached(robot: rb.Robot, params, coarse_dt: float = 0.02,
                        zmp_passes: int | None = None, ground=None):
    """Gait plan + IK for ``params`` (a GaitParams), solved now.

    The pelvis height plan needs the pelvis horizontal trajectory, which the
    IK produces from the CoM target, so this is a fixed-point iteration: two
    coarse passes (``coarse_dt``; the first with a conservative knee_min of
    12 deg) give the pelvis xy, then two passes at ``params.dt``, each using
    the pelvis xy of the previous one (the pelvis xy change shrinks about 8x
    per pass; the last change is reported as ``info["pelvis_xy_change"]``).
    Returns (plan, IKResult, info dict)."""
    from dataclasses import replace as _replace
    from hydrobiped.robot import gait as gt
    if zmp_passes is None:
        zmp_passes = getattr(params, "zmp_passes", 0)
    q_st, com_st = standing_com(robot, 0.88, params.knee_min)
    zc = float(com_st[2])
    off = q_st[:2] - com_st[:2]
    solver = WholeBodyIK(robot)
    hips = hip_offsets(robot)
    legs = leg_lengths(robot)
    lk = {"thigh": legs["thigh"], "shank": legs["shank"]}
    pA = _replace(params, dt=coarse_dt, knee_min=max(params.knee_min, np.deg2rad(12)))
    planA = gt.plan_gait(pA, zc, hip_offset=hips, com_offset_xy=-off, ground=ground, **lk)
    resA = solver.solve_plan(planA)
    pB = _replace(params, dt=coarse_dt)
    planB = gt.plan_gait(pB, zc, hip_offset=hips, pelvis_from_com=resA.q[:, :2], ground=ground, **lk)
    # pass B only gives the pelvis xy for the fine passes; part of its
    # targets are out of reach (the knee limit binds), so it is capped
    solver.max_iter, full_iter = COARSE_B_ITER, solver.max_iter
    resB = solver.solve_plan(planB, resA.q[0])
    solver.max_iter = full_iter
    plan = gt.plan_gait(params, zc, hip_offset=hips, ground=ground, **lk)
    pxy = np.stack([np.interp(plan.t, planB.t, resB.q[:, i]) for i in range(2)], axis=1)
    plan = gt.with_pelvis_xy(plan, pxy, hips, legs["thigh"], legs["shank"])
    res = solver.solve_plan(plan, resB.q[0])
    plan = gt.with_pelvis_xy(plan, res.q[:, :2], hips, legs["thigh"], legs["shank"])
    res2 = solver.solve_plan(plan, q_init=res.q)
    change = float(np.abs(res2.q[:, :2] - res.q[:, :2]).max())
    info = {"com_height": zc, "pelvis_xy_change": change}
    # second stage of the preview control (Kajita et al. 2003): the
    # multibody ZMP of the solved motion differs from the cart-table ZMP
    # (swing-leg momentum, vertical CoM motion); the preview controller turns
    # the ZMP error into a CoM correction and the IK is solved again.
    for _ in range(zmp_passes):
        zmp_mb = multibody_zmp(robot, res2.q, params.dt)
        err = zmp_mb - plan.zmp_ref
        # the plan has isolated kinks (heel rise / landing); smooth over 70 ms
        box = np.ones(7) / 7
        err = np.stack([np.convolve(np.pad(err[:, i], 3, mode="edge"), box, "valid")
                        for i in range(2)], axis=1)
        dcom, _, _ = gt.preview_com(-err, params.dt, zc, params.preview_time,
                                    params.preview_q, params.preview_r,
                                    x0=np.zeros((2, 3)))
        plan = _replace(plan, com=plan.com + dcom,
                        com_vel=plan.com_vel + np.gradient(dcom, params.dt, axis=0))
        plan = gt.with_pelvis_xy(plan, res2.q[:, :2] + dcom, hips, legs["thigh"], legs["shank"])
        res_prev = res2
        res2 = solver.solve_plan(plan, q_init=res2.q)
        info["zmp_error_before"] = float(np.abs(err).max())
        info["pelvis_xy_change"] = float(np.abs(res2.q[:, :2] - res_prev.q[:, :2]).max())
    if zmp_passes:
        info["zmp_error_after"] = float(np.abs(
            multibody_zmp(robot, res2.q, params.dt) - plan.zmp_ref).max())
    return plan, res2, info


def plan_velocities(robot: rb.Robot, Q: np.ndarray, dt: float):
    """(V, A): Pinocchio velocities and accelerations of the configurations
    ``Q`` sampled every ``dt``, by central differences (zero at the ends)."""
    m = robot.pin_model
    n = len(Q)
    V = np.zeros((n, m.nv))
    for k in range(1, n - 1):
        V[k] = pin.difference(m, Q[k - 1], Q[k + 1]) / (2 * dt)
    Acc = np.zeros((n, m.nv))
    Acc[1:-1] = (V[2:] - V[:-2]) / (2 * dt)
    return V, Acc


def planned_joint_torques(robot: rb.Robot, Q: np.ndarray, dt: float, contact: dict,
                          joints) -> np.ndarray:
    """Joint torques (n, len(joints)), N m, that the planned motion ``Q``
    needs: inverse dynamics (RNEA) of the whole body, with the floating
    base's wrench carried by the soles on the ground (``contact[side]``, bool
    per sample), split between two soles by least norm."""
    m = robot.pin_model
    d = m.createData()
    V, Acc = plan_velocities(robot, Q, dt)
    cols = [robot.pin_v_index(j) for j in joints]
    sole = {s: robot.pin_frame(rb.SOLE_SITES[s]) for s in rb.SIDES}
    out = np.zeros((len(Q), len(cols)))
    for k in range(len(Q)):
        tau = pin.rnea(m, d, Q[k], V[k], Acc[k])
        on = [s for s in rb.SIDES if contact[s][k]]
        if on:
            pin.computeJointJacobians(m, d, Q[k])
            pin.updateFramePlacements(m, d)
            J = np.vstack([pin.getFrameJacobian(m, d, sole[s], pin.LOCAL_WORLD_ALIGNED)
                           for s in on])
            f = np.linalg.lstsq(J[:, :6].T, tau[:6], rcond=None)[0]
            tau = tau - J.T @ f
        out[k] = tau[cols]
    return out


def multibody_zmp(robot: rb.Robot, Q: np.ndarray, dt: float) -> np.ndarray:
    """ZMP (n, 2) on the floor z = 0 of the whole-body motion ``Q``
    (Pinocchio configurations sampled every ``dt``), from the free-flyer
    wrench of the inverse dynamics (velocities / accelerations by central
    differences)."""
    m = robot.pin_model
    d = m.createData()
    n = len(Q)
    V, Acc = plan_velocities(robot, Q, dt)
    z = np.zeros((n, 2))
    for k in range(n):
        tau = pin.rnea(m, d, Q[k], V[k], Acc[k])
        R = pin.Quaternion(Q[k][3:7]).toRotationMatrix()
        f = R @ tau[:3]
        mo = R @ tau[3:6] + np.cross(Q[k][:3], f)
        z[k] = (-mo[1] / f[2], mo[0] / f[2])
    return z


def hip_offsets(robot: rb.Robot) -> dict:
    """Hip centre (hip yaw joint) positions in the pelvis frame."""
    m = robot.mj_model
    return {s: m.body_pos[robot.body_id(f"{s}_hip_yaw_link")].copy() for s in rb.SIDES}
