"""Walking simulation of the WABIAN-2R-like biped in MuJoCo.

Named steps (issue 10): :func:`plan_walk` plans the gait, solves the IK and
computes every reference signal at 1 kHz (:mod:`hydrobiped.robot.references`);
:func:`simulate` runs the loop; :func:`walk_result` scores it.  Loop
structure (explicit per-step loop, no ``mjcb_control``): every 1 ms physics
step (``models/wabian.xml`` sets timestep = 0.001 s, implicitfast) the loop

1. :class:`~hydrobiped.robot.balance.Balance` (one compiled call): reads the
   state (qpos / qvel views, contact forces of the feet), computes the
   balance feedback (below), writes the 12 servo set-points
   ``ctrl = q_ref + (kv / kp) qd_ref + feedback`` to the MuJoCo position
   actuators (hip yaw / roll, knee, ankle pitch / roll, waist; PD gains and
   torque limits are in the MJCF: kp 1500-4000 Nm/rad, kv 30-60 Nm s/rad,
   limits 150-300 Nm; the velocity term is implicit in the integrator, so it
   costs nothing in Python and is stable),
   and records the step,
2. steps the hip actuator: the hydraulic hips (:class:`~hydrobiped.robot.hydraulic_hip.HydraulicHips`,
   attached through :mod:`hydrobiped.attach`) and the servo hips step both
   hips in one call (``hip.step(d, t, demand)``); any other actuator (or a
   subclass that overrides ``torque``) is called once per hip:
   ``hip.torque(side, t, theta, omega, theta_demand, omega_demand, dt,
   alpha_demand, torque_ff)``; the torques go to the hip pitch motors,
3. samples the contacts every ``CONTACT_PERIOD``, calls ``log`` and every
   ``hooks`` entry ``hook(k, t, m, d)`` (a disturbance may write
   ``d.xfrc_applied``; raising KeyboardInterrupt stops the walk),
4. calls ``mujoco.mj_step``, and every 10 ms checks for a fall.

Calling the actuator before ``mj_step`` sees exactly the state a control
callback would see; the explicit loop avoids the process-global callback.

Hip pitch convention: ``theta`` is the ``<side>_hip_pitch`` joint angle in rad,
positive = flexion (thigh swings forward), zero with the thigh parallel to the
pelvis z axis; ``omega`` its rate in rad/s; positive torque flexes the hip.

Balance feedback (all gains below in ``BalanceGains``), every step:

* DCM (capture point) feedback: xi = c + c'/omega (omega = sqrt(g / zc)),
  measured CoM relative to the supporting feet (their drift from the plan is
  removed), error to the plan's xi_ref -> desired ZMP offset
  ``dp = (1 + dcm_k / omega) (xi - xi_ref)`` (limited to ``zmp_max``);
* ZMP tracking: the desired offset goes to the stance ankles as an angle
  offset ``-ank_ff * dp`` (about m g / kp_ankle: the torque that moves the
  CoP by dp) plus an optional leaky integral of (desired - measured ZMP
  offset), the measured ZMP low-passed (``zmp_tau``) and only while a flat
  foot carries > 100 N (``zmp_ki``, off by default: it destabilised);
* body attitude: pelvis roll / pitch error and rate, PD -> stance ankles;
  with ``ankle_leg_att`` the pitch PD acts on each stance leg's attitude
  (the pelvis pitch less that hip's deflection from its demand): the
  hydraulic hips are compliant (oil column, force damping) and an ankle
  loop on the pelvis attitude closes through them and rings (1.2 Hz);
* double support: the same offsets on both planned ground feet (the load
  split is left to the position servos);
* swing foot: the body attitude error is cancelled in the swing ankle so the
  foot lands with the planned (heel-first) attitude;
* everything is faded in over the first 0.5 s.

Contacts (points, world-frame force vectors on the robot, support polygon)
are sampled every ``CONTACT_PERIOD`` (20 ms) into ``WalkResult.contacts`` /
``support_polygon`` / ``t_contacts``.  A KeyboardInterrupt in the loop stops
it and returns the partial result (``interrupted=True``).

Fall detection: pelvis origin below 0.55 m (nominal 0.88 m) or trunk tilted
more than 35 deg from vertical (checked every 10 ms); the run stops there.
Gait, stabiliser, servo-hip and fall parameters: ``models/robot.toml``.
"""
from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field
from typing import Callable, Protocol, Sequence

