"""What a hydraulic joint is made of, and how it is found in a MuJoCo model.

:class:`HydraulicJoint` is the user's description (circuit file, controller,
linkage, mounting).  :func:`resolve` checks it against an ``MjModel`` joint
and returns a :class:`ResolvedJoint`: the joint's addresses, its motor
actuator and gear, the plant's circuit, the controller, the sensor model and
the linkage, every one already checked.  Each refusal is an
:class:`AttachError` whose message starts with the joint's name.

Mounting: the linkage angle is ``theta_l = sign * (q - offset)`` with ``q``
MuJoCo's joint angle, so the joint torque of a cylinder force F is
``tau = sign * F * dx/dtheta_l`` (virtual work).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco

from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED, Circuit
from hydrobiped.control.controllers import ControllerParams, load_controller_params, make_controller
from hydrobiped.errors import UserError
from hydrobiped.hydraulics.linkage import FourBar, LinkageError, check_working_range
from hydrobiped.params import Model, ModelFileError, load_model, models_dir
from hydrobiped.hydraulics.sensors import SensorModel

__all__ = ["HydraulicJoint", "ResolvedJoint", "AttachError", "resolve", "resolve_model_file",
           "DEFAULT_CONTROLLER_FILE"]

DEFAULT_CONTROLLER_FILE = "controller_attach"


class AttachError(UserError, ValueError):
    """A hydraulic joint that cannot be attached or stepped; names the joint."""


@dataclass
class HydraulicJoint:
    """A hydraulic actuator for one hinge joint.

    * ``circuit``: a bundled model-file name (``"reference_bench"``,
      ``"robot_hip"``), a path to a model TOML file, or a :class:`Model`;
    * ``controller``: ``"baseline"``, ``"proposed"`` or ``"improved"``;
      ``gains``: its parameter file (bundled name or path) or a
      ``ControllerParams`` (default: ``controller_attach``, the bench's
      structure on a 50,000 rpm/s drive, tuned for the example arm by
      scripts/tune_attach.py: see that file's header); ``overrides``: dotted
      SI values on top, e.g. ``{"feedback.kp": 15.0}``; ``controller_model``: the
      controller's own circuit model (default: the plant's);
    * ``linkage``: ``None`` for the circuit file's four-bar, or a
      :class:`~hydrobiped.hydraulics.linkage.LeverArm` / ``SliderCrank`` / ``FourBar``;
    * ``offset`` (rad) and ``sign`` (+1 or -1): ``theta_l = sign (q - offset)``;
    * ``seed``: the sensor-noise stream (only used when the circuit file's
      ``[sensors]`` has noise);
    * ``actuator``: the actuator's name, needed only when several act on the joint.
    """
    circuit: str | Path | Model = "reference_bench"
    controller: str = "proposed"
    gains: str | Path | ControllerParams | None = None
    overrides: dict[str, float] = field(default_factory=dict)
    controller_model: str | Path | Model | None = None
    linkage: Any = None
    offset: float = 0.0
    sign: float = 1.0
    seed: int = 0
    actuator: str | None = None


@dataclass
class ResolvedJoint:
    name: str
    spec: HydraulicJoint
    qadr: int
    dadr: int
    act: int
    gear: float
    model: Model
    linkage: Any
    circuit: Circuit
    controller: Any
    sensors: SensorModel


def resolve_model_file(ref: str | Path) -> Path:
    """A bundled name (``"reference_bench"``) or a path to a file."""
    p = Path(ref)
    if p.suffix == "" and not p.exists():
        bundled = models_dir() / f"{p.name}.toml"
        if bundled.exists():
            return bundled
    return p


def _as_model(ref) -> Model:
    return ref if isinstance(ref, Model) else load_model(resolve_model_file(ref))


def _gains(spec: HydraulicJoint, where: str) -> ControllerParams:
    g = spec.gains if spec.gains is not None else DEFAULT_CONTROLLER_FILE
    params = g if isinstance(g, ControllerParams) else load_controller_params(resolve_model_file(g))
    try:
        return params.replace(**spec.overrides) if spec.overrides else params
    except (TypeError, AttributeError, ValueError) as exc:
        raise AttachError(f"{where}: bad controller override ({exc})") from None


def _hinge(m: mujoco.MjModel, name: str) -> int:
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        hinges = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)
                  if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
        raise AttachError(f"joint {name!r}: no such joint in the model "
                          f"(hinge joints: {', '.join(map(str, hinges)) or 'none'})")
    if m.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
        kind = mujoco.mjtJoint(m.jnt_type[jid]).name.removeprefix("mjJNT_").lower()
        raise AttachError(f"joint {name!r}: is a {kind} joint; a hydraulic joint needs a hinge")
    return jid


def _motor(m: mujoco.MjModel, name: str, jid: int, wanted: str | None) -> int:
    """The one motor actuator (gain 1, no bias, no dynamics) on joint ``jid``."""
    acts = [i for i in range(m.nu) if m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
            and m.actuator_trnid[i, 0] == jid]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in acts]
    if wanted is not None:
        acts = [i for i, n in zip(acts, names) if n == wanted]
    if not acts:
        hint = f" named {wanted!r}" if wanted else ""
        raise AttachError(f"joint {name!r}: has no actuator{hint} to write; add "
                          f"<motor joint=\"{name}\"/> to the model's <actuator>")
    if len(acts) > 1:
        raise AttachError(f"joint {name!r}: several actuators ({', '.join(map(str, names))}); "
                          f"choose one with HydraulicJoint(actuator=...)")
    a = acts[0]
    motor = (m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
             and m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
             and m.actuator_gainprm[a, 0] == 1.0
             and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE)
    if not motor or m.actuator_gear[a, 0] == 0.0:
        raise AttachError(f"joint {name!r}: actuator "
                          f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)!r} is not a "
                          f"torque motor (needs <motor>: gain 1, no bias, no dynamics, gear != 0)")
    return a


def resolve(m: mujoco.MjModel, name: str, spec: HydraulicJoint) -> ResolvedJoint:
    """Check ``spec`` against joint ``name`` of ``m``; build its parts."""
    where = f"joint {name!r}"
    jid = _hinge(m, name)
    act = _motor(m, name, jid, spec.actuator)
    if spec.sign not in (1, -1, 1.0, -1.0):
        raise AttachError(f"{where}: sign must be +1 or -1, got {spec.sign!r}")
    if not math.isfinite(spec.offset):
        raise AttachError(f"{where}: offset must be finite, got {spec.offset!r}")
    try:
        model = _as_model(spec.circuit)
        cmodel = _as_model(spec.controller_model) if spec.controller_model is not None else model
        params = _gains(spec, where)
    except ModelFileError as exc:
        raise AttachError(f"{where}: {exc}") from None
    linkage = spec.linkage if spec.linkage is not None else FourBar(model.linkage)
    try:
        check_working_range(linkage, model.cylinder.stroke, where)
    except LinkageError as exc:
        raise AttachError(str(exc)) from None
    try:
        ctl = make_controller(spec.controller, cmodel, params)
    except ValueError as exc:
        raise AttachError(f"{where}: {exc}") from None
    circuit = Circuit(model, mode=MECH_PRESCRIBED)
    return ResolvedJoint(name, spec, int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid]), act,
                         float(m.actuator_gear[act, 0]), model, linkage, circuit, ctl,
                         SensorModel(model, seed=spec.seed))
