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

Balance feedback (all gains below in ``BalanceGains``):

* body attitude: pelvis roll / pitch error (measured vs planned) and the
  pelvis angular rate, PD -> stance ankle roll / pitch set-points (rotates
  the body back over the feet) and a share to the stance hip roll;
* CoM feedback: horizontal CoM position / velocity error w.r.t. the plan,
  PD -> stance ankle pitch / roll (moves the ZMP to push the CoM back);
* feedback is applied to the feet that are planned to be on the ground
  (both in double support) and faded in over the first 0.5 s.

Fall detection: pelvis origin below 0.55 m (nominal 0.88 m) or trunk tilted
more than 35 deg from vertical (checked every 10 ms); the run stops there.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline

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
               theta_demand: float, omega_demand: float, dt: float) -> float: ...


@dataclass
class ServoHipActuator:
    """Electric position servo on the hip pitch: PD with a torque limit."""

    kp: float = 4000.0      # Nm/rad
    kd: float = 60.0        # Nm s/rad
    tau_max: float = 300.0  # Nm

    def reset(self) -> None:
        pass

    def torque(self, side, t, theta, omega, theta_demand, omega_demand, dt):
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

    def torque(self, side, t, theta, omega, theta_demand, omega_demand, dt):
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
    # defaults: found by a small random search after the preview-control
    # fix (gait.preview_gains); they walk 4, 8 and 20 steps of 0.25 m with
    # the stiff servo hips but are NOT robust (0.2 m steps and the lagging
    # weak hip fall), see the report / tests marked xfail.
    att_kp: float = 0.5      # rad ankle per rad pelvis tilt
    att_kd: float = 0.2      # rad ankle per rad/s pelvis rate
    com_kp: float = 0.0      # rad ankle per m CoM error
    com_kd: float = 0.1      # rad ankle per m/s CoM velocity error
    hip_roll_share: float = 0.0  # fraction of the roll correction on the hip roll
    fade_in: float = 0.5     # s
    # foot damping control (stance foot flat phase, single support):
    # d(offset)/dt = cop_gain * (CoP - CoP_desired) - offset / cop_leak
    cop_gain: float = 0.0    # rad/s per m
    cop_leak: float = 0.3    # s
    dcm_gain: float = 1.0    # desired CoP shift per m of CoM error (+ per m/s * dcm_tau)
    dcm_tau: float = 0.29    # s, sqrt(zc / g)
    cop_max: float = 0.15    # rad, offset limit
    foot_relative: bool = True   # CoM error relative to the supporting feet
    drift_tau: float = 0.05      # s, low-pass of the support-foot drift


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

    def summary(self) -> dict:
        keys = ("fell", "fall_time_s", "steps_planned", "steps_completed",
                "distance_m", "sim_time_s", "wall_time_s", "plan_time_s",
                "realtime_factor", "hip_pitch_max_err_deg", "hip_pitch_rms_err_deg",
                "knee_stance_max_flexion_deg", "knee_max_flexion_incl_toe_off_deg",
                "ik_max_pos_residual_m", "ik_max_rot_residual_rad", "total_mass_kg")
        return {k: getattr(self, k) for k in keys}


