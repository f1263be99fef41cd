"""Whole-body inverse kinematics (damped least squares with joint limits).

Tasks (18 equations) for the 18 free variables (free-flyer and the 12 leg
joints hip yaw/roll/pitch, knee, ankle pitch/roll):

* each sole site: 6D pose (position + orientation);
* pelvis (root) orientation (3) and height (1);
* whole-body CoM x, y (2).

The toe joints and the 2 waist joints are prescribed by the gait (toe keeps
the toe segment flat during toe-off, waist cancels the pelvis rotation).
Each sample is warm-started from the previous solutions; Levenberg-Marquardt
steps ``(J'J + lambda I) dq = J'e`` until the error is below ``tol``, in
compiled code (:mod:`hydrobiped.robot.kinematics`, one call per pass over a
plan; its kinematics and Jacobian are checked against Pinocchio's).

Limits (issue 15): every step keeps the 12 leg joints inside the MJCF's
joint ranges (Pinocchio's ``lowerPositionLimit`` / ``upperPositionLimit``,
read from the same ``models/wabian.xml``) by a bounded least-squares step
(``kinematics.box_dls``); between consecutive samples of a plan each joint
moves at most :data:`JOINT_SPEED_MAX_RAD_S` x dt (a sample that would move
faster is solved again with the box narrowed).  Where a limit binds the
task residual grows; :func:`limit_report` says where and by how much, and
``solve_gait`` puts it in ``info["ik_limits"]`` per pass.  pink (pin-pink,
the task-based IK on Pinocchio) installs here, but is not used: it is a
differential IK (one QP per step through qpsolvers, about 140 us a step
measured on this robot's 18 tasks, against about 7 us for a compiled step),
which would put the 20-step plan (about 6,600 frames of 2-3 steps) at
seconds, against the 0.3 s target; its configuration and velocity limits
are the box constraints solved here.
Residuals reported: position (feet, pelvis height, CoM) in m and
orientation (feet, pelvis) in rad, max over the trajectory.

Hip acceleration (issues 9 and 15; ``GaitParams.hip_accel_max``, 0 = off;
the walk sets it for hydraulic hips, ``robot.walk.gait_for_hips``):
:func:`accel_limited_pass` re-solves the walk's pass
with both hip pitches pinned to the closest trajectory whose second
differences stay within the bound (:func:`accel_limited`) and the pelvis
attitude and height as soft, lower-weighted tasks; measured in
docs/robot.md ("A gait the hydraulic hip can follow").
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
    at_limit: np.ndarray | None = None   # (n, 12) int8: WholeBodyIK.at_limit

    @property
    def max_pos_residual(self) -> float:
        return float(self.pos_residual.max())

    @property
    def max_rot_residual(self) -> float:
        return float(self.rot_residual.max())


# Joint speed limits of the IK (rad/s), between consecutive frames of a plan:
# |q[k] - q[k-1]| <= limit * dt.  The MJCF (and so Pinocchio's model) carries
# no velocity limits, so they are here.  The hip pitch: the hydraulic hip's
# no-load speed, the pump's full flow (1.6 cm^3 x 6000 rpm) into the cap side
# (25 mm bore) at the four-bar's longest lever over the walking range
# -15..+30 deg (40 mm): 8.1 rad/s (robot_hip.toml; docs/robot.md, IK).  The
# other leg joints are electric servos without a published figure; they get
# the same 8 rad/s.  The shipped plans peak at 5.7 rad/s (knee) and 3.3 rad/s
# (hip pitch), so no speed limit binds on them.
JOINT_SPEED_MAX_RAD_S = {"hip_yaw": 8.0, "hip_roll": 8.0, "hip_pitch": 8.0,
                         "knee": 8.0, "ankle_pitch": 8.0, "ankle_roll": 8.0}
KNEE_BRANCH_RAD = 1e-3   # after each Newton step the knee is set to at least this (the
                         # straight knee is the IK's singularity: this keeps the
                         # knee-forward branch); not a limit of the box (as one, it
                         # changed the passes on out-of-reach targets, docs/robot.md)


class WholeBodyIK:
    """The compiled damped-least-squares IK (:mod:`hydrobiped.robot.kinematics`)
    with the MJCF's joint ranges (through Pinocchio's model) and the speed
    limits :data:`JOINT_SPEED_MAX_RAD_S` enforced on the 12 leg joints;
    ``speed_limits=False`` drops the latter, ``position_limits=False`` the
    former."""

    def __init__(self, robot: rb.Robot, damping: float = 1e-10,
                 tol: float = 1e-6, max_iter: int = 30,
                 position_limits: bool = True, speed_limits: bool = True):
        from hydrobiped.robot import kinematics as kin
        self.robot = robot
        self.model = robot.pin_model
        self.damping = damping
        self.tol = tol
        self.max_iter = max_iter
        self.step_max = 0.2
        self.sole = {s: robot.pin_frame(rb.SOLE_SITES[s]) for s in rb.SIDES}
        self.root = self.model.getJointId(rb.ROOT)
        self.fixed_idx = {n: robot.pin_q_index(n)
                          for n in ("left_toe", "right_toe", "waist_yaw", "waist_roll")}
        self.knees = [robot.pin_q_index(f"{s}_knee") for s in rb.SIDES]
        self.joints = [rb.leg_joint(s, j) for s in rb.SIDES for j in ACTIVE_LEG]
        self.cols = np.array(list(range(6)) + [robot.pin_v_index(n) for n in self.joints])
        self.vqi = np.array([robot.pin_q_index(n) for n in self.joints], dtype=np.int64)
        m = self.model
        self.lo_pos = m.lowerPositionLimit[self.vqi].copy()
        self.hi_pos = m.upperPositionLimit[self.vqi].copy()
        self.set_limits(position_limits, speed_limits)
        self.tree = kin.tree_of(m, [self.sole[s] for s in rb.SIDES],
                                [m.getJointId(n) for n in self.joints])
        self._kin = kin

    def set_limits(self, position: bool = True, speed: bool = True) -> None:
        """Which limits the solves enforce."""
        n = len(self.joints)
        self.lo = self.lo_pos.copy() if position else np.full(n, -np.inf)
        self.hi = self.hi_pos.copy() if position else np.full(n, np.inf)
        self.qmin = np.array([KNEE_BRANCH_RAD if nm.endswith("_knee") else -np.inf
                              for nm in self.joints])
        self.vmax = np.array([JOINT_SPEED_MAX_RAD_S[n.split("_", 1)[1]] if speed else np.inf
                              for n in self.joints])

    def solve(self, q0: np.ndarray, tg: PoseTargets, q_prev: np.ndarray | None = None,
              dt: float = 0.0):
        """One frame: returns (q, pos_residual, rot_residual, iterations, com);
        with ``q_prev`` the speed limits hold against it over ``dt``."""
        q = q0.copy()
        for name, val in tg.fixed.items():
            q[self.fixed_idx[name]] = val
        lo, hi = self.lo.copy(), self.hi.copy()
        if q_prev is not None:
            lo = np.maximum(lo, q_prev[self.vqi] - self.vmax * dt)
            hi = np.minimum(hi, q_prev[self.vqi] + self.vmax * dt)
        nj = self.model.njoints
        pos, rot, it, com, _ = self._kin.solve_frame(
            q, pack_targets(tg), lo, hi, self.qmin, self.vqi, self.tree, self.tol, self.max_iter,
            self.damping, self.step_max, np.empty((nj, 3, 3)), np.empty((nj, 3)),
            np.ones(self._kin.NT))
        return q, pos, rot, it, com

    def task_errors(self, q: np.ndarray, tg: PoseTargets):
        """(e (18,), J (18, 18)): the task errors of ``q`` and their Jacobian
        in the 18 variables (compiled kernel)."""
        nj = self.model.njoints
        e, J = np.empty(18), np.empty((18, 18))
        self._kin.task(q, pack_targets(tg), self.tree, np.empty((nj, 3, 3)),
                       np.empty((nj, 3)), e, J, True)
        return e, J

    def solve_plan(self, plan: GaitPlan, q0: np.ndarray | None = None,
                   q_init: np.ndarray | None = None, limits: bool = True,
                   pins: np.ndarray | None = None,
                   weights: np.ndarray | None = None) -> IKResult:
        """Solve every sample of ``plan``; warm start from the constant-velocity
        prediction of the two previous samples, or from ``q_init[k]`` (e.g. a
        previous pass) if given.  ``limits=False``: this pass without the
        position and speed limits (the knee branch rule stays).  ``pins``
        (n, 12, 2): extra per-sample bounds of the leg joints (None: none);
        ``weights`` (n, 18): per-sample task weights (None: all ones)."""
        n, nq = len(plan.t), self.model.nq
        q = standing_guess(self.robot, plan.pelvis_z[0]) if q0 is None else q0.copy()
        fixed_names = [f"{s}_toe" for s in rb.SIDES] + list(plan.waist)
        fidx = np.array([self.fixed_idx[nm] for nm in fixed_names], dtype=np.int64)
        fval = np.ascontiguousarray(np.stack([plan.toe_angle[s] for s in rb.SIDES]
                                             + [plan.waist[nm] for nm in plan.waist], axis=1))
        dt = float(plan.t[1] - plan.t[0]) if n > 1 else 0.0
        Q = np.zeros((n, nq))
        com = np.zeros((n, 3))
        pres, rres = np.zeros(n), np.zeros(n)
        its, nact = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        qi = np.ascontiguousarray(q_init) if q_init is not None else np.zeros((1, nq))
        free = np.full(len(self.vqi), -np.inf)
        pins = free_pins(n, len(self.vqi)) if pins is None else pins
        W = np.ones((n, self._kin.NT)) if weights is None else np.ascontiguousarray(weights, float)
        self._kin.solve_frames(q, plan_target_array(plan), fidx, fval, qi, q_init is not None,
                               self.lo if limits else free, self.hi if limits else -free,
                               self.qmin, self.vmax * dt if limits else -free,
                               self.vqi, self.tree,
                               self.tol, self.max_iter, self.damping, self.step_max,
                               Q, pres, rres, its, com, nact,
                               np.ascontiguousarray(pins, float), W)
        return IKResult(t=plan.t.copy(), q=Q, qpos=rb.qpos_pin_to_mj(Q), com=com,
                        pos_residual=pres, rot_residual=rres, iterations=its,
                        at_limit=self.at_limit(Q, dt))

    def at_limit(self, Q: np.ndarray, dt: float) -> np.ndarray:
        """(n, 12) int8 per leg joint and sample: 1 at a position limit, 2 at the speed limit against the previous
        sample, 0 inside (within 1e-9 rad)."""
        x = Q[:, self.vqi]
        out = np.zeros(x.shape, dtype=np.int8)
        out[(x <= self.lo + 1e-9) | (x >= self.hi - 1e-9)] = 1
        if len(x) > 1:
            step = np.abs(np.diff(x, axis=0))
            out[1:][step >= self.vmax * dt - 1e-9] = 2
        return out


def limit_report(solver: WholeBodyIK, res: IKResult) -> dict:
    """Where the IK's limits were active in ``res`` (from ``res.at_limit``):
    samples at a limit, per joint the samples at a position / speed limit,
    and the task residuals over those samples (what the limits cost)."""
    at = res.at_limit
    if at is None:
        at = solver.at_limit(res.q, float(res.t[1] - res.t[0]) if len(res.t) > 1 else 0.0)
    rows = at.any(axis=1)
    joints = {}
    for i, name in enumerate(solver.joints):
        npos, nspd = int((at[:, i] == 1).sum()), int((at[:, i] == 2).sum())
        if npos or nspd:
            joints[name] = {"position": npos, "speed": nspd}
    return {"samples_at_limit": int(rows.sum()), "joints": joints,
            "pos_residual_max_at_limit_m": float(res.pos_residual[rows].max()) if rows.any() else 0.0,
            "rot_residual_max_at_limit_rad": float(res.rot_residual[rows].max()) if rows.any() else 0.0}


def pack_targets(tg: PoseTargets) -> np.ndarray:
    """The kernel's packed targets (36,) of one frame."""
    return np.concatenate((tg.foot_pos["left"], np.ravel(tg.foot_rot["left"]),
                           tg.foot_pos["right"], np.ravel(tg.foot_rot["right"]),
                           np.ravel(tg.pelvis_rot), (float(tg.pelvis_z),), tg.com_xy))