import mujoco
import numpy as np
from numba import njit

from hydrobiped.robot import disturbance as dist
from hydrobiped.robot import footsteps as fs
from hydrobiped.robot import gait as gt
from hydrobiped.robot import ik as ikm
from hydrobiped.robot import model as rb
from hydrobiped.joints.spec import AttachError
from hydrobiped.robot.parameters import FallLimits, RobotParams, load_robot_params
from hydrobiped.robot.balance import V_HQ, V_HV, V_SOLE, Balance, BalanceGains
from hydrobiped.robot.references import HIP_JOINTS, SERVO_JOINTS, WalkRefs, walk_references

__all__ = ["run_walk", "plan_walk", "gait_for_hips", "simulate", "walk_result", "WalkResult",
           "WalkPlan", "ServoHipActuator", "HipActuator", "BalanceGains", "balance_gains_for",
           "convex_hull_xy", "DT", "CONTACT_PERIOD", "SERVO_JOINTS", "HIP_JOINTS"]

DT = 0.001                     # physics step [s] (also set in the MJCF)
CONTACT_PERIOD = 0.02          # s, contact / support polygon sampling of WalkResult


class HipActuator(Protocol):
    def reset(self) -> None: ...

    def torque(self, side: str, t: float, theta: float, omega: float,
               theta_demand: float, omega_demand: float, dt: float,
               alpha_demand: float = 0.0, torque_ff: float = 0.0) -> float: ...


@functools.lru_cache(maxsize=1)
def _shipped() -> RobotParams:
    return load_robot_params()


@dataclass
class ServoHipActuator:
    """Electric position servo on the hip pitch: PD with a torque limit
    (defaults: ``models/robot.toml`` ``[servo_hip]``)."""

    kp: float = field(default_factory=lambda: _shipped().servo_hip.kp)          # Nm/rad
    kd: float = field(default_factory=lambda: _shipped().servo_hip.kd)          # Nm s/rad
    tau_max: float = field(default_factory=lambda: _shipped().servo_hip.tau_max)  # Nm

    def reset(self) -> None:
        pass

    def bind(self, m: mujoco.MjModel) -> None:
        """Find the hip pitch joints and motors of ``m`` (for :meth:`step`)."""
        jid = [m.joint(HIP_JOINTS[s]).id for s in rb.SIDES]
        self._q = np.ascontiguousarray(m.jnt_qposadr[jid], dtype=np.int64)
        self._v = np.ascontiguousarray(m.jnt_dofadr[jid], dtype=np.int64)
        self._act = np.array([m.actuator(f"{HIP_JOINTS[s]}_motor").id for s in rb.SIDES],
                             dtype=np.int64)
        self.reset()

    def torque(self, side, t, theta, omega, theta_demand, omega_demand, dt,
               alpha_demand=0.0, torque_ff=0.0):
        tau = self.kp * (theta_demand - theta) + self.kd * (omega_demand - omega)
        return float(min(max(tau, -self.tau_max), self.tau_max))

    def step(self, d: mujoco.MjData, t: float, demand: np.ndarray) -> None:
        """Both hips at once (compiled; the same arithmetic as :meth:`torque`)."""
        _servo_pd(d.qpos, d.qvel, d.ctrl, self._q, self._v, self._act, demand,
                  float(self.kp), float(self.kd), float(self.tau_max))


@njit(cache=True)
def _servo_pd(qpos, qvel, ctrl, qa, va, act, demand, kp, kd, tau_max):
    for i in range(qa.size):
        tau = kp * (demand[i, 0] - qpos[qa[i]]) + kd * (demand[i, 1] - qvel[va[i]])
        ctrl[act[i]] = min(max(tau, -tau_max), tau_max)


def balance_gains_for(hip, base: BalanceGains | None = None) -> BalanceGains:
    """The default balance gains for a hip actuator: ``base`` (default
    ``models/robot.toml`` ``[balance]``) with the actuator's
    ``balance_overrides`` (a dict of field values, if it has one; the
    hydraulic hips set ``ankle_leg_att = 1``)."""
    base = base if base is not None else _shipped().balance
    return dataclasses.replace(base, **dict(getattr(hip, "balance_overrides", {})))


