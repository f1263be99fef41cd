"""Typed, unit-annotated parameter set of the hydraulic circuit and bench.

One source of truth: every physical constant of the reference circuit and the
reference bench (docs/model.md, Circuit and Bench) lives in a TOML file under ``models/``;
this module reads it, converts every value to SI and checks its range.

File keys carry their unit as a suffix (``bore_mm``, ``set_pressure_mpa``,
``override_l_per_min_per_mpa``); the dataclass attributes hold SI values
(m, m^2, m^3, Pa, kg, N, s).  A missing key keeps its default (the reference value);
an unknown key or section, a value of the wrong type or out of range raises
:class:`ModelFileError` naming the file, section and key.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydrobiped.errors import UserError

__all__ = [
    "ModelFileError",
    "Model",
    "load_model",
    "base_path",
    "default_model_path",
    "models_dir",
    "dump_model",
]


class ModelFileError(UserError, ValueError):
    """A model file is unreadable or holds a bad value (message names the key)."""


# Conversion factor from the unit used in the file to SI.
_L_PER_MIN_PER_MPA = 1e-3 / 60.0 / 1e6  # (m^3/s)/Pa
UNIT = {
    "": 1.0,
    "mm": 1e-3,
    "mm2": 1e-6,
    "mm3": 1e-9,
    "m": 1.0,
    "cm3_per_rev": 1e-6,
    "mpa": 1e6,
    "kpa": 1e3,
    "l_per_min_per_mpa": _L_PER_MIN_PER_MPA,
    "rpm": 1.0,
    "kg": 1.0,
    "n": 1.0,
    "s": 1.0,
    "n_s_per_m": 1.0,
    "n_per_m": 1.0,
    "n_m_s_per_rad": 1.0,
    "kg_m2": 1.0,
    "kg_per_m3": 1.0,
    "m_per_s2": 1.0,
    "cst": 1e-6,
    "c": 1.0,
    "deg": math.pi / 180.0,
    "m3_per_s_pa": 1.0,
}


def q(default: float, unit: str, lo: float = -math.inf, hi: float = math.inf,
      doc: str = "", lo_open: bool = False, units: dict | None = None):
    """A physical quantity field: ``default`` is given in the file unit;
    ``units`` maps unit names to SI factors (default :data:`UNIT`)."""
    scale = (units or UNIT)[unit]
    return field(default=default * scale,
                 metadata={"unit": unit, "scale": scale, "lo": lo, "hi": hi, "doc": doc,
                           "lo_open": lo_open})


# --------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Pump:
    displacement: float = q(1.6, "cm3_per_rev", 0, lo_open=True, doc="ideal, no leakage")
    speed_limit: float = q(6000.0, "rpm", 0, lo_open=True, doc="command clipped to +-limit")


@dataclass(frozen=True)
class Relief:
    set_pressure: float = q(21.0, "mpa", 0)
    override: float = q(8.0, "l_per_min_per_mpa", 0, lo_open=True,
                        doc="Q = G*max(0, p - p_set)")


@dataclass(frozen=True)
class Cylinder:
    bore: float = q(25.0, "mm", 0, lo_open=True)
    rod: float = q(16.0, "mm", 0, lo_open=True)
    stroke: float = q(132.0, "mm", 0, lo_open=True)
    end_stop_stiffness: float = q(1e7, "n_per_m", 0)
    end_stop_damping: float = q(1e4, "n_s_per_m", 0)

    @property
    def cap_area(self) -> float:
        return math.pi / 4.0 * self.bore ** 2

    @property
    def rod_area(self) -> float:
        """Annulus (rod-side) area A_r."""
        return math.pi / 4.0 * (self.bore ** 2 - self.rod ** 2)

    @property
    def alpha(self) -> float:
        return self.rod_area / self.cap_area


@dataclass(frozen=True)
class Volumes:
    node_a: float = q(9651.0, "mm3", 0, lo_open=True, doc="pump port A hose (300 mm)")
    node_b: float = q(9651.0, "mm3", 0, lo_open=True, doc="pump port B hose (300 mm)")
    cap_hose: float = q(32170.0, "mm3", 0, doc="1000 mm hose, valve 1b to cap")
    rod_hose: float = q(32170.0, "mm3", 0, doc="1000 mm hose, valve 1a to rod side")
    cap_dead: float = q(1000.0, "mm3", 0, doc="cap port dead volume")
    rod_dead: float = q(1000.0, "mm3", 0, doc="rod port dead volume")


@dataclass(frozen=True)
class Oil:
    bulk_modulus: float = q(111.3, "mpa", 0, lo_open=True, doc="effective, every node")
    density: float = q(870.0, "kg_per_m3", 0, lo_open=True)
    temperature: float = q(25.0, "c", -40, 200)
    viscosity_40c: float = q(14.68, "cst", 0, lo_open=True)
    viscosity_100c: float = q(3.717, "cst", 0, lo_open=True)
    pressure_floor: float = q(-0.09, "mpa", -0.1013, 0, doc="cavitation floor (gauge)")

    def kinematic_viscosity(self, temp_c: float | None = None) -> float:
        """ASTM D341 (Walther) through the 40 and 100 degC points, m^2/s.

        Kept for extensions; no law of the nominal model uses it.
        """
        t = self.temperature if temp_c is None else temp_c

        def ww(nu_m2s: float) -> float:
            return math.log10(math.log10(nu_m2s * 1e6 + 0.7))

        t1, t2 = 40.0 + 273.15, 100.0 + 273.15
        w1, w2 = ww(self.viscosity_40c), ww(self.viscosity_100c)
        b = (w1 - w2) / (math.log10(t2) - math.log10(t1))
        a = w1 + b * math.log10(t1)
        w = a - b * math.log10(t + 273.15)
        return (10.0 ** (10.0 ** w) - 0.7) * 1e-6


@dataclass(frozen=True)
class Valves:
    cd_area_max: float = q(1.738, "mm2", 0, doc="valves 1a/1b: 5 L/min at 1 MPa")
    dp_critical: float = q(2.0, "kpa", 0, lo_open=True,
                           doc="laminar-turbulent smoothing of every orifice")


@dataclass(frozen=True)
class PFCV:
    ball_diameter: float = q(10.0, "mm", 0, lo_open=True)
    rod_diameter: float = q(3.0, "mm", 0)
    seat_diameter: float = q(5.0, "mm", 0, lo_open=True)
    stroke: float = q(2.0, "mm", 0, lo_open=True)
    mass: float = q(20.0, "kg", 0, lo_open=True, doc="identified effective mass (Table II)")
    viscous: float = q(100.0, "n_s_per_m", 0, doc="B_f (assumption)")
    friction: float = q(1.138, "n", 0, doc="fs0, static = kinetic (Karnopp)")
    cd: float = q(0.7, "", 0, 1)
    tank_passage_diameter: float = q(2.0, "mm", 0, lo_open=True)

    @property
    def ball_area(self) -> float:
        return math.pi / 4.0 * self.ball_diameter ** 2

    @property
    def seat_annulus_area(self) -> float:
        return math.pi / 4.0 * (self.seat_diameter ** 2 - self.rod_diameter ** 2)

    @property
    def tank_passage_area(self) -> float:
        return math.pi / 4.0 * self.tank_passage_diameter ** 2


@dataclass(frozen=True)
class Linkage:
    """Planar four-bar of the reference bench (docs/model.md, Bench), coordinates in the
    bench plane, x right, y up."""
    output_pivot_x: float = q(0.0, "mm")
    output_pivot_y: float = q(0.0, "mm")
    crank_pivot_x: float = q(-120.0, "mm")
    crank_pivot_y: float = q(0.0, "mm")
    crank_length: float = q(60.0, "mm", 0, lo_open=True, doc="input crank a")
    output_crank_length: float = q(40.0, "mm", 0, lo_open=True, doc="output crank b")
    coupler_length: float = q(math.sqrt(14800.0), "mm", 0, lo_open=True, doc="c")
    cylinder_base_x: float = q(-386.0, "mm")
    cylinder_base_y: float = q(60.0, "mm")
    cylinder_length_offset: float = q(200.0, "mm", 0, doc="x = L - offset")
    theta_min: float = q(-60.0, "deg", doc="working range")
    theta_max: float = q(45.0, "deg", doc="working range")


@dataclass(frozen=True)
class Load:
    mass: float = q(10.0, "kg", 0)
    arm: float = q(0.4, "m", 0)
    inertia: float = q(0.05, "kg_m2", 0, doc="I0, besides M*l^2")
    damping: float = q(0.5, "n_m_s_per_rad", 0)
    gravity: float = q(9.81, "m_per_s2", 0)


@dataclass(frozen=True)
class Effects:
    """docs/model.md, Effect catalogue effect catalog; all zero in the nominal model."""
    internal_leakage: float = q(0.0, "m3_per_s_pa", 0, doc="C_il, C -> R")
    pump_leakage: float = q(0.0, "m3_per_s_pa", 0, doc="C_pl, A -> B")
    entrained_air: float = q(0.0, "", 0, 0.5, doc="x0 at atmospheric pressure")
    cylinder_friction_coulomb: float = q(0.0, "n", 0, doc="F_c (tanh, 1 mm/s)")
    cylinder_friction_viscous: float = q(0.0, "n_s_per_m", 0, doc="b_c")
    motor_lag: float = q(0.0, "s", 0, doc="tau_m, first-order lag of pump speed")


@dataclass(frozen=True)
class Sensors:
    """Sensor imperfections seen by controllers (not by the plant)."""
    pressure_noise: float = q(0.0, "mpa", 0, doc="white, standard deviation")
    pressure_offset: float = q(0.0, "mpa")
    pressure_quantum: float = q(0.0, "mpa", 0, doc="0 = no quantisation")
    angle_noise: float = q(0.0, "deg", 0)
    angle_offset: float = q(0.0, "deg")
    angle_quantum: float = q(0.0, "deg", 0)
    speed_noise: float = q(0.0, "rpm", 0)


@dataclass(frozen=True)
class Calibration:
    """Calibration of a particular rig (written by ``diagnose --write-model``;
    all neutral by default): the load-mass factor over the dataset's stated
    nominal and the constant offsets of the pressure sensors, which a replay
    adds to the simulated pressures."""
    load_mass_scale: float = q(1.0, "", 0, lo_open=True,
                               doc="x the load mass the dataset's sidecar states")
    p_a_offset: float = q(0.0, "mpa", doc="p_A sensor offset")
    p_b_offset: float = q(0.0, "mpa", doc="p_B sensor offset")
    p_cap_offset: float = q(0.0, "mpa", doc="p_cap sensor offset")
    p_rod_offset: float = q(0.0, "mpa", doc="p_rod sensor offset")


@dataclass(frozen=True)
class Integration:
    control_period: float = q(1e-3, "s", 0, lo_open=True, doc="plant step dt default")
    max_substep: float = q(2.5e-5, "s", 0, 1e-4, lo_open=True,
                           doc="internal explicit sub-step (Heun stability limit ~36 us)")
    implicit_substep: float = q(0.0, "s", 0, 1e-2,
                                doc="0: the explicit scheme (reference); > 0: the implicit "
                                    "TR-BDF2 scheme with sub-steps of at most this")


SECTIONS: dict[str, type] = {
    "pump": Pump,
    "pump_relief": Relief,
    "variable_relief": Relief,
    "cylinder": Cylinder,
    "volumes": Volumes,
    "oil": Oil,
    "valves": Valves,
    "pfcv": PFCV,
    "linkage": Linkage,
    "load": Load,
    "effects": Effects,
    "sensors": Sensors,
    "calibration": Calibration,
    "integration": Integration,
}

_VRV_DEFAULT = dict(set_pressure=4.0e6)


@dataclass(frozen=True)
class Model:
    """Complete parameter set (SI). ``source`` is the file it came from."""
    pump: Pump = field(default_factory=Pump)
    pump_relief: Relief = field(default_factory=Relief)
    variable_relief: Relief = field(default_factory=lambda: Relief(**_VRV_DEFAULT))
    cylinder: Cylinder = field(default_factory=Cylinder)
    volumes: Volumes = field(default_factory=Volumes)
    oil: Oil = field(default_factory=Oil)
    valves: Valves = field(default_factory=Valves)
    pfcv: PFCV = field(default_factory=PFCV)
    linkage: Linkage = field(default_factory=Linkage)
    load: Load = field(default_factory=Load)
    effects: Effects = field(default_factory=Effects)
    sensors: Sensors = field(default_factory=Sensors)
    calibration: Calibration = field(default_factory=Calibration)
    integration: Integration = field(default_factory=Integration)
    name: str = "reference-bench"
    source: str = ""

    def replace(self, **sections: Any) -> "Model":
        """Copy with whole sections or dotted fields replaced.

        ``m.replace(effects={"motor_lag": 0.02})`` or
        ``m.replace(**{"oil.bulk_modulus": 90e6})`` (values in SI).
        """
        out = self
        for key, val in sections.items():
            sec, _, fld = key.partition(".")
            if sec not in SECTIONS:
                raise KeyError(f"unknown section {sec!r}")
            cur = getattr(out, sec)
            if fld:
                cur = dataclasses.replace(cur, **{fld: val})
            elif isinstance(val, dict):
                cur = dataclasses.replace(cur, **val)
            else:
                cur = val
            out = dataclasses.replace(out, **{sec: cur})
        return out


def models_dir() -> Path:
    """The package's model files (``hydrobiped/models/``, installed as package
    data); every path to a bundled model file is built from this."""
    return Path(__file__).resolve().parent / "models"


def default_model_path() -> Path:
    return models_dir() / "reference_bench.toml"


def field_key(f: dataclasses.Field) -> str:
    """The file key of a field: its name with the unit suffix."""
    unit = f.metadata["unit"]
    return f"{f.name}_{unit}" if unit else f.name


def _check(where: str, f: dataclasses.Field, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelFileError(f"{where}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ModelFileError(f"{where}: value must be finite, got {value!r}")
    lo, hi = f.metadata["lo"], f.metadata["hi"]
    if v < lo or v > hi or (f.metadata["lo_open"] and v <= lo):
        bound = f"> {lo:g}" if f.metadata["lo_open"] else f">= {lo:g}"
        raise ModelFileError(f"{where}: {v:g} out of range (must be {bound} and <= {hi:g})")
    return v * f.metadata["scale"]


def section_from(where: str, cls: type, table: Any, base: Any) -> Any:
    """Replace the fields of ``base`` (a section dataclass) named in ``table``
    (file keys with unit suffixes), checked and converted to SI."""
    if not isinstance(table, dict):
        raise ModelFileError(f"{where}: expected a table")
    fields = {field_key(f): f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in table.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ModelFileError(f"{where}.{key}: unknown key (known: {known})")
        f = fields[key]
        kwargs[f.name] = _check(f"{where}.{key}", f, value)
    return dataclasses.replace(base, **kwargs)


def model_from_dict(data: dict, where: str = "<model>", base: Model | None = None) -> Model:
    """Build a :class:`Model` from a parsed TOML document."""
    model = base or Model()
    top = {}
    for sec, table in data.items():
        if sec == "name":
            if not isinstance(table, str):
                raise ModelFileError(f"{where}: name: expected a string")
            top["name"] = table
            continue
        if sec == "base":
            continue
        if sec not in SECTIONS:
            raise ModelFileError(f"{where}: [{sec}]: unknown section "
                                 f"(known: {', '.join(SECTIONS)})")
        top[sec] = section_from(f"{where}: [{sec}]", SECTIONS[sec], table,
                                 getattr(model, sec))
    model = dataclasses.replace(model, **top)
    _check_consistency(where, model)
    return model


def _check_consistency(where: str, m: Model) -> None:
    if m.cylinder.rod >= m.cylinder.bore:
        raise ModelFileError(f"{where}: [cylinder] rod_mm must be smaller than bore_mm")
    if m.pfcv.rod_diameter >= m.pfcv.seat_diameter:
        raise ModelFileError(f"{where}: [pfcv] rod_diameter_mm must be smaller than "
                             "seat_diameter_mm")
    if m.linkage.theta_min >= m.linkage.theta_max:
        raise ModelFileError(f"{where}: [linkage] theta_min_deg must be below theta_max_deg")


def read_toml(p: Path, what: str, error=None) -> tuple[dict, str]:
    """(parsed TOML, text) of the file ``p``; a one-line ``error`` (default
    :class:`ModelFileError`) naming the file when it cannot be read or parsed.
    ``what`` names the kind of file in the message ("model file", ...)."""
    error = error or ModelFileError
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror})") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML ({exc})") from None


def base_path(where: str, p: Path, data: dict) -> Path | None:
    """The file named by a parameter file's ``base = "..."`` key (next to
    ``p``, else a bundled model file of that name); None without one."""
    if "base" not in data:
        return None
    if not isinstance(data["base"], str):
        raise ModelFileError(f"{where}: base: expected a file name")
    bpath = (p.parent / data["base"]).resolve()
    if not bpath.exists() and (models_dir() / data["base"]).exists():
        bpath = models_dir() / data["base"]      # a bundled file, from anywhere
    if bpath == p.resolve():
        raise ModelFileError(f"{where}: base: a file cannot be its own base")
    return bpath


def load_model(path: str | Path | None = None) -> Model:
    """Load a model file (default: ``models/reference_bench.toml``).

    A file may name ``base = "other.toml"`` (relative to itself, or else a
    bundled model file of that name) whose values it then overrides; keys it
    omits keep the reference defaults otherwise.
    """
    p = Path(path) if path is not None else default_model_path()
    where = str(p)
    data, text = read_toml(p, "model file")
    bpath = base_path(where, p, data)
    base = load_model(bpath) if bpath is not None else None
    model = model_from_dict(data, where, base)
    return dataclasses.replace(model, source=text)


def dump_model(model: Model, header: str = "") -> str:
    """Serialise a model to TOML text in file units (loads back to the same values to 15 digits)."""
    lines = []
    if header:
        lines += [f"# {ln}" if ln else "#" for ln in header.splitlines()]
    lines.append(f'name = "{model.name}"')
    for sec, cls in SECTIONS.items():
        lines.append("")
        lines.append(f"[{sec}]")
        obj = getattr(model, sec)
        for f in dataclasses.fields(cls):
            val = float(f"{getattr(obj, f.name) / f.metadata['scale']:.15g}")
            doc = f.metadata["doc"]
            lines.append(f"{field_key(f)} = {val!r}" + (f"  # {doc}" if doc else ""))
    return "\n".join(lines) + "\n"
