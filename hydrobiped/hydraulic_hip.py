"""Hydraulic hip-pitch actuator for the walking robot.

Each hip carries its own copy of the reference circuit (``Circuit`` in
prescribed-motion mode: the joint belongs to MuJoCo), its own sensor model
and its own controller (baseline / proposed / improved, the same classes as
on the bench, unchanged).  The bench's four-bar is mounted at the hip with

    theta_linkage = hip_pitch - offset        (offset documented below)

so hip flexion (positive hip pitch, thigh forward) is positive linkage theta
(cylinder retracting).  Every physics step (1 ms) ``torque()``:

1. puts MuJoCo's joint angle and rate into the circuit as the prescribed
   motion over the step,
2. reads the sensors (pressures, joint angle, pump speed; never the poppet),
3. lets the controller choose pump speed and valve openings,
4. advances the circuit by dt,
5. returns ``tau = F * dx/dtheta`` (F the cylinder force at the end of the
   step, dx/dtheta the four-bar lever arm at the circuit's joint angle);
   MuJoCo applies it over the next step.

Cost: with noise-free sensors (the robot's model) the five stages run in
one compiled kernel, :func:`hip_step` (sensor offset/quantisation, the
controller's :func:`~hydrobiped.controllers.control_step`, the plant's
:func:`~hydrobiped.circuit.advance`, the torque and a log row written into
a preallocated array), one call per hip and physics step.  Noisy sensors
take the Python path (``SensorModel.read``, ``controller.step``,
``Circuit.step``) with the same arithmetic.

``reset()`` rebuilds all state (circuits, sensor noise streams, controllers,
logs): two runs in one process give identical results.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from numba import njit

from .circuit import (MECH_PRESCRIBED, Circuit, Z_N, Z_OM, Z_PA, Z_PB, Z_PC, Z_PR, Z_TH, Z_Y,
                      advance, cylinder_force)
from .controllers import NCOUT, Demand, control_step, load_controller_params, make_controller
from .linkage import kinematics
from .params import Model, load_model, models_dir
from .runlog import JointLog
from .sensors import SensorModel, _quant

__all__ = ["HydraulicHips", "robot_hip_model_path", "HIP_OFFSET_RAD",
           "load_robot_controller_params", "robot_controller_path"]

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


LOG_COLUMNS = ("t", "p_a", "p_b", "p_cap", "p_rod", "y", "y_pred", "mode", "n_cmd", "n",
               "u1a", "u1b", "x", "force", "theta_d", "theta", "tau")
_NCOL = len(LOG_COLUMNS)


_quant_nb = njit(cache=True)(_quant)      # the sensor model's quantiser, compiled


@njit(cache=True)
def hip_step(z, P, g, max_h, u, acc, CP, CS, gc, PP, sq, th, om, th_d, om_d, al_d, tau_ff, dt,
             t, offset, out, log, k):
    """One physics step of one hydraulic hip (noise-free sensors ``sq`` =
    (pressure offset, pressure quantum, angle offset, angle quantum)): the
    prescribed joint motion (linkage angle ``th``, rate ``om``), the sensor
    reading, the controller, the circuit over ``dt``, the torque
    ``tau = F dx/dtheta`` (returned) and the log row ``log[k]``."""
    z[Z_TH] = th
    z[Z_OM] = om
    po, pq, ao, aq = sq[0], sq[1], sq[2], sq[3]
    control_step(CP, CS, gc, PP, _quant_nb(z[Z_PA] + po, pq), _quant_nb(z[Z_PB] + po, pq),
                 _quant_nb(z[Z_PC] + po, pq), _quant_nb(z[Z_PR] + po, pq),
                 _quant_nb(z[Z_TH] + ao, aq), th_d, om_d, al_d, tau_ff, dt, out)
    u[0], u[1], u[2] = out[0], out[1], out[2]
    advance(z, u, u, P, g, dt, max_h, MECH_PRESCRIBED, acc)
    x, dxdth, _, _, _, _, _ = kinematics(g, z[Z_TH])
    force = cylinder_force(P, x, dxdth * z[Z_OM], z[Z_PC], z[Z_PR])
    tau = force * dxdth
    r = log[k]
    r[0] = t + dt
    r[1], r[2], r[3], r[4], r[5] = z[Z_PA], z[Z_PB], z[Z_PC], z[Z_PR], z[Z_Y]
    r[6], r[7], r[8], r[9] = out[4], out[3], out[0], z[Z_N]
    r[10], r[11], r[12], r[13] = out[1], out[2], x, force
    r[14], r[15], r[16] = th_d + offset, z[Z_TH] + offset, tau
    return tau


@dataclass
class _Side:
    circuit: Circuit
    sensors: SensorModel
    controller: object
    log: np.ndarray             # (n, len(LOG_COLUMNS)) rows, NaN where not written
    sq: np.ndarray              # noise-free sensor offsets / quanta for hip_step
    u: np.ndarray
    out: np.ndarray


class HydraulicHips:
    """Two hydraulic hip-pitch joints (``"left"``, ``"right"``).

    ``HydraulicHips(controller="proposed", model=None, controller_model=None,
    seed=0, n_steps=None)``: ``model`` is the plant's circuit (default
    ``models/robot_hip.toml``), ``controller_model`` the controller's own
    copy (default: the same), ``n_steps`` preallocates the logs.
    """

    SIDES = ("left", "right")
    # the walk's balance controller with these hips (hydrobiped.walk.BalanceGains
    # fields): the ankles' pitch PD on the stance leg's attitude, not through
    # the compliant hip (docs/control.md, "The robot's hips")
    balance_overrides = (("ankle_leg_att", 1.0),)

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
        self.g = None
        self.reset()

    @property
    def uses_torque_feedforward(self) -> bool:
        """Whether the controllers take the plan's hip torque (the walk then
        computes it by inverse dynamics of the plan)."""
        return self.cparams.feedback.torque_feedforward > 0.5

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.sides: dict[str, _Side] = {}
        ms = self.model.sensors
        sq = np.array([ms.pressure_offset, ms.pressure_quantum, ms.angle_offset,
                       ms.angle_quantum])
        for i, side in enumerate(self.SIDES):
            c = Circuit(self.model, mode=MECH_PRESCRIBED)
            c.reset()
            s = SensorModel(self.model, seed=self.seed * 2 + i)
            ctl = make_controller(self.controller_name, self.cmodel, self.cparams)
            ctl.reset(0.0)
            self.sides[side] = _Side(c, s, ctl, self._new_log(), sq.copy(), np.zeros(3),
                                     np.zeros(NCOUT))
        self.g = self.sides["left"].circuit.g
        self.k = {side: 0 for side in self.SIDES}
        self._fused = not self.sides["left"].sensors.noisy

    def _new_log(self) -> np.ndarray:
        return np.full((max(self.n_alloc, 1), _NCOL), np.nan)

    @staticmethod
    def _grow(log: np.ndarray) -> np.ndarray:
        return np.concatenate([log, np.full(log.shape, np.nan)])

    # ------------------------------------------------------------- actuator
    def torque(self, side: str, t: float, theta: float, omega: float,
               theta_demand: float, omega_demand: float, dt: float,
               alpha_demand: float = 0.0, torque_ff: float = 0.0) -> float:
        sd = self.sides[side]
        k = self.k[side]
        if k >= sd.log.shape[0]:
            sd.log = self._grow(sd.log)
        self.k[side] = k + 1
        c = sd.circuit
        off = self.offset
        if self._fused:
            ctl = sd.controller
            return hip_step(c.z, c.P, c.g, c.max_h, sd.u, c.acc, ctl.CP, ctl.CS, ctl.g, ctl.PP,
                            sd.sq, theta - off, omega, theta_demand - off, omega_demand,
                            alpha_demand, torque_ff, dt, t, off, sd.out, sd.log, k)
        # noisy sensors: the Python path (same arithmetic)
        c.set_joint(theta - off, omega)
        sens = sd.sensors.read(t, c.z)
        cmd = sd.controller.step(sens, Demand(theta_demand - off, omega_demand,
                                              alpha_demand, torque_ff), dt)
        c.step(cmd.n_cmd, cmd.valve_1a, cmd.valve_1b, dt)
        z = c.z
        x, v, dxdth = c.piston()
        force = c.force()
        tau = force * dxdth
        sd.log[k] = (t + dt, z[Z_PA], z[Z_PB], z[Z_PC], z[Z_PR], z[Z_Y], cmd.y_pred, cmd.mode,
                     cmd.n_cmd, z[Z_N], cmd.valve_1a, cmd.valve_1b, x, force, theta_demand,
                     z[Z_TH] + off, tau)
        return tau

    # ----------------------------------------------------------------- logs
    def lever_arm(self, theta_linkage: float) -> float:
        return kinematics(self.g, theta_linkage)[1]

    def joint_logs(self) -> dict[str, JointLog]:
        """The logged signals as :class:`JointLog` per side (hip pitch angles)."""
        out = {}
        for side, sd in self.sides.items():
            L = self.raw_log(side)
            out[side] = JointLog(
                p_a=L["p_a"], p_b=L["p_b"], p_cap=L["p_cap"], p_rod=L["p_rod"],
                poppet_y=L["y"], poppet_y_pred=L["y_pred"], mode=L["mode"].astype(np.int8),
                pump_speed_cmd=L["n_cmd"], pump_speed=L["n"], valve_1a=L["u1a"],
                valve_1b=L["u1b"], x=L["x"], force=L["force"], theta_demand=L["theta_d"],
                theta=L["theta"])
        return out

    def raw_log(self, side: str) -> dict[str, np.ndarray]:
        n = self.k[side]
        log = self.sides[side].log
        return {name: log[:n, j].copy() for j, name in enumerate(LOG_COLUMNS)}
