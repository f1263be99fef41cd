"""Parameters of a study, addressed by their file key.

A study names a parameter the way the files do: ``pfcv.mass_kg`` (a model
file: ``models/reference_bench.toml``, ``models/robot_hip.toml``),
``feedback.kp_per_s`` (a controller file: ``models/controller*.toml``) or
``gait.step_length`` (a field of the walk's :class:`~hydrobiped.robot.gait.GaitParams`,
SI units: m, s, rad).  Values are given in the file's unit and converted to
SI by the loaders' own code (:func:`hydrobiped.params.section_from`, with the
unit table of the file the key belongs to), so range checks and unit factors
are exactly those of a model or controller file.

A key that exists in both a model and a controller section (none today) can be
made explicit with the prefix ``model.`` or ``controller.``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from hydrobiped.errors import UserError

__all__ = ["Target", "resolve", "apply"]


@dataclass(frozen=True)
class Target:
    """Where a file key points: ``kind`` model / controller / gait, the
    section and the SI attribute name."""
    key: str
    kind: str
    section: str
    attr: str


def _field_key(f: dataclasses.Field) -> str:
    from hydrobiped.params import field_key
    return field_key(f) if "unit" in f.metadata else f.name


def _sections(kind: str) -> dict:
    if kind == "model":
        from hydrobiped.params import SECTIONS
        return SECTIONS
    if kind == "controller":
        from hydrobiped.control.controllers import CONTROLLER_SECTIONS
        return CONTROLLER_SECTIONS
    from hydrobiped.robot.gait import GaitParams
    return {"gait": GaitParams}


def _lookup(kind: str, section: str, fkey: str):
    cls = _sections(kind).get(section)
    if cls is None:
        return None, []
    fields = {_field_key(f): f for f in dataclasses.fields(cls)}
    return fields.get(fkey), sorted(fields)


def resolve(key: str, where: str) -> Target:
    """The :class:`Target` of ``key``; :class:`UserError` naming ``where`` and
    the known keys of the section when it does not exist."""
    parts = key.split(".")
    kinds = ("model", "controller", "gait")
    if parts[0] in ("model", "controller") and len(parts) == 3:
        kinds, parts = (parts[0],), parts[1:]
    if len(parts) != 2:
        raise UserError(f"{where}: {key!r}: expected SECTION.KEY (e.g. pfcv.mass_kg, "
                        "feedback.kp_per_s, gait.step_length)")
    section, fkey = parts
    hits, known = [], []
    for kind in kinds:
        f, names = _lookup(kind, section, fkey)
        known += names
        if f is not None:
            hits.append(Target(key, kind, section, f.name))
    if len(hits) > 1:
        raise UserError(f"{where}: {key!r} is both a model and a controller key: "
                        f"write model.{key} or controller.{key}")
    if not hits:
        if not known:
            raise UserError(f"{where}: {key!r}: unknown section {section!r}")
        raise UserError(f"{where}: {key!r}: unknown key (known in [{section}]: "
                        f"{', '.join(sorted(set(known)))})")
    return hits[0]


def _set_field(obj, target: Target, value: float, relative: bool, where: str):
    """``obj`` (a section or GaitParams) with the target field set from a
    file-unit ``value`` (checked and converted as the loader does), or scaled
    by ``value`` when ``relative``."""
    if relative:
        return dataclasses.replace(obj, **{target.attr: getattr(obj, target.attr) * value})
    f = next(f for f in dataclasses.fields(obj) if f.name == target.attr)
    if "unit" not in f.metadata:       # a plain (SI) field: no unit table
        cur = getattr(obj, target.attr)
        return dataclasses.replace(obj, **{target.attr: type(cur)(value)})
    from hydrobiped.params import section_from
    return section_from(f"{where}: [{target.section}]", type(obj), {_field_key(f): value}, obj)


def apply(base, kind: str, changes, where: str):
    """``base`` (a Model, ControllerParams or GaitParams) with every
    ``(target, value, relative)`` of ``kind`` in ``changes`` applied."""
    out = base
    for target, value, relative in changes:
        if target.kind != kind:
            continue
        if kind == "gait":
            out = _set_field(out, target, value, relative, where)
            continue
        sec = _set_field(getattr(out, target.section), target, value, relative, where)
        out = dataclasses.replace(out, **{target.section: sec})
    return out
