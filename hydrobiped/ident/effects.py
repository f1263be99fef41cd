"""The effect catalog of docs/model.md, Effect catalogue, as data.

Each :class:`Effect` names its parameters (catalogue names ``C_il``, ``C_pl``,
``x0``, ``F_c``, ``b_c``, ``tau_m``) with their SI unit, the model field each
maps to (``effects.*`` of :class:`hydrobiped.params.Effects`), hard bounds for
a fit, a *plausible* range (what a real rig of this size shows; synthetic
tests draw from it), whether the fit should work in log-parameters, and which
channels and scenarios can observe the effect.

Observability (what the physics allows, not what a fit happens to find):

* ``valves-closed`` (valves 1a/1b shut, pump sine, joint at rest): the
  chambers C and R are cut off from the pump and hold 0 Pa at joint0 = 0,
  the piston never moves.  Pump leakage (A->B, against pressures up to the
  21 MPa relief), entrained air (compressibility of nodes A and B) and motor
  lag (the measured pump speed, and the pressure timing) are observable;
  internal leakage (C->R, no pressure across it) and cylinder friction (no
  motion) are not.
* ``bench-open-loop`` (valves open, pendulum load): every effect is
  observable, but a pump leak A->B and a piston leak C->R act almost alike
  (the open valves tie A to R and B to C): they are *equivalent*
  explanations of such data (docs/model.md, Effect catalogue).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hydrobiped.params import Model
from hydrobiped.runlog import PRESSURE_COLUMNS

__all__ = ["Param", "Effect", "CATALOG", "EFFECT_NAMES", "SCENARIOS", "get_effect",
           "draw_plausible",
           "apply_effect", "effect_values", "observable_effects", "EQUIVALENT",
           "parse_effect_spec"]

SCENARIOS = ("valves-closed", "bench-open-loop")


@dataclass(frozen=True)
class Param:
    name: str            # catalogue name
    field: str           # dotted Model field, e.g. "effects.motor_lag"
    unit: str            # SI unit, for reports
    lo: float            # hard bounds for the fit (SI)
    hi: float
    plausible: tuple[float, float]   # plausible magnitude range (SI)
    log: bool = True     # fit in log(value)
    scale: float = 1.0   # typical magnitude (initial step, printing)
    doc: str = ""


@dataclass(frozen=True)
class Effect:
    name: str
    law: str
    params: tuple[Param, ...]
    channels: tuple[str, ...]          # dataset columns the effect moves
    scenarios: tuple[str, ...]         # scenarios where it is observable
    needs: tuple[str, ...] = ()        # columns required to observe it at all

    @property
    def primary(self) -> Param:
        return self.params[0]

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)


PRESSURES = PRESSURE_COLUMNS

CATALOG: tuple[Effect, ...] = (
    Effect(
        "internal_leakage",
        "laminar leak across the piston, Q = C_il (p_C - p_R), node C -> node R",
        (Param("C_il", "effects.internal_leakage", "m^3/(s Pa)", 1e-15, 1e-10,
               (3e-13, 3e-12), True, 1e-12,
               "1e-12 m^3/(s Pa) = 0.06 L/min per MPa"),),
        PRESSURES + ("joint_deg",), ("bench-open-loop",)),
    Effect(
        "pump_leakage",
        "laminar leak inside the pump, Q = C_pl (p_A - p_B), node A -> node B",
        (Param("C_pl", "effects.pump_leakage", "m^3/(s Pa)", 1e-15, 1e-10,
               (3e-13, 3e-12), True, 1e-12,
               "1e-12 m^3/(s Pa) = 0.06 L/min per MPa"),),
        PRESSURES + ("joint_deg",), ("valves-closed", "bench-open-loop")),
    Effect(
        "entrained_air",
        "undissolved air, isothermal, K_eff(p) at every node (docs/model.md, Effect catalogue)",
        (Param("x0", "effects.entrained_air", "1", 1e-6, 0.2,
               (0.002, 0.02), True, 0.005, "volume fraction at atmospheric pressure"),),
        PRESSURES + ("joint_deg",), ("valves-closed", "bench-open-loop")),
    Effect(
        "cylinder_friction",
        "piston seal friction F = F_c tanh(v / 1 mm/s) + b_c v, opposing motion",
        (Param("F_c", "effects.cylinder_friction_coulomb", "N", 0.01, 2000.0,
               (15.0, 80.0), True, 30.0, "Coulomb level"),
         Param("b_c", "effects.cylinder_friction_viscous", "N s/m", 0.0, 2e4,
               (0.0, 500.0), False, 200.0, "viscous coefficient")),
        PRESSURES + ("joint_deg",), ("bench-open-loop",), needs=("joint_deg",)),
    Effect(
        "motor_lag",
        "actual pump speed follows the command through a first-order lag",
        (Param("tau_m", "effects.motor_lag", "s", 1e-4, 1.0,
               (0.01, 0.08), True, 0.02, "time constant"),),
        PRESSURES + ("joint_deg", "pump_speed_rpm"), ("valves-closed", "bench-open-loop")),
)

EFFECT_NAMES = tuple(e.name for e in CATALOG)

# Pairs that explain the same data equally well in a scenario (docs/model.md, Effect catalogue).
EQUIVALENT = {
    "bench-open-loop": (("internal_leakage", "pump_leakage"),),
}


def get_effect(name: str) -> Effect:
    for e in CATALOG:
        if e.name == name:
            return e
    raise KeyError(name)


def draw_plausible(effect: Effect | str, rng) -> dict[str, float]:
    """Random parameter values of an effect inside its plausible ranges
    (log-uniform for log-scaled parameters), from a numpy Generator: the
    magnitudes of synthetic test data."""
    e = get_effect(effect) if isinstance(effect, str) else effect
    vals = {}
    for p in e.params:
        lo, hi = p.plausible
        vals[p.name] = (float(math.exp(rng.uniform(math.log(lo), math.log(hi)))) if p.log
                        else float(rng.uniform(lo, hi)))
    return vals


def apply_effect(model: Model, effect: Effect | str, values: dict[str, float]) -> Model:
    """Model with the effect's parameters set (catalogue names -> SI values)."""
    e = get_effect(effect) if isinstance(effect, str) else effect
    kw = {}
    for name, v in values.items():
        kw[e.param(name).field] = float(v)
    return model.replace(**kw)


