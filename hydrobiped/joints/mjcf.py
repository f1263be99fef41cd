"""Hydraulic joints declared inside an MJCF file.

A model declares a hydraulic joint with a custom text element named
``hydrobiped:<joint name>`` whose data is space-separated ``key=value``
pairs::

    <custom>
      <text name="hydrobiped:knee" data="circuit=reference_bench controller=proposed"/>
    </custom>

Keys (all optional): ``circuit`` (bundled model name or path), ``controller``
(baseline / proposed / improved), ``gains`` (controller parameter file),
``offset_deg``, ``sign`` (+1 / -1), ``seed``, ``actuator`` (name),
``linkage`` (``fourbar``: the circuit file's, the default; ``lever`` with
``radius`` m/rad and ``x0`` m; ``slider_crank`` with ``crank``, ``rod``,
``e`` m, ``phase_deg`` and ``x0`` m), ``range_deg=LO,HI`` (the lever's or
slider-crank's working range), and dotted controller parameters in SI
(``feedback.kp=15``).  Relative paths are taken from the current
directory.
"""

from __future__ import annotations

import math

import mujoco

from hydrobiped.joints.spec import AttachError, HydraulicJoint
from hydrobiped.hydraulics.linkage import LeverArm, SliderCrank

__all__ = ["declared_joints", "parse_declaration", "PREFIX"]

PREFIX = "hydrobiped:"
_PLAIN = {"circuit", "controller", "gains", "actuator"}
_LINKAGE_KEYS = {"lever": {"radius": "radius", "x0": "x_at_zero"},
                 "slider_crank": {"crank": "crank", "rod": "rod", "e": "offset",
                                  "x0": "x_at_zero"}}


def _number(where: str, key: str, value: str) -> float:
    try:
        v = float(value)
    except ValueError:
        raise AttachError(f"{where}: {key}={value!r} is not a number") from None
    if not math.isfinite(v):
        raise AttachError(f"{where}: {key}={value!r} must be finite")
    return v


def _pairs(where: str, data: str) -> dict[str, str]:
    out = {}
    for item in data.split():
        key, eq, value = item.partition("=")
        if not eq or not key or not value:
            raise AttachError(f"{where}: {item!r} is not key=value")
        out[key] = value
    return out


def _linkage(where: str, kv: dict[str, str]):
    kind = kv.pop("linkage", "fourbar")
    if kind == "fourbar":
        return None
    if kind not in _LINKAGE_KEYS:
        raise AttachError(f"{where}: linkage={kind!r} (known: fourbar, lever, slider_crank)")
    args = {}
    for key, fld in _LINKAGE_KEYS[kind].items():
        if key in kv:
            args[fld] = _number(where, key, kv.pop(key))
    if kind == "slider_crank" and "phase_deg" in kv:
        args["phase"] = math.radians(_number(where, "phase_deg", kv.pop("phase_deg")))
    if "range_deg" in kv:
        raw = kv.pop("range_deg").split(",")
        if len(raw) != 2:
            raise AttachError(f"{where}: range_deg must be LO,HI")
        args["theta_range"] = tuple(math.radians(_number(where, "range_deg", r)) for r in raw)
    return LeverArm(**args) if kind == "lever" else SliderCrank(**args)


def parse_declaration(joint: str, data: str) -> HydraulicJoint:
    """The :class:`HydraulicJoint` of one ``hydrobiped:<joint>`` text."""
    where = f"joint {joint!r} (MJCF text {PREFIX}{joint})"
    kv = _pairs(where, data)
    spec = HydraulicJoint(linkage=_linkage(where, kv))
    for key in list(kv):
        value = kv.pop(key)
        if key in _PLAIN:
            setattr(spec, key, value)
        elif key == "offset_deg":
            spec.offset = math.radians(_number(where, key, value))
        elif key == "sign":
            spec.sign = _number(where, key, value)
        elif key == "seed":
            spec.seed = int(_number(where, key, value))
        elif "." in key:
            spec.overrides[key] = _number(where, key, value)
        else:
            raise AttachError(f"{where}: unknown key {key!r}")
    return spec


def declared_joints(m: mujoco.MjModel) -> dict[str, HydraulicJoint]:
    """Every ``hydrobiped:<joint>`` custom text of the model, parsed."""
    out = {}
    for i in range(m.ntext):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TEXT, i) or ""
        if name.startswith(PREFIX):
            adr, size = int(m.text_adr[i]), int(m.text_size[i])
            data = bytes(m.text_data[adr:adr + size]).rstrip(b"\0").decode()
            out[name[len(PREFIX):]] = parse_declaration(name[len(PREFIX):], data)
    return out