def plan_target_array(plan: GaitPlan) -> np.ndarray:
    """The kernel's packed targets (n, 36) of every sample of ``plan``."""
    n = len(plan.t)
    return np.ascontiguousarray(np.concatenate((
        plan.foot_pos["left"], plan.foot_rot["left"].reshape(n, 9),
        plan.foot_pos["right"], plan.foot_rot["right"].reshape(n, 9),
        plan.pelvis_rot.reshape(n, 9), plan.pelvis_z.reshape(n, 1).astype(float),
        plan.com), axis=1))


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
    resA, resB, planB = _coarse_passes(solver, params, coarse_dt, zc, off, hips, lk, ground)
    # the stance-knee bound (knee_max) enters with the last pass's height plan
    # only: where it does not bind there, the plan is the one without it
    plan = gt.plan_gait(_replace(params, knee_max=np.pi), zc, hip_offset=hips, ground=ground,
                        **lk)
    pxy = np.stack([np.interp(plan.t, planB.t, resB.q[:, i]) for i in range(2)], axis=1)
    plan = gt.with_pelvis_xy(plan, pxy, hips, legs["thigh"], legs["shank"])
    res = solver.solve_plan(plan, resB.q[0], limits=False)
    # on terrain the bound is off: uphill the stance knee (20 deg) is the slope's
    # geometry, and raising the pelvis towards knee_max drove the knees past
    # their speed limit and the IK 2 cm off its targets (+3 deg, +2 cm step)
    p_last = params if ground is None else _replace(params, knee_max=np.pi)
    plan = gt.with_pelvis_xy(_replace(plan, params=p_last), res.q[:, :2], hips,
                             legs["thigh"], legs["shank"])
    res2 = solver.solve_plan(plan, q_init=res.q)
    change = float(np.abs(res2.q[:, :2] - res.q[:, :2]).max())
    info = {"com_height": zc, "pelvis_xy_change": change,
            "ik_limits": {name: limit_report(solver, r) for name, r in
                          (("coarse_a", resA), ("coarse_b", resB), ("fine_1", res),
                           ("fine_2", res2))}}
    plan, res2 = _zmp_passes(robot, solver, plan, res2, params, zc, hips, legs, zmp_passes,
                             info)
    a_max = getattr(params, "hip_accel_max", 0.0)
    if a_max > 0.0:                # 0: no bound
        res2, rep = accel_limited_pass(solver, plan, res2, a_max)
        info["hip_accel"] = {k: v for k, v in rep.items() if k != "pinned"}
    return plan, res2, info


