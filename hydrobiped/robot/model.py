"""The WABIAN-2R-like biped: the robot's MJCF (``models/wabian.xml``) loaded
into Pinocchio, and the scene that includes it (``models/scene.xml``: floor,
light, sky) loaded into MuJoCo, with name-based accessors and configuration
conversions between the two.  Both see the same joints, bodies and sites.

Mass table, segment lengths and joint sign conventions are documented at the
top of ``models/wabian.xml`` (scaled from example-robot-data's ``human``
model: length x0.84, mass x0.857; total 63.90 kg, about 1.47 m tall).

Conventions
-----------
* Joint order is identical in both libraries (depth first): ``root`` (free
  joint), left leg (hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle
  roll, toe), right leg (same), ``waist_yaw``, ``waist_roll``.
* Free joint quaternion: MuJoCo stores ``w x y z`` in ``qpos[3:7]``,
  Pinocchio stores ``x y z w``.
* Free joint velocity: MuJoCo ``qvel[0:3]`` is the linear velocity in the
  world frame, ``qvel[3:6]`` the angular velocity in the body frame; Pinocchio
  ``v[0:6]`` is the spatial velocity in the body (local) frame, so
  ``v[0:3] = R^T qvel[0:3]`` and ``v[3:6] = qvel[3:6]``.
* Hip pitch positive = flexion (thigh swings forward); knee positive =
  flexion; ankle pitch positive = dorsiflexion (toe up).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from hydrobiped.params import models_dir

MODEL_PATH = models_dir() / "wabian.xml"    # the robot alone (Pinocchio, drawing)
SCENE_PATH = models_dir() / "scene.xml"     # robot + floor (MuJoCo simulation)
HOME_KEY = "home"                           # keyframe: standing, soles on the floor

SIDES = ("left", "right")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch",
              "ankle_roll", "toe")
WAIST_JOINTS = ("waist_yaw", "waist_roll")
JOINT_NAMES = tuple(f"{s}_{j}" for s in SIDES for j in LEG_JOINTS) + WAIST_JOINTS
ROOT = "root"
PELVIS_BODY = "pelvis"
SOLE_SITES = {"left": "left_sole", "right": "right_sole"}


def leg_joint(side: str, joint: str) -> str:
    """Full joint name, e.g. ``leg_joint("left", "knee") == "left_knee"``."""
    return f"{side}_{joint}"


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q[..., [1, 2, 3, 0]]


def quat_xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q[..., [3, 0, 1, 2]]


def qpos_mj_to_pin(qpos: np.ndarray) -> np.ndarray:
    """MuJoCo qpos -> Pinocchio q (only the root quaternion is reordered)."""
    q = np.array(qpos, dtype=float, copy=True)
    q[..., 3:7] = quat_wxyz_to_xyzw(q[..., 3:7])
    return q


def qpos_pin_to_mj(q: np.ndarray) -> np.ndarray:
    qpos = np.array(q, dtype=float, copy=True)
    qpos[..., 3:7] = quat_xyzw_to_wxyz(qpos[..., 3:7])
    return qpos


def _quat_wxyz_to_mat(qw: np.ndarray) -> np.ndarray:
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(qw, dtype=float))
    return r.reshape(3, 3)


def qvel_mj_to_pin(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """MuJoCo qvel -> Pinocchio v (root linear velocity world -> local)."""
    v = np.array(qvel, dtype=float, copy=True)
    R = _quat_wxyz_to_mat(qpos[3:7])
    v[0:3] = R.T @ v[0:3]
    return v


def qvel_pin_to_mj(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    qvel = np.array(v, dtype=float, copy=True)
    R = pin.Quaternion(np.asarray(q[3:7], dtype=float)).toRotationMatrix()
    qvel[0:3] = R @ qvel[0:3]
    return qvel


@dataclass
class Robot:
    """MuJoCo and Pinocchio models of the same MJCF, plus name look-ups."""

    path: Path                 # the robot file (Pinocchio)
    mj_model: mujoco.MjModel   # built from ``scene_path``
    pin_model: pin.Model
    pin_data: pin.Data = field(repr=False)
    qpos_adr: dict[str, int] = field(default_factory=dict)   # MuJoCo qpos address
    qvel_adr: dict[str, int] = field(default_factory=dict)   # MuJoCo qvel address
    scene_path: Path | None = None

    # ---- name based accessors -------------------------------------------
    def joint_qpos(self, name: str) -> int:
        return self.qpos_adr[name]

    def joint_qvel(self, name: str) -> int:
        return self.qvel_adr[name]

    def site_id(self, name: str) -> int:
        return mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, name)

    def body_id(self, name: str) -> int:
        return mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, name)

    def actuator_id(self, name: str) -> int:
        i = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if i < 0:
            raise KeyError(name)
        return i

    def pin_frame(self, name: str) -> int:
        fid = self.pin_model.getFrameId(name)
        if fid >= self.pin_model.nframes:
            raise KeyError(name)
        return fid

    def pin_q_index(self, name: str) -> int:
        return self.pin_model.joints[self.pin_model.getJointId(name)].idx_q

    def pin_v_index(self, name: str) -> int:
        return self.pin_model.joints[self.pin_model.getJointId(name)].idx_v

    @property
    def total_mass(self) -> float:
        return float(np.sum(self.mj_model.body_mass))

    def neutral_qpos(self, height: float = 0.88) -> np.ndarray:
        """MuJoCo qpos: all joints zero, pelvis at ``height``, upright."""
        qpos = np.zeros(self.mj_model.nq)
        qpos[2] = height
        qpos[3] = 1.0
        return qpos

    def home_qpos(self) -> np.ndarray:
        """MuJoCo qpos of the ``home`` keyframe (standing, soles on the floor)."""
        return self.mj_model.key(HOME_KEY).qpos.copy()

    def sensor(self, d: mujoco.MjData, name: str) -> np.ndarray:
        """Reading of the named MJCF sensor in ``d`` (after mj_forward / mj_step)."""
        s = self.mj_model.sensor(name)
        return d.sensordata[s.adr[0]:s.adr[0] + s.dim[0]].copy()

    def pin_sole_placements(self, q: np.ndarray) -> dict[str, pin.SE3]:
        pin.framesForwardKinematics(self.pin_model, self.pin_data, q)
        return {s: self.pin_data.oMf[self.pin_frame(SOLE_SITES[s])].copy()
                for s in SIDES}


def load_robot(path: str | Path | None = None,
               scene: str | Path | None = None) -> Robot:
    """Load the robot into Pinocchio (free-flyer root) and its scene into
    MuJoCo.  Defaults: ``models/wabian.xml`` and ``models/scene.xml``; with
    only ``path`` given, MuJoCo loads that file as it is."""
    if path is None:
        path = MODEL_PATH
        scene = SCENE_PATH if scene is None else scene
    path = Path(path)
    scene = Path(scene) if scene is not None else path
    mj_model = mujoco.MjModel.from_xml_path(str(scene))
    pin_model = pin.buildModelFromMJCF(str(path))
    qpos_adr, qvel_adr = {}, {}
    for j in range(mj_model.njnt):
        name = mj_model.joint(j).name
        qpos_adr[name] = int(mj_model.jnt_qposadr[j])
        qvel_adr[name] = int(mj_model.jnt_dofadr[j])
    return Robot(path=path, mj_model=mj_model, pin_model=pin_model,
                 pin_data=pin_model.createData(), qpos_adr=qpos_adr,
                 qvel_adr=qvel_adr, scene_path=scene)
