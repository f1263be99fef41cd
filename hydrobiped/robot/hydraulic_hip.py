"""Hydraulic hip-pitch actuator for the walking robot: the two hip joints
attached through :mod:`hydrobiped.attach` (issue 11).

``HydraulicHips`` describes each hip as a :class:`~hydrobiped.joints.spec.HydraulicJoint`
(circuit ``models/robot_hip.toml`` in prescribed-motion mode, its own sensor
model and controller: baseline / proposed / improved, the same classes as on
the bench) and attaches both to the walk's MuJoCo model with the same
:class:`~hydrobiped.attach.Attachment` a user's model gets from
``hydrobiped.attach(m, {...})``, so the robot and a user's model run the same
compiled step (:func:`hydrobiped.joints.kernel.step_joint`).  The walk does
not install the process-global ``mjcb_control``: it drives its own loop and
calls the attachment's step before each ``mj_step`` (:meth:`HydraulicHips.step`,
or :meth:`HydraulicHips.torque` per hip for the generic actuator protocol),
which sees exactly the state the callback would see.

The bench's four-bar is mounted at the hip with

    theta_linkage = hip_pitch - offset        (offset documented below)

so hip flexion (positive hip pitch, thigh forward) is positive linkage theta
(cylinder retracting).  Every physics step (1 ms) the kernel

1. puts MuJoCo's joint angle and rate into the circuit as the prescribed
   motion over the step,
2. reads the sensors (pressures, joint angle; never the poppet),
3. lets the controller choose pump speed and valve openings,
4. advances the circuit by dt,
5. returns ``tau = F * dx/dtheta`` (F the cylinder force at the end of the
   step, dx/dtheta the four-bar lever arm at the circuit's joint angle);
   MuJoCo applies it over the next step.

``reset()`` rebuilds all state (circuits, sensor noise streams, controllers,
logs): two runs in one process give identical results.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from hydrobiped.joints.attach import Attachment
from hydrobiped.control.controllers import load_controller_params
from hydrobiped.joints.kernel import F_SUB_DT, LOG_COLUMNS, in_range, step_joint, step_joints_fed
from hydrobiped.joints.spec import HydraulicJoint, resolve
from hydrobiped.hydraulics.linkage import kinematics
from hydrobiped.params import Model, load_model, models_dir
from hydrobiped.runlog import JointLog

__all__ = ["HydraulicHips", "robot_hip_model_path", "HIP_OFFSET_RAD",
           "load_robot_controller_params", "robot_controller_path", "HIP_JOINTS"]

HIP_JOINTS = {"left": "left_hip_pitch", "right": "right_hip_pitch"}

# hip pitch at linkage theta = 0 (rad). 0: the bench's neutral pose is the
# standing hip; the walking range (about -20..+30 deg) sits inside the
# four-bar's -60..+45 deg working range with margin on both sides.
HIP_OFFSET_RAD = 0.0


def robot_hip_model_path() -> Path:
    return models_dir() / "robot_hip.toml"


def robot_controller_path() -> Path:
    return models_dir() / "controller_robot.toml"


def load_robot_controller_params(path=None):
    """Controller gains for the robot's hips (default models/controller_robot.toml;
    the bench's models/controller.toml when that file does not exist)."""
    if path is None:
        path = robot_controller_path()
        if not path.exists():
            path = None
    return load_controller_params(path)


