"""Calibration nuisances of a diagnosis: the rig's own constants and the
pressure sensors' offsets, which a real bench knows only roughly.

Each rig constant is a factor on the model file's value, fitted in log with
a Gaussian prior centred on 1 whose standard deviation is half the published
range, and hard bounds at the range itself:

| nuisance | model value scaled | range |
|---|---|---|
| bulk_modulus | oil.bulk_modulus | +-10 % |
| valve_cda | valves.cd_area_max (1a and 1b) | +-5 % |
| pfcv_friction | pfcv.friction (fs0) | +-15 % |
| poppet_mass | pfcv.mass | +-10 % |
| load_mass | the sidecar's load mass (calibration.load_mass_scale) | +-3 % |

A nuisance is fitted only in the scenarios where it can act (valve CdA and
load mass do nothing with valves 1a/1b shut and the joint at rest) and only
where the data identify it (see :func:`identifiable`).

Pressure-sensor offsets (+-0.05 MPa) are linear in the residual, so they are
not search parameters: for every simulation the offset of each pressure
channel is the mean residual over the fitted window (profiled out, a
variable-projection step), shrunk by its prior (sd 0.025 MPa) and clipped to
the range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hydrobiped.params import Model
from hydrobiped.runlog import OFFSET_FIELDS

__all__ = ["Nuisance", "NUISANCES", "OFFSET_RANGE_MPA", "OFFSET_FIELDS",
           "apply_nuisances", "get_nuisance", "identifiable", "profile_offsets"]

OFFSET_RANGE_MPA = 0.05
OFFSET_PRIOR_SD_MPA = OFFSET_RANGE_MPA / 2.0
# a nuisance whose posterior sd after the `none` fit is above this share of
# its prior sd is held at the nominal value (the data hardly inform it)
IDENTIFIABLE_SHRINK = 0.7


@dataclass(frozen=True)
class Nuisance:
    name: str
    field: str                 # dotted model field multiplied by the factor
    rel_range: float           # published relative half-range
    scenarios: tuple[str, ...]
    doc: str = ""

    @property
    def bounds(self) -> tuple[float, float]:
        """Bounds of the log factor."""
        return math.log(1.0 - self.rel_range), math.log(1.0 + self.rel_range)

    @property
    def prior_sd(self) -> float:
        """Prior standard deviation of the log factor (half the range)."""
        return 0.5 * math.log(1.0 + self.rel_range)


BOTH = ("valves-closed", "bench-open-loop")
NUISANCES: tuple[Nuisance, ...] = (
    Nuisance("bulk_modulus", "oil.bulk_modulus", 0.10, BOTH, "effective bulk modulus"),
    Nuisance("valve_cda", "valves.cd_area_max", 0.05, ("bench-open-loop",),
             "valve 1a/1b Cd A_max"),
    Nuisance("pfcv_friction", "pfcv.friction", 0.15, BOTH, "PFCV static friction fs0"),
    Nuisance("poppet_mass", "pfcv.mass", 0.10, BOTH, "PFCV poppet mass"),
    Nuisance("load_mass", "calibration.load_mass_scale", 0.03, ("bench-open-loop",),
             "load mass over the sidecar's nominal"),
)


def get_nuisance(name: str) -> Nuisance:
    for n in NUISANCES:
        if n.name == name:
            return n
    raise KeyError(name)


def _value(model: Model, field: str) -> float:
    sec, _, fld = field.partition(".")
    return float(getattr(getattr(model, sec), fld))


def apply_nuisances(model: Model, scales: dict[str, float],
                    offsets: dict[str, float] | None = None) -> Model:
    """The model with the rig constants scaled and the pressure offsets (MPa,
    on top of the model's own) set in its calibration section."""
    kw = {}
    for name, s in scales.items():
        n = get_nuisance(name)
        kw[n.field] = _value(model, n.field) * float(s)
    for col, v in (offsets or {}).items():
        f = "calibration." + OFFSET_FIELDS[col]
        kw[f] = _value(model, f) + float(v) * 1e6
    return model.replace(**kw) if kw else model


def identifiable(post_sd: float, n: Nuisance) -> bool:
    """Whether the data inform a nuisance: its posterior sd (log factor)
    is clearly below its prior sd."""
    return math.isfinite(post_sd) and post_sd < IDENTIFIABLE_SHRINK * n.prior_sd


def profile_offsets(resid_mpa: np.ndarray, noise_mpa: np.ndarray) -> np.ndarray:
    """Offsets (MPa) that minimise the penalised squared residual per column:
    the mean of ``meas - sim`` shrunk by the prior, clipped to the range.
    ``resid_mpa``: (n, k) measured minus simulated; ``noise_mpa``: (k,)."""
    n = resid_mpa.shape[0]
    shrink = n / (n + (noise_mpa / OFFSET_PRIOR_SD_MPA) ** 2)
    o = shrink * np.mean(resid_mpa, axis=0)
    return np.clip(o, -OFFSET_RANGE_MPA, OFFSET_RANGE_MPA)