def gait_for_hips(hip, params: gt.GaitParams, rp: RobotParams | None = None) -> gt.GaitParams:
    """The gait the walk plans for a hip actuator: ``params``, and for an
    actuator that declares ``drive_limited`` (the hydraulic hips) the
    hip-pitch acceleration bound of ``rp`` (default ``models/robot.toml``)
    ``[hydraulic_hip]`` where ``params`` sets none (docs/robot.md)."""
    if not getattr(hip, "drive_limited", False) or params.hip_accel_max > 0.0:
        return params
    rp = rp if rp is not None else _shipped()
    return dataclasses.replace(params, hip_accel_max=rp.hydraulic_hip.hip_accel_max)


@dataclass
class WalkResult:
    fell: bool
    fall_time_s: float | None
    steps_planned: int
    steps_completed: int
    distance_m: float
    sim_time_s: float
    wall_time_s: float
    plan_time_s: float
    realtime_factor: float
    hip_pitch_max_err_deg: dict
    hip_pitch_rms_err_deg: dict
    knee_stance_max_flexion_deg: float
    knee_max_flexion_incl_toe_off_deg: float
    ik_max_pos_residual_m: float
    ik_max_rot_residual_rad: float
    total_mass_kg: float
    # time series (one row per physics step)
    time: np.ndarray = field(repr=False)
    qpos: np.ndarray = field(repr=False)
    hip_demand: np.ndarray = field(repr=False)     # (n, 2) rad, [left, right]
    hip_actual: np.ndarray = field(repr=False)     # (n, 2) rad
    hip_torque: np.ndarray = field(repr=False)     # (n, 2) Nm
    foot_force: np.ndarray = field(repr=False)     # (n, 2) N normal force per foot
    zmp: np.ndarray = field(repr=False)            # (n, 2) m, measured (NaN if airborne)
    zmp_ref: np.ndarray = field(repr=False)        # (n, 2) m
    com: np.ndarray = field(repr=False)            # (n, 3) m
    com_ref: np.ndarray = field(repr=False)        # (n, 2) m
    joint_names: tuple = field(default=("root",) + rb.JOINT_NAMES, repr=False)
    # start of the error-scoring window (the first step starts), s
    score_start_s: float = 0.0
    # True if the loop was stopped by KeyboardInterrupt (partial result)
    interrupted: bool = False
    # contacts sampled every CONTACT_PERIOD at the times t_contacts: per frame
    # (points (k, 3), force vectors on the robot (k, 3)), world frame, and the
    # support polygon (convex hull of the loaded foot contact points on the
    # ground, (h, 3) vertices counter-clockwise; the recorder closes the loop)
    t_contacts: np.ndarray | None = field(default=None, repr=False)
    contacts: list | None = field(default=None, repr=False)
    support_polygon: list | None = field(default=None, repr=False)
    process_time_s: float = 0.0      # CPU time of the whole run (plan + sim)
    # fall cause and per-step touchdowns (footsteps.py), the pushes
    # (disturbance.py) and their arrow series for the recording, the terrain
    fall_cause: str | None = None
    fall_detail: str = ""
    touchdowns: list | None = field(default=None, repr=False)
    push: dict | None = field(default=None, repr=False)
    pushes_applied: list = field(default_factory=list)
    terrain: dict | None = None      # terrain.Terrain fields, None: flat floor

    def summary(self) -> dict:
        keys = ("fell", "fall_time_s", "steps_planned", "steps_completed",
                "distance_m", "sim_time_s", "wall_time_s", "plan_time_s",
                "realtime_factor", "hip_pitch_max_err_deg", "hip_pitch_rms_err_deg",
                "knee_stance_max_flexion_deg", "knee_max_flexion_incl_toe_off_deg",
                "ik_max_pos_residual_m", "ik_max_rot_residual_rad", "total_mass_kg",
                "interrupted", "fall_cause", "fall_detail")
        return {k: getattr(self, k) for k in keys}