class HydraulicHips:
    """Two hydraulic hip-pitch joints (``"left"``, ``"right"``).

    ``HydraulicHips(controller="proposed", model=None, controller_model=None,
    seed=0, n_steps=None)``: ``model`` is the plant's circuit (default
    ``models/robot_hip.toml``), ``controller_model`` the controller's own
    copy (default: the same), ``n_steps`` preallocates the logs.  The hip on
    side i has sensor seed ``2 seed + i``.  :meth:`bind` attaches the hips
    to the walk's MuJoCo model (done by the walk); used before that, the
    hips bind themselves to the robot's MJCF.
    """

    SIDES = ("left", "right")
    # the walk's balance controller with these hips (hydrobiped.robot.walk.BalanceGains
    # fields): the ankles' pitch PD on the stance leg's attitude, not through
    # the compliant hip (docs/control.md, "The robot's hips")
    balance_overrides = (("ankle_leg_att", 1.0),)
    # the plan asks these hips for no more hip-pitch acceleration than
    # models/robot.toml [hydraulic_hip] allows (robot.walk.gait_for_hips)
    drive_limited = True

    def __init__(self, controller: str = "proposed", model: Model | None = None,
                 controller_model: Model | None = None, seed: int = 0,
                 controller_params=None, n_steps: int | None = None,
                 offset: float = HIP_OFFSET_RAD):
        self.controller_name = controller
        self.model = model if model is not None else load_model(robot_hip_model_path())
        self.cmodel = controller_model if controller_model is not None else self.model
        self.cparams = controller_params if controller_params is not None \
            else load_robot_controller_params()
        self.seed = int(seed)
        self.offset = float(offset)
        self.n_alloc = int(n_steps or 0)
        self.att: Attachment | None = None
        self.k = {side: 0 for side in self.SIDES}

    @property
    def uses_torque_feedforward(self) -> bool:
        """Whether the controllers take the plan's hip torque (the walk then
        computes it by inverse dynamics of the plan)."""
        return self.cparams.feedback.torque_feedforward > 0.5

    def joint_specs(self) -> dict[str, HydraulicJoint]:
        """The two hips as the attach API's joint descriptions."""
        return {HIP_JOINTS[s]: HydraulicJoint(
            circuit=self.model, controller=self.controller_name, gains=self.cparams,
            controller_model=self.cmodel, offset=self.offset, sign=1.0, seed=self.seed * 2 + i)
            for i, s in enumerate(self.SIDES)}

    # ------------------------------------------------------------------ state
    def bind(self, m: mujoco.MjModel) -> None:
        """Attach both hips to ``m`` (no ``mjcb_control``: the caller steps
        them) and reset them."""
        joints = [resolve(m, name, spec) for name, spec in self.joint_specs().items()]
        self.att = Attachment(m, joints, max(self.n_alloc, 16))
        self.reset()

    def reset(self) -> None:
        if self.att is not None:
            self.att.reset()
            self.att.DEM[:] = 0.0
        self.k = {side: 0 for side in self.SIDES}
        self._fed = None       # step()'s bound arguments (rebuilt on first use)

    def _bound(self) -> Attachment:
        if self.att is None:
            from hydrobiped.robot.model import SCENE_PATH
            self.bind(mujoco.MjModel.from_xml_path(str(SCENE_PATH)))
        return self.att

    @property
    def g(self) -> np.ndarray:
        """The packed four-bar of the hips."""
        return self._bound().G[0]

    # ------------------------------------------------------------- actuator
    def torque(self, side: str, t: float, theta: float, omega: float,
               theta_demand: float, omega_demand: float, dt: float,
               alpha_demand: float = 0.0, torque_ff: float = 0.0) -> float:
        """One physics step of one hip (the walk's generic actuator protocol)."""
        att = self._bound()
        i = self.SIDES.index(side)
        if dt != att.JF[i, F_SUB_DT]:
            raise ValueError(f"hip {side}: dt {dt:g} s is not the model's timestep "
                             f"{att.JF[i, F_SUB_DT]:g} s")
        k = self.k[side]
        self._room(k)
        self.k[side] = k + 1
        if not in_range(i, theta, att.JF):
            raise att._range_error_at(i, theta, t)
        if att._noisy:
            att._refill_noise()
        d = att.DEM[i]
        d[0], d[1], d[2], d[3] = theta_demand, omega_demand, alpha_demand, torque_ff
        return step_joint(i, theta, omega, t, att.JI, att.JF, att.DEM, att.Z, att.U, att.ACC,
                          att.P, att.G, att.CP, att.CS, att.CG, att.PP, att.SQ, att.NB, att.NI,
                          att.OUT, att.LOG, k)

    def step(self, d: mujoco.MjData, t: float, demand: np.ndarray) -> None:
        """One physics step of both hips at once from ``d``'s state, torques
        written to ``d.ctrl``; ``demand`` (2, 4): per hip angle, rate,
        acceleration, torque feed-forward.  The same arithmetic as two
        :meth:`torque` calls (one compiled call, :func:`step_joints_fed`,
        with the arguments bound once per run)."""
        att = self.att
        k = self.k["left"]
        self.k["left"] = self.k["right"] = k + 1
        fed = self._fed
        if (fed is None or fed[0] is not d or k >= att.LOG.shape[1]
                or fed[2][-1] is not att.LOG):      # the bound arrays end with the log
            fed = self._bind_step(d, k)
        bad = step_joints_fed(*fed[1], t, demand, *fed[2], k, *fed[3])
        if bad < 0:
            att._refill_noise()
            bad = step_joints_fed(*fed[1], t, demand, *fed[2], k, *fed[3])
        if bad:
            raise att._range_error(bad - 1, d, t)

    def _bind_step(self, d: mujoco.MjData, k: int):
        """``step()``'s arguments: ``d``'s state views (stable across
        ``mj_step``) and the attachment's arrays (the log grown to row k)."""
        self._room(k)
        att = self.att
        self._fed = (d, (d.qpos, d.qvel, d.ctrl),
                     (att.JI, att.JF, att.DEM, att.Z, att.U, att.ACC, att.P, att.G, att.CP,
                      att.CS, att.CG, att.PP, att.SQ, att.NB, att.NI, att.OUT, att.LOG),
                     (att._avail, att._need if att._noisy else 0))
        return self._fed

    def _room(self, k: int) -> None:
        att = self.att
        if k >= att.LOG.shape[1]:
            att.LOG = np.concatenate([att.LOG, np.full(att.LOG.shape, np.nan)], axis=1)

    # ----------------------------------------------------------------- logs
    def lever_arm(self, theta_linkage: float) -> float:
        return kinematics(self.g, theta_linkage)[1]

    def joint_logs(self) -> dict[str, JointLog]:
        """The logged signals as :class:`JointLog` per side (hip pitch angles)."""
        out = {}
        for side in self.SIDES:
            L = self.raw_log(side)
            out[side] = JointLog(
                p_a=L["p_a"], p_b=L["p_b"], p_cap=L["p_cap"], p_rod=L["p_rod"],
                poppet_y=L["y"], poppet_y_pred=L["y_pred"], mode=L["mode"].astype(np.int8),
                pump_speed_cmd=L["n_cmd"], pump_speed=L["n"], valve_1a=L["u1a"],
                valve_1b=L["u1b"], x=L["x"], force=L["force"], theta_demand=L["theta_d"],
                theta=L["theta"])
        return out

    def raw_log(self, side: str) -> dict[str, np.ndarray]:
        """Every column of the attach kernel's log (``joint_kernel.LOG_COLUMNS``)."""
        n = self.k[side]
        if self.att is None:
            return {name: np.zeros(0) for name in LOG_COLUMNS}
        L = self.att.LOG[self.SIDES.index(side), :n]
        return {name: L[:, j].copy() for j, name in enumerate(LOG_COLUMNS)}
