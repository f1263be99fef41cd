"""Synthetic measured data (docs/model.md, Data format format) from the project's model.

Two scenarios:

``valves-closed``
    Valves 1a/1b shut, joint at rest at 0 deg, pump speed a sine with rising
    amplitude (300 -> 2000 rpm) and frequency (0.2 -> 1 Hz), the Fig. 7
    pattern of :func:`hydrobiped.hydraulics.openloop.valves_closed_inputs`.

``bench-open-loop``
    Valves open, pendulum load (10 kg at 0.4 m), joint starting at rest at
    0 deg, and a zero-mean pump speed pattern: a sum of four cosines
    (0.23, 0.61, 1.37 and 2.9 Hz; 280, 200, 140 and 80 rpm) under a
    half-cosine fade-in over the first 1.5 s.  Cosines (not sines) keep the
    displaced volume, the integral of the speed, near zero-mean; the fade-in
    avoids a step.  The pattern crosses zero speed often (PFCV switches in
    the 300-700 rpm band), excites the 2-3 Hz oil-column resonance a little
    and keeps the joint inside the working range -60..+45 deg: measured over
    12 s with the nominal model (bulk modulus x0.95 and x1.05) it spans
    -23..+39 deg, and with any catalog effect at the top of its plausible
    range -23..+39 deg as well (friction: -13..+9 deg)
    (``tests/test_make_data.py`` checks the range).

Measured channels: p_a, p_b, p_cap, p_rod (MPa, Gaussian noise of standard
deviation ``noise_mpa``, default 0.02), joint_deg (Gaussian noise 0.02 deg,
fixed), pump_speed_rpm (the actual speed, after the motor lag when that is on;
Gaussian noise 2 rpm, fixed), plus the commands (pump speed, valve openings,
noise-free).  The noise is seeded (``numpy.random.default_rng(seed)``).

Bench-like data (issue 13): the rig's constants may be scaled off the model
file's nominal (``rig``: bulk modulus, valve CdA, PFCV fs0, poppet mass,
load mass; the sidecar keeps stating the nominal load mass), the pressure
sensors may carry constant offsets, the noise may be coloured (first-order
Gauss-Markov, correlation time ``noise_tau``) and the data's model may use
its own, finer integration sub-step (``max_substep``) so that the data are not
made by exactly the simulator that fits them.

The true effect values, rig constants, offsets and noise are written to the
sidecar under ``synthetic`` (for people; ``diagnose`` never reads that key).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hydrobiped.hydraulics.openloop import valves_closed_inputs
from hydrobiped.ident.dataset import Dataset
from hydrobiped.ident.effects import SCENARIOS, apply_effect, get_effect
from hydrobiped.params import Model
from hydrobiped.ident.replay import replay
from hydrobiped.runlog import COLUMN, PRESSURE_COLUMNS

__all__ = ["SCENARIOS", "scenario_inputs", "open_loop_inputs", "make_dataset",
           "JOINT_NOISE_DEG", "SPEED_NOISE_RPM", "DEFAULT_NOISE_MPA", "RIG_CONSTANTS",
           "rig_model", "coloured_noise"]

JOINT_NOISE_DEG = 0.02
SPEED_NOISE_RPM = 2.0
DEFAULT_NOISE_MPA = 0.02

_OL_FREQ = (0.23, 0.61, 1.37, 2.9)
_OL_AMP = (280.0, 200.0, 140.0, 80.0)
_OL_PHASE = (0.0, 1.1, 2.3, 0.7)
_OL_FADE_S = 1.5


def open_loop_inputs(duration: float = 12.0, dt: float = 1e-3):
    """The bench-open-loop pattern (valves open); returns (t, u)."""
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    n = np.zeros_like(t)
    for f, a, ph in zip(_OL_FREQ, _OL_AMP, _OL_PHASE):
        w = 2.0 * math.pi * f
        n += a * np.cos(w * t + ph)
    fade = np.where(t < _OL_FADE_S, 0.5 * (1.0 - np.cos(math.pi * t / _OL_FADE_S)), 1.0)
    u = np.zeros((t.size, 3))
    u[:, 0] = n * fade
    u[:, 1] = 1.0
    u[:, 2] = 1.0
    return t, u


def scenario_inputs(scenario: str, duration: float = 12.0, dt: float = 1e-3):
    """(t, u) of a scenario; ``u`` columns: pump speed cmd rpm, valve 1a, valve 1b."""
    if scenario == "valves-closed":
        return valves_closed_inputs(duration, dt)
    if scenario == "bench-open-loop":
        return open_loop_inputs(duration, dt)
    raise ValueError(f"unknown scenario {scenario!r} (known: {', '.join(SCENARIOS)})")


# calibration constants the data's rig may have off the model file's nominal:
# name -> model field scaled (load mass: the sidecar keeps stating the nominal)
RIG_CONSTANTS = {
    "bulk_modulus": "oil.bulk_modulus",
    "valve_cda": "valves.cd_area_max",
    "pfcv_friction": "pfcv.friction",
    "poppet_mass": "pfcv.mass",
    "load_mass": "load.mass",
}


def coloured_noise(rng, n: int, sigma: float, tau: float, dt: float) -> np.ndarray:
    """Gaussian noise of standard deviation ``sigma``; first-order
    Gauss-Markov with correlation time ``tau`` (s; 0 = white, the same draws).
    Stationary from the first sample."""
    w = rng.standard_normal(n)
    if tau <= 0.0:
        return sigma * w
    phi = math.exp(-dt / tau)
    c = math.sqrt(1.0 - phi * phi)
    x = np.empty(n)
    x[0] = w[0]
    for k in range(1, n):
        x[k] = phi * x[k - 1] + c * w[k]
    return sigma * x


def rig_model(model: Model, effects: dict | None, rig: dict | None,
              max_substep: float | None = None) -> Model:
    """The data's model: effects on, rig constants scaled, own sub-step."""
    m = model
    for name, vals in (effects or {}).items():
        m = apply_effect(m, get_effect(name), vals)
    kw = {}
    for name, scale in (rig or {}).items():
        if name not in RIG_CONSTANTS:
            raise ValueError(f"unknown rig constant {name!r} "
                             f"(known: {', '.join(RIG_CONSTANTS)})")
        sec, _, fld = RIG_CONSTANTS[name].partition(".")
        kw[RIG_CONSTANTS[name]] = getattr(getattr(model, sec), fld) * float(scale)
    if max_substep is not None:
        kw["integration.max_substep"] = float(max_substep)
    return m.replace(**kw) if kw else m


