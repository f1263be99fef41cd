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

``reset()`` rebuilds all state (circuits, sensor noise streams, controllers,
logs): two runs in one process give identical results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .circuit import MECH_PRESCRIBED, Circuit, Z_N, Z_PA, Z_PB, Z_PC, Z_PR, Z_TH, Z_Y
from .controllers import Demand, load_controller_params, make_controller
from .linkage import kinematics
from .params import Model, load_model, models_dir
from .runlog import JointLog
from .sensors import SensorModel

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


@dataclass
class _Side:
    circuit: Circuit
    sensors: SensorModel
    controller: object
    log: dict


class HydraulicHips:
    """Two hydraulic hip-pitch joints (``"left"``, ``"right"``).

    ``HydraulicHips(controller="proposed", model=None, controller_model=None,
    seed=0, n_steps=None)``: ``model`` is the plant's circuit (default
    ``models/robot_hip.toml``), ``controller_model`` the controller's own
    copy (default: the same), ``n_steps`` preallocates the logs.
    """

    SIDES = ("left", "right")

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

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.sides: dict[str, _Side] = {}
        for i, side in enumerate(self.SIDES):
            c = Circuit(self.model, mode=MECH_PRESCRIBED)
            c.reset()
            s = SensorModel(self.model, seed=self.seed * 2 + i)
            ctl = make_controller(self.controller_name, self.cmodel, self.cparams)
            ctl.reset(0.0)
            self.sides[side] = _Side(c, s, ctl, self._new_log())
        self.g = self.sides["left"].circuit.g
        self.k = {side: 0 for side in self.SIDES}

    def _new_log(self) -> dict:
        n = max(self.n_alloc, 1)
        return {name: np.full(n, np.nan) for name in
                ("t", "p_a", "p_b", "p_cap", "p_rod", "y", "y_pred", "mode", "n_cmd", "n",
                 "u1a", "u1b", "x", "force", "theta_d", "theta", "tau")}

    def _grow(self, log: dict) -> None:
        for key, arr in log.items():
            log[key] = np.concatenate([arr, np.full(arr.size, np.nan)])

    # ------------------------------------------------------------- actuator
    def torque(self, side: str, t: float, theta: float, omega: float,
               theta_demand: float, omega_demand: float, dt: float,
               alpha_demand: float = 0.0) -> float:
        sd = self.sides[side]
        c = sd.circuit
        th = theta - self.offset
        c.set_joint(th, omega)
        sens = sd.sensors.read(t, c.z)
        cmd = sd.controller.step(sens, Demand(theta_demand - self.offset, omega_demand,
                                              alpha_demand), dt)
        c.step(cmd.n_cmd, cmd.valve_1a, cmd.valve_1b, dt)
        z = c.z
        x, v, dxdth = c.piston()
        force = c.force()
        tau = force * dxdth
        k = self.k[side]
        log = sd.log
        if k >= log["t"].size:
            self._grow(log)
        log["t"][k] = t + dt
        log["p_a"][k] = z[Z_PA]
        log["p_b"][k] = z[Z_PB]
        log["p_cap"][k] = z[Z_PC]
        log["p_rod"][k] = z[Z_PR]
        log["y"][k] = z[Z_Y]
        log["y_pred"][k] = cmd.y_pred
        log["mode"][k] = cmd.mode
        log["n_cmd"][k] = cmd.n_cmd
        log["n"][k] = z[Z_N]
        log["u1a"][k] = cmd.valve_1a
        log["u1b"][k] = cmd.valve_1b
        log["x"][k] = x
        log["force"][k] = force
        log["theta_d"][k] = theta_demand
        log["theta"][k] = z[Z_TH] + self.offset
        log["tau"][k] = tau
        self.k[side] = k + 1
        return tau

    # ----------------------------------------------------------------- logs
    def lever_arm(self, theta_linkage: float) -> float:
        return kinematics(self.g, theta_linkage)[1]

    def joint_logs(self) -> dict[str, JointLog]:
        """The logged signals as :class:`JointLog` per side (hip pitch angles)."""
        out = {}
        for side, sd in self.sides.items():
            n = self.k[side]
            L = {k: v[:n] for k, v in sd.log.items()}
            out[side] = JointLog(
                p_a=L["p_a"], p_b=L["p_b"], p_cap=L["p_cap"], p_rod=L["p_rod"],
                poppet_y=L["y"], poppet_y_pred=L["y_pred"], mode=L["mode"].astype(np.int8),
                pump_speed_cmd=L["n_cmd"], pump_speed=L["n"], valve_1a=L["u1a"],
                valve_1b=L["u1b"], x=L["x"], force=L["force"], theta_demand=L["theta_d"],
                theta=L["theta"])
        return out

    def raw_log(self, side: str) -> dict[str, np.ndarray]:
        n = self.k[side]
        return {k: v[:n].copy() for k, v in self.sides[side].log.items()}

    @staticmethod
    def describe() -> str:
        return (f"four-bar mounted at the hip: theta = hip_pitch - {math.degrees(HIP_OFFSET_RAD):g}"
                " deg; tau = F dx/dtheta")