HIP_PITCH_COLS = (2, 8)        # the hip pitches among the IK's 12 leg joints (ACTIVE_LEG x 2)
SOFT_TASK_WEIGHTS = {"pelvis_rot": 0.1, "pelvis_z": 0.01}   # where a hip is pinned
ACCEL_WINDOW_S = 0.25          # half width of a re-planned stretch around a violation


def free_pins(n: int, nv: int) -> np.ndarray:
    """Per-sample bounds (n, nv, 2) of the leg joints that bound nothing."""
    pins = np.empty((n, nv, 2))
    pins[:, :, 0], pins[:, :, 1] = -np.inf, np.inf
    return pins


def accel_limited(h: np.ndarray, a_step: float, margin: int) -> np.ndarray:
    """The trajectory closest to ``h`` (least squares over the changed
    stretches) whose second differences stay within ``a_step`` (rad per
    sample^2: the acceleration limit times dt^2).  Local: each stretch of
    samples within ``margin`` of a violation is re-planned with its two
    samples on either side held (by elimination at the start, a stiff
    penalty at the end), as a bounded least-squares problem in the second
    differences (``scipy.optimize.lsq_linear``, BVLS); a stretch too short to
    meet its ends is widened.  Where no second difference exceeds the
    limit, ``h`` is returned unchanged."""
    from scipy.optimize import lsq_linear
    x = np.asarray(h, float).copy()
    n = len(x)
    for _ in range(6):
        d2 = x[2:] - 2 * x[1:-1] + x[:-2]
        bad = np.nonzero(np.abs(d2) > a_step * (1 + 1e-6))[0] + 1
        if bad.size == 0:
            return x
        for a, b in _stretches(bad, margin, n):
            x[a:b + 1] = _replan_stretch(x, a, b, a_step, lsq_linear)
        margin *= 2
    return x