def make_dataset(model: Model, scenario: str, effects: dict | None = None,
                 noise_mpa: float = DEFAULT_NOISE_MPA, seed: int = 0,
                 duration: float = 12.0, dt: float = 1e-3,
                 bulk_scale: float = 1.0, path: str | Path = "<synthetic>", *,
                 rig: dict | None = None, offsets_mpa: dict | None = None,
                 noise_tau: float = 0.0, joint_noise_deg: float = JOINT_NOISE_DEG,
                 max_substep: float | None = None):
    """Simulate a scenario with effects switched on and add sensor noise.

    ``effects``: {effect name: {catalogue parameter name: SI value}}.
    ``bulk_scale``: multiplies the oil bulk modulus of the data's model (a
    nuisance mismatch against the nominal model); ``rig``: {name in
    :data:`RIG_CONSTANTS`: factor} for every rig constant (the sidecar still
    states the nominal load mass); ``offsets_mpa``: {pressure column: constant
    sensor offset}; ``noise_tau``: correlation time of the noise (s, 0 =
    white); ``max_substep``: the data model's own integration sub-step.
    Returns (columns dict, sidecar dict, the data's model).
    """
    t, u = scenario_inputs(scenario, duration, dt)
    rig = dict(rig or {})
    if bulk_scale != 1.0:
        rig["bulk_modulus"] = bulk_scale * rig.get("bulk_modulus", 1.0)
    m = rig_model(model, effects, rig, max_substep)
    cols = {"time_s": t, "pump_speed_cmd_rpm": u[:, 0],
            "valve_1a_cmd": u[:, 1], "valve_1b_cmd": u[:, 2]}
    side = {"rig": "reference-bench", "load_mass_kg": m.load.mass,
            "load_arm_m": m.load.arm, "oil_temp_c": m.oil.temperature,
            "joint0_deg": 0.0}
    tr = replay(Dataset(Path(path), dict(cols), dict(side)), m)
    side["load_mass_kg"] = model.load.mass
    _add_measurements(cols, tr, np.random.default_rng(seed), dt, noise_mpa, noise_tau,
                      joint_noise_deg, offsets_mpa or {})
    eff_txt = ", ".join(f"{k}=" + ",".join(f"{v:g}" for v in d.values())
                        for k, d in (effects or {}).items()) or "none"
    side["description"] = (f"synthetic {scenario}, {duration:g} s at {1 / dt:g} Hz, "
                           f"effects: {eff_txt}, pressure noise {noise_mpa:g} MPa")
    side["synthetic"] = {"scenario": scenario, "effects": effects or {},
                         "noise_mpa": noise_mpa, "joint_noise_deg": joint_noise_deg,
                         "speed_noise_rpm": SPEED_NOISE_RPM, "seed": seed,
                         "bulk_modulus_scale": rig.get("bulk_modulus", 1.0),
                         "rig": rig, "offsets_mpa": dict(offsets_mpa or {}),
                         "noise_tau_s": noise_tau,
                         "max_substep_s": m.integration.max_substep}
    return cols, side, m


def _add_measurements(cols, tr, rng, dt, noise_mpa, tau, joint_noise, offsets) -> None:
    """Measured channels: the plant's signals plus offsets and noise (the
    draw order of the original white-noise data is kept)."""
    nt = tr.t.size
    for col in PRESSURE_COLUMNS:
        sig = getattr(tr, COLUMN[col].trace)
        cols[col] = (sig / 1e6 + float(offsets.get(col, 0.0))
                     + coloured_noise(rng, nt, noise_mpa, tau, dt))
    cols["joint_deg"] = np.degrees(tr.theta) + coloured_noise(rng, nt, joint_noise, tau, dt)
    cols["pump_speed_rpm"] = tr.n + coloured_noise(rng, nt, SPEED_NOISE_RPM, tau, dt)