def convex_hull_xy(p: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, not closed) of points p (k, >=2) in
    the xy plane (Andrew's monotone chain); returns indices into p."""
    k = len(p)
    if k < 3:
        return np.arange(k)
    order = sorted(range(k), key=lambda i: (p[i, 0], p[i, 1]))

    def cross(o, a, b):
        return ((p[a, 0] - p[o, 0]) * (p[b, 1] - p[o, 1])
                - (p[a, 1] - p[o, 1]) * (p[b, 0] - p[o, 0]))
    lower, upper = [], []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 1e-12:
            lower.pop()
        lower.append(i)
    for i in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 1e-12:
            upper.pop()
        upper.append(i)
    return np.array(lower[:-1] + upper[:-1])


def _contact_frame(m, d, geom_side, f6):
    """(points (k, 3), forces on the robot (k, 3)) of the foot contacts and
    the support polygon (h, 3) at z = 0 of the loaded ones."""
    nc = d.ncon
    pts = np.zeros((0, 3))
    frc = np.zeros((0, 3))
    if nc:
        con = d.contact
        idx = np.flatnonzero(geom_side[con.geom[:nc].max(axis=1)] >= 0)
        pts = con.pos[idx].copy()
        frc = np.zeros((len(idx), 3))
        for j, i in enumerate(idx):
            mujoco.mj_contactForce(m, d, int(i), f6)
            # contact frame rows: normal, tangent 1, tangent 2 (world frame)
            fw = con.frame[i].reshape(3, 3).T @ f6[:3]
            frc[j] = -fw if fw[2] < 0.0 else fw     # the force on the robot (pushes up)
    loaded = frc[:, 2] > 1.0 if len(frc) else np.zeros(0, bool)
    lp = pts[loaded]
    if len(lp):
        h = convex_hull_xy(lp)
        poly = np.c_[lp[h, :2], np.zeros(len(h))]
    else:
        poly = np.zeros((0, 3))
    return (pts, frc), poly


def _geom_sides(m) -> np.ndarray:
    """geom -> foot side (0 left, 1 right, -1 other)."""
    side = np.full(m.ngeom, -1)
    for g in range(m.ngeom):
        name = m.body(m.geom_bodyid[g]).name
        for i, s in enumerate(rb.SIDES):
            if name.startswith(f"{s}_foot") or name.startswith(f"{s}_toe"):
                side[g] = i
    return side


@dataclass
class WalkPlan:
    """Everything :func:`simulate` needs, computed before the run."""
    robot: rb.Robot
    params: gt.GaitParams
    gains: BalanceGains
    plan: gt.GaitPlan
    ikres: ikm.IKResult
    refs: WalkRefs
    balance: Balance
    geom_side: np.ndarray
    hip_q: np.ndarray         # hip pitch qpos / qvel addresses and motor ids
    hip_v: np.ndarray
    hip_act: np.ndarray
    fall: FallLimits
    soles: np.ndarray         # sole site ids, [left, right]


def _index_vector(robot) -> np.ndarray:
    """The compiled step's indices (balance.IV layout: V_ACT ... V_SOLE)."""
    idx = {j: i for i, j in enumerate(SERVO_JOINTS)}
    act = [robot.actuator_id(f"{j}_servo") for j in SERVO_JOINTS]
    cols = [[idx[f"{s}_{j}"] for s in rb.SIDES] for j in ("ankle_pitch", "ankle_roll",
                                                            "hip_roll")]
    hq = [robot.joint_qpos(HIP_JOINTS[s]) for s in rb.SIDES]
    hv = [robot.joint_qvel(HIP_JOINTS[s]) for s in rb.SIDES]
    sole = [robot.site_id(rb.SOLE_SITES[s]) for s in rb.SIDES]
    return np.array(act + cols[0] + cols[1] + cols[2] + hq + hv + sole, dtype=np.int64)


def plan_walk(params: gt.GaitParams, gains: BalanceGains, need_tau: bool = False,
              fall: FallLimits | None = None, terrain=None) -> WalkPlan:
    """Load the robot (on ``terrain``, a terrain.Terrain, or the flat floor),
    plan the gait, solve the IK and compute the references."""
    robot = rb.load_robot() if terrain is None else terrain.robot()
    plan, ikres, info = ikm.solve_gait(robot, params, ground=terrain)
    refs = walk_references(robot, plan, ikres, info, params, gains, DT, need_tau)
    omega = float(np.sqrt(gt.G / info["com_height"]))
    geom_side = _geom_sides(robot.mj_model)
    iv = _index_vector(robot)
    balance = Balance(refs.step_arrays(robot.mj_model.nq), gains, omega, DT, iv, geom_side, 64)
    return WalkPlan(robot, params, gains, plan, ikres, refs, balance, geom_side,
                    iv[V_HQ:V_HQ + 2].copy(), iv[V_HV:V_HV + 2].copy(),
                    np.array([robot.actuator_id(f"{HIP_JOINTS[s]}_motor") for s in rb.SIDES]),
                    fall if fall is not None else _shipped().fall, iv[V_SOLE:V_SOLE + 2].copy())


def _initial_state(wp: WalkPlan, d, seed: int) -> None:
    m = wp.robot.mj_model
    mujoco.mj_resetData(m, d)
    d.qpos[:] = wp.ikres.qpos[0]
    if seed:
        rng = np.random.default_rng(seed)
        d.qpos[7:] += rng.normal(scale=1e-4, size=m.nq - 7)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)