def effect_values(model: Model, effect: Effect | str) -> dict[str, float]:
    """The effect's parameter values in a model (catalogue names, SI)."""
    e = get_effect(effect) if isinstance(effect, str) else effect
    out = {}
    for p in e.params:
        sec, _, fld = p.field.partition(".")
        out[p.name] = float(getattr(getattr(model, sec), fld))
    return out


def observable_effects(channels, scenario: str | None = None) -> list[Effect]:
    """Effects a dataset with these columns (and, when known, scenario) can
    observe.  ``scenario`` None: infer nothing from it (use the columns only)."""
    chans = set(channels)
    out = []
    for e in CATALOG:
        if scenario is not None and scenario not in e.scenarios:
            continue
        if any(c not in chans for c in e.needs):
            continue
        if not any(c in chans for c in e.channels):
            continue
        out.append(e)
    return out


def parse_effect_spec(text: str) -> tuple[Effect, dict[str, float]]:
    """Parse ``NAME=VALUE[,VALUE...]`` (values in SI, in the order of the
    effect's parameters; missing trailing ones are 0).  Raises ValueError with
    a one-line message."""
    name, sep, rest = text.partition("=")
    name = name.strip()
    if name not in EFFECT_NAMES:
        raise ValueError(f"unknown effect {name!r} (known: {', '.join(EFFECT_NAMES)})")
    e = get_effect(name)
    if not sep or not rest.strip():
        raise ValueError(f"effect {name!r} needs a value: {name}="
                         + ",".join(p.name for p in e.params))
    parts = [s.strip() for s in rest.split(",")]
    if len(parts) > len(e.params):
        raise ValueError(f"effect {name!r} takes at most {len(e.params)} value(s) "
                         f"({', '.join(p.name for p in e.params)}), got {len(parts)}")
    vals = {}
    for p, s in zip(e.params, parts):
        try:
            v = float(s)
        except ValueError:
            raise ValueError(f"effect {name!r}: {p.name} is not a number: {s!r}") from None
        if not math.isfinite(v) or v < 0.0:
            raise ValueError(f"effect {name!r}: {p.name} must be a finite number >= 0, "
                             f"got {s!r}")
        if v > p.hi:
            raise ValueError(f"effect {name!r}: {p.name} = {v:g} {p.unit} is beyond the "
                             f"physical bound {p.hi:g}")
        vals[p.name] = v
    for p in e.params[len(parts):]:
        vals[p.name] = 0.0
    return e, vals
