"""Replay: simulate a measured dataset's inputs with a model (docs/model.md, Data format).

The initial state is the data format's: at rest, pump stopped, joint at ``joint0_deg``,
the load held statically (theta0 > 0: rod chamber and node A; theta0 < 0: cap
chamber and node B), poppet at ``pfcv_y0_mm`` when the sidecar gives it,
otherwise at the seat that static state implies (0, or Lx for theta0 < 0).
Then a short settle (default 0.1 s, joint held) at the first sample's inputs
lets the pressures agree with the valve and pump commands, and the bench is
simulated over the dataset's own time stamps with the commands interpolated
linearly between samples.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hydrobiped.hydraulics.openloop import Trace, settle, simulate, static_state
from hydrobiped.ident.dataset import Dataset
from hydrobiped.params import Model
from hydrobiped.runlog import COLUMNS, OFFSET_FIELDS

__all__ = ["model_for_dataset", "replay", "simulated_columns", "SETTLE_S"]

SETTLE_S = 0.1


def model_for_dataset(model: Model, ds: Dataset) -> Model:
    """Apply the sidecar's load and oil temperature to the model (the load
    mass times the model's calibrated ``load_mass_scale``, 1 by default)."""
    side = ds.sidecar
    load = model.load
    if "load_mass_kg" in side:
        load = dataclasses.replace(load, mass=float(side["load_mass_kg"]))
    if model.calibration.load_mass_scale != 1.0:
        load = dataclasses.replace(load, mass=load.mass * model.calibration.load_mass_scale)
    if "load_arm_m" in side:
        load = dataclasses.replace(load, arm=float(side["load_arm_m"]))
    oil = model.oil
    if "oil_temp_c" in side:
        oil = dataclasses.replace(oil, temperature=float(side["oil_temp_c"]))
    return dataclasses.replace(model, load=load, oil=oil)


def initial_state(model: Model, ds: Dataset, settle_s: float = SETTLE_S) -> np.ndarray:
    z0 = static_state(model, ds.joint0, ds.pfcv_y0)
    return settle(model, z0, ds.inputs()[0], settle_s)


def replay(ds: Dataset, model: Model, settle_s: float = SETTLE_S) -> Trace:
    """Simulate the dataset's inputs; returns the sampled plant trace."""
    m = model_for_dataset(model, ds)
    u = ds.inputs()
    z0 = initial_state(m, ds, settle_s)
    t = ds.t - ds.t[0]
    tr = simulate(m, t, u, z0)
    tr.t = ds.t.copy()
    return tr


def simulated_columns(ds: Dataset, tr: Trace, model: Model | None = None) -> dict[str, np.ndarray]:
    """The dataset's column names, filled with simulated values (inputs
    copied); pressures plus the model's calibrated sensor offsets when given."""
    cal = model.calibration if model is not None else None
    sim = {}
    for c in COLUMNS:
        if c.trace is None or c.name == "pfcv_y_mm":
            continue
        si = getattr(tr, c.trace)
        if cal is not None and c.name in OFFSET_FIELDS:
            si = si + getattr(cal, OFFSET_FIELDS[c.name])
        sim[c.name] = si * c.scale
    out = {}
    for name in ds.columns:
        out[name] = sim[name] if name in sim else ds.columns[name]
    for name in ("p_cap_mpa", "p_rod_mpa", "joint_deg", "pump_speed_rpm"):
        out.setdefault(name, sim[name])
    return out
