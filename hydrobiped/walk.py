"""Walking simulation of the WABIAN-2R-like biped in MuJoCo.

Loop structure (explicit per-step loop, no ``mjcb_control``): every 1 ms
physics step (``models/wabian.xml`` sets timestep = 0.001 s, implicitfast)
the loop

1. reads the state (qpos / qvel views, contact forces of the feet),
2. computes the balance feedback (below) and writes the 12 servo set-points
   ``ctrl = q_ref + (kv / kp) qd_ref + feedback`` to the MuJoCo position
   actuators (hip yaw / roll, knee, ankle pitch / roll, waist; PD gains and
   torque limits are in the MJCF: kp 1500-4000 Nm/rad, kv 30-60 Nm s/rad,
   limits 150-300 Nm; the velocity term is implicit in the integrator, so it
   costs nothing in Python and is stable),
3. calls the pluggable hip actuator once per hip:
   ``hip.torque(side, t, theta, omega, theta_demand, omega_demand, dt)`` and
   writes the torques to the hip pitch motors,
4. calls ``mujoco.mj_step``.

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
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import mujoco
import numpy as np
from .spline import CubicSpline

from . import gait as gt
from . import ik as ikm
from . import robot as rb

DT = 0.001                     # physics step [s] (also set in the MJCF)
FALL_PELVIS_Z = 0.55           # m
FALL_TILT = np.deg2rad(35.0)   # rad
SERVO_JOINTS = tuple(f"{s}_{j}" for s in rb.SIDES
                     for j in ("hip_yaw", "hip_roll", "knee", "ankle_pitch", "ankle_roll")) \
    + rb.WAIST_JOINTS
HIP_JOINTS = {"left": "left_hip_pitch", "right": "right_hip_pitch"}


class HipActuator(Protocol):
    def reset(self) -> None: ...

    def torque(self, side: str, t: float, theta: float, omega: float,
               theta_demand: float, omega_demand: float, dt: float,
               alpha_demand: float = 0.0, torque_ff: float = 0.0) -> float: ...


@dataclass
class ServoHipActuator:
    """Electric position servo on the hip pitch: PD with a torque limit."""

    kp: float = 4000.0      # Nm/rad
    kd: float = 60.0        # Nm s/rad
    tau_max: float = 300.0  # Nm

    def reset(self) -> None:
        pass

    def torque(self, side, t, theta, omega, theta_demand, omega_demand, dt,
               alpha_demand=0.0, torque_ff=0.0):
        tau = self.kp * (theta_demand - theta) + self.kd * (omega_demand - omega)
        return float(min(max(tau, -self.tau_max), self.tau_max))


@dataclass
class DelayedServoHipActuator:
    """A hip that tracks worse than the stiff servo, for robustness tests:
    PD (default kp 400 Nm/rad, kd 20 Nm s/rad) on a demand that reaches the
    servo ``delay`` seconds late (transport delay), torque saturated at
    ``tau_max`` (default 140 Nm, the low end of the hydraulic hip)."""

    kp: float = 400.0
    kd: float = 20.0
    tau_max: float = 140.0
    delay: float = 0.008    # s

    def __post_init__(self):
        self.reset()

    def reset(self) -> None:
        self._buf: dict = {}

    def torque(self, side, t, theta, omega, theta_demand, omega_demand, dt,
               alpha_demand=0.0, torque_ff=0.0):
        n = max(int(round(self.delay / dt)), 0)
        buf = self._buf.get(side)
        if buf is None:
            buf = self._buf[side] = [(theta_demand, omega_demand)] * n
        buf.append((theta_demand, omega_demand))
        th_d, om_d = buf.pop(0)
        tau = self.kp * (th_d - theta) + self.kd * (om_d - omega)
        return float(min(max(tau, -self.tau_max), self.tau_max))


@dataclass(frozen=True)
class BalanceGains:
    """Gains of the stabiliser (see the module docstring)."""
    # body attitude (pelvis roll / pitch error and rate) -> stance ankles
    att_kp: float = 0.5      # rad ankle per rad pelvis tilt
    att_kd: float = 0.2      # rad ankle per rad/s pelvis rate
    # DCM (capture point) feedback: desired ZMP offset
    #   dp_d = (1 + dcm_k / omega) * (xi - xi_ref),  xi = c + c' / omega
    dcm_k: float = 2.0       # 1/s, DCM error decay rate
    zmp_max: float = 0.08    # m, limit of the desired ZMP offset
    # ZMP -> ankle: feed-forward angle per m of desired ZMP offset (about
    # m g / kp_ankle) plus an integral on the measured-ZMP error
    ank_ff: float = 0.15     # rad per m
    zmp_ki: float = 0.0      # rad/s per m of (desired - measured) ZMP offset
    zmp_leak: float = 0.3    # s, leak of the integral
    zmp_tau: float = 0.01    # s, low-pass of the measured ZMP
    int_max: float = 0.08    # rad, limit of the integral term
    # swing foot: cancel the body attitude error in the swing ankle
    swing_att: float = 1.0
    hip_roll_share: float = 0.0  # fraction of the roll correction on the hip roll
    fade_in: float = 0.5     # s
    # 1: the ankles' pitch attitude PD acts on each stance *leg's* attitude,
    # the pelvis pitch error minus that leg's hip-pitch deflection
    # (theta_hip - theta_hip_demand), so that the ankle loop does not close
    # through the compliance of a hydraulic hip; 0: the pelvis attitude
    ankle_leg_att: float = 0.0
    foot_relative: bool = True   # CoM error relative to the supporting feet
    drift_tau: float = 0.05      # s, low-pass of the support-foot drift


def balance_gains_for(hip) -> BalanceGains:
    """The default balance gains for a hip actuator: :class:`BalanceGains`
    with the actuator's ``balance_overrides`` (a dict of field values, if it
    has one; the hydraulic hips set ``ankle_leg_att = 1``)."""
    return dataclasses.replace(BalanceGains(), **dict(getattr(hip, "balance_overrides", {})))


CONTACT_PERIOD = 0.02   # s, contact / support polygon sampling of WalkResult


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

    def summary(self) -> dict:
        keys = ("fell", "fall_time_s", "steps_planned", "steps_completed",
                "distance_m", "sim_time_s", "wall_time_s", "plan_time_s",
                "realtime_factor", "hip_pitch_max_err_deg", "hip_pitch_rms_err_deg",
                "knee_stance_max_flexion_deg", "knee_max_flexion_incl_toe_off_deg",
                "ik_max_pos_residual_m", "ik_max_rot_residual_rad", "total_mass_kg",
                "interrupted")
        return {k: getattr(self, k) for k in keys}


def _quat_to_rpy(q):
    """wxyz -> roll, pitch, yaw (rad), ZYX convention.  Called every physics
    step: Python-float arithmetic (the same IEEE operations as numpy scalars,
    so the same numbers) and numpy's own arctan2 / arcsin."""
    w, x, y, z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(min(max(2 * (w * y - z * x), -1.0), 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _rot_to_rpy(R):
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    return roll, pitch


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
        keep = geom_side[con.geom[:nc].max(axis=1)] >= 0
        idx = np.flatnonzero(keep)
        pts = con.pos[idx].copy()
        frc = np.zeros((len(idx), 3))
        for j, i in enumerate(idx):
            mujoco.mj_contactForce(m, d, int(i), f6)
            # contact frame rows: normal, tangent 1, tangent 2; the force acts
            # on geom2 (the robot's foot sphere: floor is geom1? check order)
            fr = con.frame[i].reshape(3, 3)
            fw = fr.T @ f6[:3]
            # make it the force on the robot (normal force pushes up)
            if fw[2] < 0.0:
                fw = -fw
            frc[j] = fw
    loaded = frc[:, 2] > 1.0 if len(frc) else np.zeros(0, bool)
    lp = pts[loaded]
    if len(lp):
        h = convex_hull_xy(lp)
        poly = np.c_[lp[h, :2], np.zeros(len(h))]
    else:
        poly = np.zeros((0, 3))
    return (pts, frc), poly


def run_walk(steps: int = 20, step_length: float = 0.25, step_time: float = 0.96,
             hip_actuator: HipActuator | None = None, seed: int = 0,
             progress: Callable[[float], None] | None = None,
             log: Callable[[dict], None] | None = None,
             params: gt.GaitParams | None = None,
             gains: BalanceGains | None = None) -> WalkResult:
    """Plan, solve the IK and simulate a straight walk; return a WalkResult.

    ``seed`` seeds a tiny (1e-4 rad) perturbation of the initial joint angles
    (seed 0: none), so the run is a pure function of its arguments.
    ``progress(fraction)`` is called every simulated 0.1 s; ``log(signals)``
    every physics step with a small dict (t, hip theta/demand/torque, foot
    forces).  A KeyboardInterrupt during the simulation loop stops it and
    returns what ran (``interrupted=True``); one during planning propagates.
    """
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    hip = hip_actuator if hip_actuator is not None else ServoHipActuator()
    gains = gains if gains is not None else balance_gains_for(hip)
    if params is None:
        params = gt.GaitParams(steps=steps, step_length=step_length, step_time=step_time)
    robot = rb.load_robot()
    m = robot.mj_model
    d = mujoco.MjData(m)
    plan, ikres, info = ikm.solve_gait(robot, params)
    omega = float(np.sqrt(gt.G / info["com_height"]))

    # ---- joint references at 1 kHz (cubic spline through the IK samples)
    n = int(round(plan.t[-1] / DT)) + 1
    t_sim = np.arange(n) * DT
    servo_q = np.array([robot.joint_qpos(j) for j in SERVO_JOINTS])
    servo_act = np.array([robot.actuator_id(f"{j}_servo") for j in SERVO_JOINTS])
    kp = m.actuator_gainprm[servo_act, 0]
    kv = -m.actuator_biasprm[servo_act, 2]
    hip_q = np.array([robot.joint_qpos(HIP_JOINTS[s]) for s in rb.SIDES])
    hip_v = np.array([robot.joint_qvel(HIP_JOINTS[s]) for s in rb.SIDES])
    hip_act = np.array([robot.actuator_id(f"{HIP_JOINTS[s]}_motor") for s in rb.SIDES])
    cols = np.concatenate([servo_q, hip_q])
    spl = CubicSpline(plan.t, ikres.qpos[:, cols], axis=0)
    qref = spl(t_sim)
    qdref = spl(t_sim, 1)
    ctrl_ff = qref[:, :len(servo_q)] + (kv / kp) * qdref[:, :len(servo_q)]
    hip_dem, hip_dem_v = qref[:, len(servo_q):], qdref[:, len(servo_q):]
    hip_dem_a = spl(t_sim, 2)[:, len(servo_q):]
    # the hip torque the planned motion needs (inverse dynamics of the plan):
    # a load-aware feed-forward, computed only for hips that use it
    hip_tau_ff = np.zeros((n, 2))
    if getattr(hip, "uses_torque_feedforward", False):
        tau_plan = ikm.planned_joint_torques(robot, ikres.q, params.dt, plan.contact,
                                             [HIP_JOINTS[s] for s in rb.SIDES])
        hip_tau_ff = np.stack([np.interp(t_sim, plan.t, tau_plan[:, i]) for i in range(2)], 1)

    # ---- plan signals at 1 kHz for the feedback
    def interp(a):
        return np.interp(t_sim, plan.t, a)
    roll_ref, pitch_ref = _rot_to_rpy(plan.pelvis_rot)
    roll_ref, pitch_ref = interp(roll_ref), interp(pitch_ref)
    com_ref = np.stack([interp(ikres.com[:, 0]), interp(ikres.com[:, 1])], axis=1)
    comv_ref = np.gradient(com_ref, DT, axis=0)
    xi_ref = com_ref + comv_ref / omega
    zmp_ref = np.stack([interp(plan.zmp_ref[:, 0]), interp(plan.zmp_ref[:, 1])], axis=1)
    on_ground = np.stack([interp(plan.contact[s].astype(float)) > 0.5 for s in rb.SIDES], 1)
    heel_up = np.stack([interp(plan.foot_pitch[s]) > 1e-4 for s in rb.SIDES], 1)
    support = on_ground & ~heel_up            # stance: heel contact .. heel rise
    fb_w = on_ground.astype(float)
    sw_w = (~on_ground).astype(float) * gains.swing_att
    # support-relative CoM error: the plan's world frame is shifted by the
    # (weighted) drift of the supporting soles from their planned positions
    wsup = on_ground.astype(float)
    wsup /= np.maximum(wsup.sum(axis=1, keepdims=True), 1.0)
    foot_plan = np.stack([np.stack([interp(plan.foot_pos[s][:, i]) for i in range(2)], 1)
                          for s in rb.SIDES], 1)          # (n, 2 feet, xy)
    sole_sid = [robot.site_id(rb.SOLE_SITES[s]) for s in rb.SIDES]
    drift = np.zeros(2)
    a_drift = DT / max(gains.drift_tau, DT) if gains.foot_relative else 0.0
    fade = np.clip(t_sim / gains.fade_in, 0.0, 1.0)

    idx = {j: i for i, j in enumerate(SERVO_JOINTS)}
    ank_p = np.array([idx[f"{s}_ankle_pitch"] for s in rb.SIDES])
    ank_r = np.array([idx[f"{s}_ankle_roll"] for s in rb.SIDES])
    hip_r = np.array([idx[f"{s}_hip_roll"] for s in rb.SIDES])
    knee_q = np.array([robot.joint_qpos(f"{s}_knee") for s in rb.SIDES])

    # geom -> foot side (0 left, 1 right, -1 other)
    geom_side = np.full(m.ngeom, -1)
    for g in range(m.ngeom):
        name = m.body(m.geom_bodyid[g]).name
        if name.startswith("left_foot") or name.startswith("left_toe"):
            geom_side[g] = 0
        elif name.startswith("right_foot") or name.startswith("right_toe"):
            geom_side[g] = 1
    trunk_id = robot.body_id("trunk")
    pelvis_id = robot.body_id(rb.PELVIS_BODY)
    pyr = np.arange(4)   # pyramidal cone, condim 3: 4 rows per contact

    # ---- initial state
    mujoco.mj_resetData(m, d)
    d.qpos[:] = ikres.qpos[0]
    if seed:
        rng = np.random.default_rng(seed)
        d.qpos[7:] += rng.normal(scale=1e-4, size=m.nq - 7)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    hip.reset()

    # ---- records
    rec_q = np.zeros((n, m.nq))
    rec_hd = np.zeros((n, 2))
    rec_ha = np.zeros((n, 2))
    rec_ht = np.zeros((n, 2))
    rec_f = np.zeros((n, 2))
    rec_zmp = np.full((n, 2), np.nan)
    rec_com = np.zeros((n, 3))
    c_every = max(int(round(CONTACT_PERIOD / DT)), 1)
    c_t, c_list, c_poly = [], [], []
    f6 = np.zeros(6)
    fell, fall_k, interrupted = False, None, False
    qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl
    sub_com, sub_vel = d.subtree_com[pelvis_id], d.subtree_linvel[pelvis_id]
    site_xpos = d.site_xpos
    g_att_p, g_att_d = gains.att_kp, gains.att_kd
    k_dcm = 1.0 + gains.dcm_k / omega
    zmax, a_ff = gains.zmp_max, gains.ank_ff
    a_z = DT / max(gains.zmp_tau, DT)
    ki, leak, imax = gains.zmp_ki, DT / gains.zmp_leak, gains.int_max
    hrs = gains.hip_roll_share
    leg_att = gains.ankle_leg_att
    zf = np.zeros(2)          # filtered measured ZMP offset from the reference
    zf_ok = False
    ix = iy = 0.0             # integral ankle terms (pitch, roll) [rad]
    sides = rb.SIDES
    plan_time = time.perf_counter() - wall0
    k = 0
    try:
        for k in range(n):
            t = k * DT
            # -- measurements
            roll, pitch, _ = _quat_to_rpy(qpos[3:7])
            wx, wy = qvel[3], qvel[4]
            e_roll = roll - roll_ref[k]
            e_pitch = pitch - pitch_ref[k]
            if a_drift:
                ws = wsup[k]
                dr = (ws[0] * (site_xpos[sole_sid[0], :2] - foot_plan[k, 0])
                      + ws[1] * (site_xpos[sole_sid[1], :2] - foot_plan[k, 1]))
                drift += a_drift * (dr - drift)
            # DCM error (support relative) -> desired ZMP offset
            exx = sub_com[0] - drift[0] + sub_vel[0] / omega - xi_ref[k, 0]
            exy = sub_com[1] - drift[1] + sub_vel[1] / omega - xi_ref[k, 1]
            w = fade[k]
            pdx = min(max(k_dcm * exx, -zmax), zmax) * w
            pdy = min(max(k_dcm * exy, -zmax), zmax) * w
            # -- contact forces / measured ZMP (previous step's solution)
            nc = d.ncon
            ftot = 0.0
            if nc:
                con = d.contact
                fn = d.efc_force[con.efc_address[:nc, None] + pyr].sum(axis=1)
                gs = geom_side[con.geom[:nc].max(axis=1)]
                f0 = fn[gs == 0].sum()
                f1 = fn[gs == 1].sum()
                rec_f[k, 0], rec_f[k, 1] = f0, f1
                ftot = f0 + f1
                if ftot > 1.0:
                    zm = fn @ con.pos[:nc, :2] / ftot
                    rec_zmp[k] = zm
                    if ftot > 100.0:
                        if zf_ok:
                            zf += a_z * (zm - zmp_ref[k] - zf)
                        else:
                            zf[:] = zm - zmp_ref[k]
                            zf_ok = True
            # -- ZMP tracking integral (only while a flat foot supports)
            if ki and ftot > 100.0 and (support[k, 0] or support[k, 1]):
                ix += DT * ki * (pdx - zf[0]) - leak * ix
                iy += DT * ki * (pdy - zf[1]) - leak * iy
                ix = min(max(ix, -imax), imax)
                iy = min(max(iy, -imax), imax)
            else:
                ix -= leak * ix
                iy -= leak * iy
            # -- ankle commands (dorsiflexion positive; ZMP forward needs
            #    plantar flexion, ZMP left needs negative ankle roll)
            if leg_att:     # per leg: pelvis attitude less the hip's deflection
                hq, hv = qpos[hip_q], qvel[hip_v]
                ep = e_pitch - leg_att * (hq - hip_dem[k])
                ev = wy - leg_att * (hv - hip_dem_v[k])
            else:
                ep, ev = e_pitch, wy
            u_pitch = -(g_att_p * ep + g_att_d * ev) * w - a_ff * pdx - ix
            u_roll = (g_att_p * e_roll + g_att_d * wx) * w - a_ff * pdy - iy
            c = ctrl_ff[k].copy()
            fw = fb_w[k]
            sw = sw_w[k] * w
            c[ank_p] += fw * u_pitch + sw * e_pitch
            c[ank_r] += fw * u_roll * (1.0 - hrs) - sw * e_roll
            if hrs:
                c[hip_r] += fw * u_roll * hrs
            ctrl[servo_act] = c
            # -- hip pitch actuator
            for i, s in enumerate(sides):
                th, om = qpos[hip_q[i]], qvel[hip_v[i]]
                tau = hip.torque(s, t, th, om, hip_dem[k, i], hip_dem_v[k, i], DT,
                                 hip_dem_a[k, i], hip_tau_ff[k, i])
                ctrl[hip_act[i]] = tau
                rec_ha[k, i] = th
                rec_ht[k, i] = tau
            rec_hd[k] = hip_dem[k]
            rec_q[k] = qpos
            rec_com[k] = sub_com
            if k % c_every == 0:
                cf, poly = _contact_frame(m, d, geom_side, f6)
                c_t.append(t)
                c_list.append(cf)
                c_poly.append(poly)
            if log is not None:
                log({"t": t, "hip_theta": rec_ha[k].copy(), "hip_demand": rec_hd[k].copy(),
                     "hip_torque": rec_ht[k].copy(), "foot_force": rec_f[k].copy()})
            mujoco.mj_step(m, d)
            if k % 10 == 0:
                tilt = np.arccos(min(max(d.xmat[trunk_id][8], -1.0), 1.0))
                if qpos[2] < FALL_PELVIS_Z or tilt > FALL_TILT or not np.isfinite(qpos[2]):
                    fell, fall_k = True, k
                    break
                if progress is not None and k % 100 == 0:
                    progress(k / (n - 1))
    except KeyboardInterrupt:
        interrupted = True
    if interrupted:
        n_done = k               # row k may be incomplete
        c_keep = sum(1 for tc in c_t if tc < n_done * DT - 1e-12)
        c_t, c_list, c_poly = c_t[:c_keep], c_list[:c_keep], c_poly[:c_keep]
    else:
        n_done = (fall_k + 1) if fell else n
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    t_end = n_done * DT
    sl = slice(0, n_done)
    # ---- figures
    steps_completed = sum(1 for st in plan.footsteps if st.t_land + params.double_support <= t_end)
    com0 = rec_com[0, 0]
    distance = float(rec_com[max(n_done - 1, 0), 0] - com0)
    walking = (t_sim[sl] >= params.start_time)
    err = np.rad2deg(rec_hd[sl] - rec_ha[sl])[walking]
    hip_max = {s: float(np.abs(err[:, i]).max()) if len(err) else 0.0 for i, s in enumerate(sides)}
    hip_rms = {s: float(np.sqrt(np.mean(err[:, i] ** 2))) if len(err) else 0.0
               for i, s in enumerate(sides)}
    knees = np.rad2deg(rec_q[sl][:, knee_q])
    kst = float(np.max(np.where(support[sl], knees, -np.inf))) if n_done else 0.0
    kall = float(np.max(np.where(on_ground[sl], knees, -np.inf))) if n_done else 0.0
    if progress is not None and not interrupted:
        progress(1.0)
    return WalkResult(
        fell=fell, fall_time_s=(fall_k * DT if fell else None),
        steps_planned=params.steps, steps_completed=steps_completed,
        distance_m=distance, sim_time_s=t_end, wall_time_s=wall, plan_time_s=plan_time,
        realtime_factor=t_end / wall,
        hip_pitch_max_err_deg=hip_max, hip_pitch_rms_err_deg=hip_rms,
        knee_stance_max_flexion_deg=kst, knee_max_flexion_incl_toe_off_deg=kall,
        ik_max_pos_residual_m=ikres.max_pos_residual,
        ik_max_rot_residual_rad=ikres.max_rot_residual, total_mass_kg=robot.total_mass,
        time=t_sim[sl].copy(), qpos=rec_q[sl], hip_demand=rec_hd[sl], hip_actual=rec_ha[sl],
        hip_torque=rec_ht[sl], foot_force=rec_f[sl], zmp=rec_zmp[sl],
        zmp_ref=zmp_ref[sl], com=rec_com[sl], com_ref=com_ref[sl],
        score_start_s=float(params.start_time), interrupted=interrupted,
        t_contacts=np.array(c_t), contacts=c_list, support_polygon=c_poly,
        process_time_s=cpu)