def _batched(hip) -> bool:
    """Whether ``hip.step`` (both hips, one call) is the hip's own code: the
    class that defines ``step`` also defines ``torque`` (a subclass that
    overrides ``torque``, or a wrapper, gets the per-hip protocol)."""
    def owner(name):
        return next((c for c in type(hip).__mro__ if name in c.__dict__), None)
    o = owner("step")
    return o is not None and o is owner("torque") and hasattr(hip, "bind")


def _hip_stepper(hip, wp: WalkPlan, d, rec_ht: np.ndarray):
    """The per-step hip call: ``step(k, t)`` writes the hip torques to ``d.ctrl``
    and records them."""
    hq, hv, act, dem = wp.hip_q, wp.hip_v, wp.hip_act, wp.refs.hip
    ctrl, qpos, qvel = d.ctrl, d.qpos, d.qvel
    if _batched(hip):
        def step(k, t):
            hip.step(d, t, dem[k])
            rec_ht[k] = ctrl[act]
        return step
    sides = rb.SIDES

    def step(k, t):
        for i, s in enumerate(sides):
            dk = dem[k, i]
            tau = hip.torque(s, t, qpos[hq[i]], qvel[hv[i]], dk[0], dk[1], DT, dk[2], dk[3])
            ctrl[act[i]] = tau
            rec_ht[k, i] = tau
    return step


@dataclass
class _Run:
    """What the loop produced."""
    n_done: int
    fell: bool
    fall_k: int | None
    interrupted: bool
    rec_ht: np.ndarray
    c_t: list
    c_list: list
    c_poly: list
    hip_out_of_range: bool = False
    fall_cause: str | None = None
    fall_detail: str = ""


def _fall_monitor(wp: WalkPlan) -> fs.FallMonitor:
    return fs.FallMonitor(wp.robot.body_id("trunk"), wp.soles, wp.refs.foot, wp.refs.support,
                          pelvis_z_min=wp.fall.pelvis_z_min, tilt_max=wp.fall.tilt_max)


