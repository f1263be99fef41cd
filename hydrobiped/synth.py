"""Synthetic measured data (SPEC section 3 format) from the project's model.

Two scenarios:

``valves-closed``
    Valves 1a/1b shut, joint at rest at 0 deg, pump speed a sine with rising
    amplitude (300 -> 2000 rpm) and frequency (0.2 -> 1 Hz), the Fig. 7
    pattern of :func:`hydrobiped.bench.valves_closed_inputs`.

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

The true effect values and the nuisance mismatch are written to the sidecar
under ``synthetic`` (for people; ``diagnose`` never reads that key).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .bench import valves_closed_inputs
from .dataset import Dataset
from .effects import SCENARIOS, apply_effect, get_effect
from .params import Model
from .replay import replay

__all__ = ["SCENARIOS", "scenario_inputs", "open_loop_inputs", "make_dataset",
           "JOINT_NOISE_DEG", "SPEED_NOISE_RPM", "DEFAULT_NOISE_MPA"]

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


def make_dataset(model: Model, scenario: str, effects: dict | None = None,
                 noise_mpa: float = DEFAULT_NOISE_MPA, seed: int = 0,
                 duration: float = 12.0, dt: float = 1e-3,
                 bulk_scale: float = 1.0, path: str | Path = "<synthetic>"):
    """Simulate a scenario with effects switched on and add sensor noise.

    ``effects``: {effect name: {SPEC parameter name: SI value}}.
    ``bulk_scale``: multiplies the oil bulk modulus of the data's model (a
    nuisance mismatch against the nominal model).
    Returns (columns dict, sidecar dict, the data's model).
    """
    t, u = scenario_inputs(scenario, duration, dt)
    m = model
    for name, vals in (effects or {}).items():
        m = apply_effect(m, get_effect(name), vals)
    if bulk_scale != 1.0:
        m = m.replace(**{"oil.bulk_modulus": model.oil.bulk_modulus * bulk_scale})
    cols = {"time_s": t, "pump_speed_cmd_rpm": u[:, 0],
            "valve_1a_cmd": u[:, 1], "valve_1b_cmd": u[:, 2]}
    side = {"rig": "reference-bench", "load_mass_kg": m.load.mass,
            "load_arm_m": m.load.arm, "oil_temp_c": m.oil.temperature,
            "joint0_deg": 0.0}
    ds = Dataset(Path(path), dict(cols), dict(side))
    tr = replay(ds, m)
    rng = np.random.default_rng(seed)
    nt = t.size
    for col, sig in (("p_a_mpa", tr.p_a), ("p_b_mpa", tr.p_b),
                     ("p_cap_mpa", tr.p_c), ("p_rod_mpa", tr.p_r)):
        cols[col] = sig / 1e6 + noise_mpa * rng.standard_normal(nt)
    cols["joint_deg"] = np.degrees(tr.theta) + JOINT_NOISE_DEG * rng.standard_normal(nt)
    cols["pump_speed_rpm"] = tr.n + SPEED_NOISE_RPM * rng.standard_normal(nt)
    eff_txt = ", ".join(f"{k}=" + ",".join(f"{v:g}" for v in d.values())
                        for k, d in (effects or {}).items()) or "none"
    side["description"] = (f"synthetic {scenario}, {duration:g} s at {1 / dt:g} Hz, "
                           f"effects: {eff_txt}, pressure noise {noise_mpa:g} MPa")
    side["synthetic"] = {"scenario": scenario, "effects": effects or {},
                         "noise_mpa": noise_mpa, "joint_noise_deg": JOINT_NOISE_DEG,
                         "speed_noise_rpm": SPEED_NOISE_RPM, "seed": seed,
                         "bulk_modulus_scale": bulk_scale}
    return cols, side, m
