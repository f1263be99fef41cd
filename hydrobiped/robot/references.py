"""The walk's reference signals at the physics rate, computed before the run.

:func:`walk_references` turns a gait plan and its IK solution into 1 kHz
arrays (:class:`WalkRefs`): the servo set-points' feed-forward (cubic spline
through the IK samples, ``q_ref + (kv / kp) qd_ref``), the hip-pitch demand
(angle, rate, acceleration, and the plan's inverse-dynamics torque for hips
that use it), and the stabiliser's plan signals (pelvis roll / pitch, the
DCM ``xi_ref = c + c'/omega``, ZMP, support phases, the soles' planned
positions and the feedback weights).  :meth:`WalkRefs.step_arrays` adds the
per-step records and packs everything for the compiled step.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from hydrobiped.robot.spline import CubicSpline

from hydrobiped.robot import gait as gt
from hydrobiped.robot import ik as ikm
from hydrobiped.robot import model as rb

__all__ = ["WalkRefs", "StepArrays", "walk_references", "SERVO_JOINTS", "HIP_JOINTS"]

SERVO_JOINTS = tuple(f"{s}_{j}" for s in rb.SIDES
                     for j in ("hip_yaw", "hip_roll", "knee", "ankle_pitch", "ankle_roll")) \
    + rb.WAIST_JOINTS
HIP_JOINTS = {"left": "left_hip_pitch", "right": "right_hip_pitch"}

# what the compiled step reads (references) and writes (records), one row per step
StepArrays = namedtuple("StepArrays", (
    "roll", "pitch", "xi", "zmp", "wsup", "foot", "fade", "fb_w", "sw_w", "support", "hip",
    "ctrl_ff", "rec_f", "zmp_meas", "rec_ha", "rec_q", "rec_com"))


@dataclass
class WalkRefs:
    t: np.ndarray            # (n,) s
    ctrl_ff: np.ndarray      # (n, 12) servo set-points (SERVO_JOINTS order)
    hip: np.ndarray          # (n, 2, 4) hip demand: angle, rate, acceleration, torque ff
    roll: np.ndarray         # (n,) rad, planned pelvis roll
    pitch: np.ndarray        # (n,) rad
    com: np.ndarray          # (n, 2) m, planned CoM
    xi: np.ndarray           # (n, 2) m, planned DCM
    zmp: np.ndarray          # (n, 2) m, planned ZMP
    on_ground: np.ndarray    # (n, 2) bool
    support: np.ndarray      # (n, 2) bool, flat stance (heel contact .. heel rise)
    wsup: np.ndarray         # (n, 2) weights of the supporting soles
    foot: np.ndarray         # (n, 2, 2) planned sole xy
    fade: np.ndarray         # (n,) feedback fade-in
    fb_w: np.ndarray         # (n, 2) stance weight of each ankle's feedback
    sw_w: np.ndarray         # (n, 2) swing-ankle attitude cancellation weight

    def step_arrays(self, nq: int) -> StepArrays:
        """References and fresh records for :func:`~hydrobiped.robot.balance.balance_step`."""
        n = self.t.size
        return StepArrays(self.roll, self.pitch, self.xi, self.zmp, self.wsup, self.foot,
                          self.fade, self.fb_w, self.sw_w, self.support, self.hip,
                          self.ctrl_ff, np.zeros((n, 2)), np.full((n, 2), np.nan),
                          np.zeros((n, 2)), np.zeros((n, nq)), np.zeros((n, 3)))


def _joint_refs(robot, plan, ikres, t_sim, need_tau: bool, params):
    """(servo set-point feed-forward (n, 12), hip demand (n, 2, 4))."""
    m = robot.mj_model
    servo_q = np.array([robot.joint_qpos(j) for j in SERVO_JOINTS])
    servo_act = np.array([robot.actuator_id(f"{j}_servo") for j in SERVO_JOINTS])
    kp = m.actuator_gainprm[servo_act, 0]
    kv = -m.actuator_biasprm[servo_act, 2]
    hip_q = np.array([robot.joint_qpos(HIP_JOINTS[s]) for s in rb.SIDES])
    ns = len(servo_q)
    spl = CubicSpline(plan.t, ikres.qpos[:, np.concatenate([servo_q, hip_q])], axis=0)
    qref, qdref = spl(t_sim), spl(t_sim, 1)
    ctrl_ff = qref[:, :ns] + (kv / kp) * qdref[:, :ns]
    hip = np.zeros((t_sim.size, 2, 4))
    hip[:, :, 0], hip[:, :, 1] = qref[:, ns:], qdref[:, ns:]
    hip[:, :, 2] = spl(t_sim, 2)[:, ns:]
    if need_tau:      # the plan's inverse-dynamics hip torque: a load-aware feed-forward
        tau = ikm.planned_joint_torques(robot, ikres.q, params.dt, plan.contact,
                                        [HIP_JOINTS[s] for s in rb.SIDES])
        hip[:, :, 3] = np.stack([np.interp(t_sim, plan.t, tau[:, i]) for i in range(2)], 1)
    return np.ascontiguousarray(ctrl_ff), hip


def walk_references(robot, plan, ikres, info, params, gains, dt: float,
                    need_tau: bool = False) -> WalkRefs:
    """The 1 kHz references of a planned walk (see the module docstring)."""
    omega = float(np.sqrt(gt.G / info["com_height"]))
    n = int(round(plan.t[-1] / dt)) + 1
    t_sim = np.arange(n) * dt
    ctrl_ff, hip = _joint_refs(robot, plan, ikres, t_sim, need_tau, params)

    def interp(a):
        return np.interp(t_sim, plan.t, a)
    roll_ref, pitch_ref = _rot_to_rpy(plan.pelvis_rot)
    com_ref = np.stack([interp(ikres.com[:, 0]), interp(ikres.com[:, 1])], axis=1)
    xi_ref = com_ref + np.gradient(com_ref, dt, axis=0) / omega
    zmp_ref = np.stack([interp(plan.zmp_ref[:, 0]), interp(plan.zmp_ref[:, 1])], axis=1)
    on_ground = np.stack([interp(plan.contact[s].astype(float)) > 0.5 for s in rb.SIDES], 1)
    heel_up = np.stack([interp(plan.foot_pitch[s]) > 1e-4 for s in rb.SIDES], 1)
    # support-relative CoM error: the plan's world frame is shifted by the
    # (weighted) drift of the supporting soles from their planned positions
    wsup = on_ground.astype(float)
    wsup /= np.maximum(wsup.sum(axis=1, keepdims=True), 1.0)
    foot = np.stack([np.stack([interp(plan.foot_pos[s][:, i]) for i in range(2)], 1)
                     for s in rb.SIDES], 1)
    return WalkRefs(
        t=t_sim, ctrl_ff=ctrl_ff, hip=hip, roll=interp(roll_ref), pitch=interp(pitch_ref),
        com=com_ref, xi=xi_ref, zmp=zmp_ref, on_ground=on_ground,
        support=on_ground & ~heel_up, wsup=wsup, foot=np.ascontiguousarray(foot),
        fade=np.clip(t_sim / gains.fade_in, 0.0, 1.0), fb_w=on_ground.astype(float),
        sw_w=(~on_ground).astype(float) * gains.swing_att)


def _rot_to_rpy(R):
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    return roll, pitch