def _quat_to_rpy(q):
    """wxyz -> roll, pitch, yaw (rad), ZYX convention."""
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _rot_to_rpy(R):
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    return roll, pitch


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
    forces).
    """
    wall0 = time.perf_counter()
    hip = hip_actuator if hip_actuator is not None else ServoHipActuator()
    gains = gains if gains is not None else BalanceGains()
    if params is None:
        params = gt.GaitParams(steps=steps, step_length=step_length, step_time=step_time)
    robot = rb.load_robot()
    m = robot.mj_model
    d = mujoco.MjData(m)
    plan, ikres, _info = ikm.solve_gait(robot, params)

    # ---- joint references at 1 kHz (cubic spline through the IK samples)
    n = int(round(plan.t[-1] / DT)) + 1
    t_sim = np.arange(n) * DT
    servo_q = np.array([robot.joint_qpos(j) for j in SERVO_JOINTS])
    servo_v = np.array([robot.joint_qvel(j) for j in SERVO_JOINTS])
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

    # ---- plan signals at 1 kHz for the feedback
    def interp(a):
        return np.interp(t_sim, plan.t, a)
    roll_ref, pitch_ref = _rot_to_rpy(plan.pelvis_rot)
    roll_ref, pitch_ref = interp(roll_ref), interp(pitch_ref)
    com_ref = np.stack([interp(ikres.com[:, 0]), interp(ikres.com[:, 1])], axis=1)
    comv_ref = np.gradient(com_ref, DT, axis=0)
    zmp_ref = np.stack([interp(plan.zmp_ref[:, 0]), interp(plan.zmp_ref[:, 1])], axis=1)
    on_ground = np.stack([interp(plan.contact[s].astype(float)) > 0.5 for s in rb.SIDES], 1)
    heel_up = np.stack([interp(plan.foot_pitch[s]) > 1e-4 for s in rb.SIDES], 1)
    support = on_ground & ~heel_up            # stance: heel contact .. heel rise
    fb_w = on_ground.astype(float)
    # support-relative CoM error: the plan's world frame is shifted by the
    # (weighted) drift of the supporting soles from their planned positions
    # (feet land short / slip), so the feedback servos the CoM relative to
    # the feet, not to an absolute position the feet no longer match.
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
        b = m.geom_bodyid[g]
        name = m.body(b).name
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
    fell, fall_k = False, None
    qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl
    g_att_p, g_att_d = gains.att_kp, gains.att_kd
    sides = rb.SIDES
    plan_time = time.perf_counter() - wall0
    off_p = np.zeros(2)      # foot damping offsets (ankle pitch / roll) [rad]
    off_r = np.zeros(2)
    cop_on = gains.cop_gain > 0.0
    k = 0
    for k in range(n):
        t = k * DT
        # -- measurements
        roll, pitch, _ = _quat_to_rpy(qpos[3:7])
        wx, wy = qvel[3], qvel[4]
        com = d.subtree_com[pelvis_id]
        e_roll = roll - roll_ref[k]
        e_pitch = pitch - pitch_ref[k]
        if a_drift:
            ws = wsup[k]
            sp = d.site_xpos
            dr = (ws[0] * (sp[sole_sid[0], :2] - foot_plan[k, 0])
                  + ws[1] * (sp[sole_sid[1], :2] - foot_plan[k, 1]))
            drift += a_drift * (dr - drift)
        ex = com[0] - com_ref[k, 0] - drift[0]
        ey = com[1] - com_ref[k, 1] - drift[1]
        evx = d.subtree_linvel[pelvis_id][0] - comv_ref[k, 0] if gains.com_kd else 0.0
        evy = d.subtree_linvel[pelvis_id][1] - comv_ref[k, 1] if gains.com_kd else 0.0
        # -- feedback (ankle dorsiflexion positive tilts the shank forward)
        u_pitch = -(g_att_p * e_pitch + g_att_d * wy
                    + gains.com_kp * ex + gains.com_kd * evx)
        u_roll = (g_att_p * e_roll + g_att_d * wx
                  + gains.com_kp * (-ey) + gains.com_kd * (-evy))
        w = fb_w[k] * fade[k]
        c = ctrl_ff[k].copy()
        c[ank_p] += w * u_pitch + off_p
        c[ank_r] += off_r
        c[ank_r] += w * u_roll * (1.0 - gains.hip_roll_share)
        c[hip_r] += w * u_roll * gains.hip_roll_share
        ctrl[servo_act] = c
        # -- hip pitch actuator
        for i, s in enumerate(sides):
            th, om = qpos[hip_q[i]], qvel[hip_v[i]]
            tau = hip.torque(s, t, th, om, hip_dem[k, i], hip_dem_v[k, i], DT)
            ctrl[hip_act[i]] = tau
            rec_ha[k, i] = th
            rec_ht[k, i] = tau
        rec_hd[k] = hip_dem[k]
        rec_q[k] = qpos
        rec_com[k] = com
        # -- contact forces / ZMP (from the previous step's solution)
        nc = d.ncon
        if nc:
            con = d.contact
            adr = con.efc_address[:nc]
            fn = d.efc_force[adr[:, None] + pyr].sum(axis=1)
            gs = geom_side[con.geom[:nc].max(axis=1)]
            rec_f[k, 0] = fn[gs == 0].sum()
            rec_f[k, 1] = fn[gs == 1].sum()
            ftot = fn.sum()
            if ftot > 1.0:
                rec_zmp[k] = fn @ con.pos[:nc, :2] / ftot
            if cop_on:
                # foot damping control on the single-support stance foot
                sup = support[k]
                vx = d.subtree_linvel[pelvis_id][0] - comv_ref[k, 0]
                vy = d.subtree_linvel[pelvis_id][1] - comv_ref[k, 1]
                pdx = zmp_ref[k, 0] + gains.dcm_gain * (ex + gains.dcm_tau * vx)
                pdy = zmp_ref[k, 1] + gains.dcm_gain * (ey + gains.dcm_tau * vy)
                for i in (0, 1):
                    fi = rec_f[k, i]
                    if sup[i] and not sup[1 - i] and fi > 100.0:
                        mi = gs == i
                        cx = fn[mi] @ con.pos[:nc, 0][mi] / fi
                        cy = fn[mi] @ con.pos[:nc, 1][mi] / fi
                        off_p[i] += DT * (gains.cop_gain * (cx - pdx) - off_p[i] / gains.cop_leak)
                        off_r[i] += DT * (gains.cop_gain * (cy - pdy) - off_r[i] / gains.cop_leak)
                    else:
                        off_p[i] -= DT * off_p[i] / gains.cop_leak
                        off_r[i] -= DT * off_r[i] / gains.cop_leak
                np.clip(off_p, -gains.cop_max, gains.cop_max, out=off_p)
                np.clip(off_r, -gains.cop_max, gains.cop_max, out=off_r)
        if log is not None:
            log({"t": t, "hip_theta": rec_ha[k].copy(), "hip_demand": rec_hd[k].copy(),
                 "hip_torque": rec_ht[k].copy(), "foot_force": rec_f[k].copy()})
        mujoco.mj_step(m, d)
        if k % 10 == 0:
            tilt = np.arccos(np.clip(d.xmat[trunk_id][8], -1.0, 1.0))
            if qpos[2] < FALL_PELVIS_Z or tilt > FALL_TILT or not np.isfinite(qpos[2]):
                fell, fall_k = True, k
                break
            if progress is not None and k % 100 == 0:
                progress(k / (n - 1))
    n_done = (fall_k + 1) if fell else n
    wall = time.perf_counter() - wall0
    t_end = n_done * DT
    sl = slice(0, n_done)
    # ---- figures
    steps_completed = sum(1 for st in plan.footsteps if st.t_land + params.double_support <= t_end)
    com0 = rec_com[0, 0]
    distance = float(rec_com[n_done - 1, 0] - com0)
    walking = (t_sim[sl] >= params.start_time)
    err = np.rad2deg(rec_hd[sl] - rec_ha[sl])[walking]
    hip_max = {s: float(np.abs(err[:, i]).max()) if len(err) else 0.0 for i, s in enumerate(sides)}
    hip_rms = {s: float(np.sqrt(np.mean(err[:, i] ** 2))) if len(err) else 0.0
               for i, s in enumerate(sides)}
    knees = np.rad2deg(rec_q[sl][:, knee_q])
    kst = float(np.max(np.where(support[sl], knees, -np.inf)))
    kall = float(np.max(np.where(on_ground[sl], knees, -np.inf)))
    if progress is not None:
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
        zmp_ref=zmp_ref[sl], com=rec_com[sl], com_ref=com_ref[sl])