def simulate(wp: WalkPlan, hip, d, progress=None, log=None, hooks: Sequence = ()) -> _Run:
    """The walk loop (see the module docstring); ``d`` is at the initial state."""
    m = wp.robot.mj_model
    R = wp.balance.R
    n = wp.refs.t.size
    rec_ht = np.zeros((n, 2))
    run = _Run(n, False, None, False, rec_ht, [], [], [])
    wp.balance.bind(d, wp.robot.body_id(rb.PELVIS_BODY))
    step_hips = _hip_stepper(hip, wp, d, rec_ht)
    fallmon = _fall_monitor(wp)
    c_every = max(int(round(CONTACT_PERIOD / DT)), 1)
    f6 = np.zeros(6)
    balance_step, mj_step, hooks = wp.balance.step, mujoco.mj_step, tuple(hooks)
    k = 0
    try:
        for k in range(n):
            t = k * DT
            balance_step(k, d)
            step_hips(k, t)
            if k % c_every == 0:
                cf, poly = _contact_frame(m, d, wp.geom_side, f6)
                run.c_t.append(t)
                run.c_list.append(cf)
                run.c_poly.append(poly)
            if log is not None:
                log({"t": t, "hip_theta": R.rec_ha[k].copy(), "hip_demand": R.hip[k, :, 0].copy(),
                     "hip_torque": rec_ht[k].copy(), "foot_force": R.rec_f[k].copy()})
            for h in hooks:
                h(k, t, m, d)
            mj_step(m, d)
            if k % 10 == 0:
                if fallmon.check(k, d, R.rec_f[k]) is not None:
                    run.fell, run.fall_k, run.n_done = True, k, k + 1
                    break
                if progress is not None and k % 100 == 0:
                    progress(k / (n - 1))
    except AttachError as exc:   # a hydraulic hip left its linkage's working range: a fall
        run.fell, run.fall_k, run.n_done, run.hip_out_of_range = True, k, k, True
        fallmon.cause, fallmon.detail = "hip_out_of_range", str(exc)
        _keep_contacts_before(run, k)
    except KeyboardInterrupt:
        run.interrupted, run.n_done = True, k          # row k may be incomplete
        _keep_contacts_before(run, k)
    run.fall_cause, run.fall_detail = fallmon.cause, fallmon.detail
    return run


def _keep_contacts_before(run: _Run, k: int) -> None:
    keep = sum(1 for tc in run.c_t if tc < k * DT - 1e-12)
    run.c_t, run.c_list, run.c_poly = run.c_t[:keep], run.c_list[:keep], run.c_poly[:keep]




def _hip_errors(wp: WalkPlan, R, n_done: int):
    sl = slice(0, n_done)
    walking = wp.refs.t[sl] >= wp.params.start_time
    err = np.rad2deg(R.hip[sl, :, 0] - R.rec_ha[sl])[walking]
    sides = rb.SIDES
    hip_max = {s: float(np.abs(err[:, i]).max()) if len(err) else 0.0
               for i, s in enumerate(sides)}
    hip_rms = {s: float(np.sqrt(np.mean(err[:, i] ** 2))) if len(err) else 0.0
               for i, s in enumerate(sides)}
    return hip_max, hip_rms


def _knee_flexion(wp: WalkPlan, R, n_done: int):
    sl = slice(0, n_done)
    knee_q = np.array([wp.robot.joint_qpos(f"{s}_knee") for s in rb.SIDES])
    knees = np.rad2deg(R.rec_q[sl][:, knee_q])
    if not n_done:
        return 0.0, 0.0
    return (float(np.max(np.where(wp.refs.support[sl], knees, -np.inf))),
            float(np.max(np.where(wp.refs.on_ground[sl], knees, -np.inf))))


def walk_result(wp: WalkPlan, run: _Run, wall: float, plan_time: float, cpu: float,
                push: dist.PushSchedule | None = None, terrain=None) -> WalkResult:
    """Score a simulated walk: steps from the swing feet's touchdowns
    (footsteps.count_steps), errors, knee flexion."""
    R, refs, params, n_done = wp.balance.R, wp.refs, wp.params, run.n_done
    t_end = n_done * DT
    sl = slice(0, n_done)
    soles = dict(zip(rb.SIDES, wp.soles))
    steps_completed, touchdowns = fs.count_steps(wp.robot.mj_model, refs.t[sl], R.rec_q[sl],
                                                 R.rec_f[sl], wp.plan, soles)
    distance = float(R.rec_com[max(n_done - 1, 0), 0] - R.rec_com[0, 0])
    hip_max, hip_rms = _hip_errors(wp, R, n_done)
    kst, kall = _knee_flexion(wp, R, n_done)
    return WalkResult(
        fell=run.fell, fall_time_s=(run.fall_k * DT if run.fell else None),
        steps_planned=params.steps, steps_completed=steps_completed,
        distance_m=distance, sim_time_s=t_end, wall_time_s=wall, plan_time_s=plan_time,
        realtime_factor=t_end / wall,
        hip_pitch_max_err_deg=hip_max, hip_pitch_rms_err_deg=hip_rms,
        knee_stance_max_flexion_deg=kst, knee_max_flexion_incl_toe_off_deg=kall,
        ik_max_pos_residual_m=wp.ikres.max_pos_residual,
        ik_max_rot_residual_rad=wp.ikres.max_rot_residual, total_mass_kg=wp.robot.total_mass,
        time=refs.t[sl].copy(), qpos=R.rec_q[sl], hip_demand=R.hip[sl, :, 0].copy(),
        hip_actual=R.rec_ha[sl], hip_torque=run.rec_ht[sl], foot_force=R.rec_f[sl],
        zmp=R.zmp_meas[sl], zmp_ref=refs.zmp[sl], com=R.rec_com[sl], com_ref=refs.com[sl],
        score_start_s=float(params.start_time), interrupted=run.interrupted,
        t_contacts=np.array(run.c_t), contacts=run.c_list, support_polygon=run.c_poly,
        process_time_s=cpu, fall_cause=run.fall_cause, fall_detail=run.fall_detail,
        touchdowns=[td.as_dict() for td in touchdowns],
        push=push.arrow_series(refs.t[sl], R.rec_q[sl, :3]) if push else None,
        pushes_applied=push.describe() if push else [],
        terrain=None if terrain is None else dataclasses.asdict(terrain))