def _stretches(bad: np.ndarray, margin: int, n: int):
    """Merged [a, b] sample ranges within ``margin`` of the ``bad`` samples,
    kept two samples off both ends."""
    out = []
    for j in bad:
        a, b = max(2, j - margin), min(n - 3, j + margin)
        if out and a <= out[-1][1] + 2:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _replan_stretch(x, a, b, a_step, lsq_linear):
    """Samples a..b of the closest trajectory to ``x`` with second
    differences within ``a_step``, x[a-2], x[a-1], x[b+1], x[b+2] held."""
    m = b - a + 3                      # second differences at samples a..b+2
    i = np.arange(m)
    T = np.where(i[:, None] >= i[None, :], i[:, None] - i[None, :] + 1.0, 0.0)
    lin = x[a - 1] + (i + 1) * (x[a - 1] - x[a - 2])
    tgt = x[a:b + 3] - lin
    wt = np.ones(m)
    wt[-2:] = 1e4                      # the stretch's end meets the held samples
    res = lsq_linear(T * wt[:, None], tgt * wt, bounds=(-a_step, a_step), method="bvls")
    return (lin + T @ res.x)[:m - 2]


def accel_limited_pass(solver, plan, res, a_max: float, tol: float = 1e-9):
    """The walk's pass again with each hip pitch's acceleration bounded
    (issue 9: the 50,000 rpm/s drive ramps the hip's flow at about 68
    rad/s^2; GaitParams.hip_accel_max): each hip pitch trajectory of ``res``
    is replaced by :func:`accel_limited` of it, the samples where that moves
    either by more than ``tol`` are solved again with both hips pinned there
    (one hip's pin would otherwise move the other) and the pelvis attitude
    and height made soft tasks
    (:data:`SOFT_TASK_WEIGHTS`: the IK gives up millimetres of pelvis height
    rather than foot pose).  Returns (IKResult, report dict)."""
    n = len(plan.t)
    dt = float(plan.t[1] - plan.t[0])
    kin = solver._kin
    pins = free_pins(n, len(solver.vqi))
    W = np.ones((n, kin.NT))
    pinned = np.zeros(n, bool)
    margin = int(round(ACCEL_WINDOW_S / dt))
    hs = {}
    for c in HIP_PITCH_COLS:
        h0 = res.q[:, solver.vqi[c]]
        hs[c] = accel_limited(h0, a_max * dt * dt, margin)
        pinned |= np.abs(hs[c] - h0) > tol
    for c in HIP_PITCH_COLS:       # both hips, so one's pin does not move the other
        pins[pinned, c, 0] = pins[pinned, c, 1] = hs[c][pinned]
    W[pinned, kin.PELVIS_ROT_ROWS] = SOFT_TASK_WEIGHTS["pelvis_rot"]
    W[pinned, kin.PELVIS_Z_ROW] = SOFT_TASK_WEIGHTS["pelvis_z"]
    if not pinned.any():
        return res, {"samples_pinned": 0}
    out = solver.solve_plan(plan, q_init=res.q, pins=pins, weights=W)
    return out, {"samples_pinned": int(pinned.sum()), "pinned": pinned}


def _coarse_passes(solver, params, coarse_dt, zc, off, hips, lk, ground):
    """Passes A and B of :func:`solve_gait_uncached` at ``coarse_dt``: they
    give the pelvis xy for the fine passes.  Returns (resA, resB, planB)."""
    from dataclasses import replace as _replace
    from hydrobiped.robot import gait as gt
    # the coarse passes plan without the stance-knee bound (knee_max): pass A's
    # 12 deg knee_min excludes it, and pass B only feeds the pelvis xy
    pA = _replace(params, dt=coarse_dt, knee_min=max(params.knee_min, np.deg2rad(12)),
                  knee_max=np.pi)
    planA = gt.plan_gait(pA, zc, hip_offset=hips, com_offset_xy=-off, ground=ground, **lk)
    # the joint limits hold on the last pass, whose joint trajectories the walk
    # uses.  The earlier passes give only the pelvis xy for the height plan;
    # they run without them (as before issue 15): pass B's capped iterations
    # on out-of-reach targets pass through configurations outside the joint
    # ranges and swing the knee faster than any limit, and boxing them moved
    # the final 0.25 m plan by 0.02 rad with no limit active in it.
    resA = solver.solve_plan(planA, limits=False)
    pB = _replace(params, dt=coarse_dt, knee_max=np.pi)
    planB = gt.plan_gait(pB, zc, hip_offset=hips, pelvis_from_com=resA.q[:, :2], ground=ground,
                         **lk)
    # part of pass B's targets are out of reach (the knee limit binds), so it
    # is capped
    solver.max_iter, full_iter = COARSE_B_ITER, solver.max_iter
    try:
        resB = solver.solve_plan(planB, resA.q[0], limits=False)
    finally:
        solver.max_iter = full_iter
    return resA, resB, planB


def _zmp_passes(robot, solver, plan, res2, params, zc, hips, legs, n: int, info: dict):
    """Second stage of the preview control (Kajita et al. 2003), ``n``
    times: the multibody ZMP of the solved motion differs from the
    cart-table ZMP (swing-leg momentum, vertical CoM motion); the preview
    controller turns the ZMP error into a CoM correction and the IK is
    solved again.  Returns (plan, IKResult); figures into ``info``."""
    from dataclasses import replace as _replace
    from hydrobiped.robot import gait as gt
    for _ in range(n):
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
    if n:
        info["zmp_error_after"] = float(np.abs(
            multibody_zmp(robot, res2.q, params.dt) - plan.zmp_ref).max())
    return plan, res2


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