def run_walk(steps: int = 20, step_length: float = 0.25, step_time: float = 0.96,
             hip_actuator: HipActuator | None = None, seed: int = 0,
             progress: Callable[[float], None] | None = None,
             log: Callable[[dict], None] | None = None,
             params: gt.GaitParams | None = None,
             gains: BalanceGains | None = None,
             hooks: Sequence[Callable] = (),
             robot_params: RobotParams | None = None,
             pushes=(), terrain=None) -> WalkResult:
    """Plan, solve the IK and simulate a straight walk; return a WalkResult.

    ``seed`` seeds a tiny (1e-4 rad) perturbation of the initial joint angles
    (seed 0: none), so the run is a pure function of its arguments.
    ``progress(fraction)`` is called every simulated 0.1 s; ``log(signals)``
    every physics step with a small dict (t, hip theta/demand/torque, foot
    forces); every ``hooks`` entry ``hook(k, t, m, d)`` every physics step
    before ``mj_step``; ``pushes``: disturbance.Push forces on the pelvis
    (``walk --push``); ``terrain``: a terrain.Terrain (``walk --slope`` /
    ``--step-height``).  ``robot_params`` (default ``models/robot.toml``)
    gives the gait (``params``, when not given: its ``[gait]`` with
    ``steps``, ``step_length``, ``step_time``), the balance gains, the servo
    hips (when no actuator is given) and the fall limits.  A KeyboardInterrupt during the simulation loop stops
    it and returns what ran (``interrupted=True``); one during planning
    propagates.
    """
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    rp = robot_params if robot_params is not None else _shipped()
    sh = rp.servo_hip
    hip = hip_actuator if hip_actuator is not None else ServoHipActuator(sh.kp, sh.kd,
                                                                         sh.tau_max)
    gains = gains if gains is not None else balance_gains_for(hip, rp.balance)
    if params is None:
        params = dataclasses.replace(rp.gait, steps=steps, step_length=step_length,
                                     step_time=step_time)
    params = gait_for_hips(hip, params, rp)
    wp = plan_walk(params, gains, bool(getattr(hip, "uses_torque_feedforward", False)),
                   rp.fall, terrain)
    m = wp.robot.mj_model
    d = mujoco.MjData(m)
    _initial_state(wp, d, seed)
    if hasattr(hip, "bind"):      # attached to this model (and reset)
        hip.bind(m)
    else:
        hip.reset()
    plan_time = time.perf_counter() - wall0
    push = dist.PushSchedule(pushes, DT)
    if push:
        pelvis = wp.robot.body_id(rb.PELVIS_BODY)
        hooks = (lambda k, t, m, d: push.apply(d, pelvis, k),) + tuple(hooks)
    run = simulate(wp, hip, d, progress, log, hooks)
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    if progress is not None and not run.interrupted:
        progress(1.0)
    return walk_result(wp, run, wall, plan_time, cpu, push, terrain)
