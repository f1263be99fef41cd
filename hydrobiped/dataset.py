"""Measured-data format of SPEC section 3: reading, validation, writing.

A dataset is a CSV file with one header row of exact column names, one row
per sample, strictly increasing ``time_s``, and an optional JSON sidecar of
the same name with ``.json`` in place of ``.csv``.  Unknown columns and keys
are kept and ignored.

Validation (each failure raises :class:`DataError` with one line naming the
file, and the row or column): missing required column, empty file, a cell
that is not a number, NaN/inf, non-increasing time, pressures that look like
bar or Pa (|p| above 100 "MPa" in any pressure column), valve openings far
outside 0..1, an unknown ``rig``, a bad sidecar.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import UserError, atomic_output

__all__ = ["DataError", "Dataset", "read_dataset", "write_dataset", "REQUIRED",
           "OPTIONAL", "PRESSURE_COLUMNS", "KNOWN_RIGS"]

REQUIRED = ("time_s", "pump_speed_cmd_rpm", "p_a_mpa", "p_b_mpa")
OPTIONAL = ("valve_1a_cmd", "valve_1b_cmd", "p_cap_mpa", "p_rod_mpa", "joint_deg",
            "joint_demand_deg", "pump_speed_rpm")
PRESSURE_COLUMNS = ("p_a_mpa", "p_b_mpa", "p_cap_mpa", "p_rod_mpa")
KNOWN_RIGS = ("reference-bench",)
SIDECAR_NUMBERS = ("load_mass_kg", "load_arm_m", "oil_temp_c", "joint0_deg", "pfcv_y0_mm")
# Pressures on the reference circuit stay below the 21 MPa pump relief plus
# override; a column above this is in bar (x10) or Pa (x1e6).
PRESSURE_LIMIT_MPA = 100.0


class DataError(UserError):
    """A dataset violates SPEC section 3."""


@dataclass
class Dataset:
    path: Path
    columns: dict[str, np.ndarray]
    sidecar: dict = field(default_factory=dict)
    extra_columns: tuple[str, ...] = ()

    @property
    def t(self) -> np.ndarray:
        return self.columns["time_s"]

    def has(self, name: str) -> bool:
        return name in self.columns

    def get(self, name: str, default: float | None = None) -> np.ndarray:
        if name in self.columns:
            return self.columns[name]
        if default is None:
            raise KeyError(name)
        return np.full(self.t.shape, float(default))

    def inputs(self) -> np.ndarray:
        """(n, 3) array: pump speed command rpm, valve 1a, valve 1b (default 1)."""
        return np.column_stack([self.columns["pump_speed_cmd_rpm"],
                                self.get("valve_1a_cmd", 1.0),
                                self.get("valve_1b_cmd", 1.0)])

    @property
    def joint0(self) -> float:
        """Initial joint angle, rad."""
        return math.radians(float(self.sidecar.get("joint0_deg", 0.0)))

    @property
    def pfcv_y0(self) -> float | None:
        """Initial poppet position, m, or None when the sidecar does not say."""
        v = self.sidecar.get("pfcv_y0_mm")
        return None if v is None else float(v) * 1e-3

    def slice(self, start: int, stop: int) -> "Dataset":
        cols = {k: v[start:stop] for k, v in self.columns.items()}
        return Dataset(self.path, cols, dict(self.sidecar), self.extra_columns)


def sidecar_path(csv_path: Path) -> Path:
    return csv_path.with_suffix(".json")


def _read_sidecar(path: Path) -> dict:
    sp = sidecar_path(path)
    if not sp.exists():
        return {}
    try:
        data = json.loads(sp.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(f"{sp}: sidecar is not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise DataError(f"{sp}: sidecar must be a JSON object")
    rig = data.get("rig")
    if rig is not None and rig not in KNOWN_RIGS:
        raise DataError(f"{sp}: unknown rig {rig!r} (known: {', '.join(KNOWN_RIGS)})")
    for key in SIDECAR_NUMBERS:
        if key in data:
            v = data[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DataError(f"{sp}: {key} must be a finite number, got {v!r}")
    for key in ("load_mass_kg", "load_arm_m"):
        if key in data and data[key] < 0:
            raise DataError(f"{sp}: {key} must be >= 0, got {data[key]!r}")
    return data


def read_dataset(path: str | Path) -> Dataset:
    """Read and validate a dataset (CSV + optional sidecar)."""
    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise DataError(f"{p}: cannot read dataset ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise DataError(f"{p}: not a text CSV file") from None
    if not rows or not any(c.strip() for c in rows[0]):
        raise DataError(f"{p}: empty file (no header row)")
    header = [c.strip() for c in rows[0]]
    dup = {c for c in header if header.count(c) > 1}
    if dup:
        raise DataError(f"{p}: duplicate column {sorted(dup)[0]!r}")
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise DataError(f"{p}: missing required column {missing[0]!r} "
                        f"(required: {', '.join(REQUIRED)})")
    body = [r for r in rows[1:] if any(c.strip() for c in r)]
    if len(body) < 2:
        raise DataError(f"{p}: needs at least 2 data rows, found {len(body)}")
    known = [c for c in header if c in REQUIRED or c in OPTIONAL]
    idx = {c: header.index(c) for c in known}
    data = np.empty((len(body), len(known)))
    for i, r in enumerate(body):
        line = i + 2
        if len(r) != len(header):
            raise DataError(f"{p}: line {line}: {len(r)} fields, header has {len(header)}")
        for j, c in enumerate(known):
            cell = r[idx[c]].strip()
            try:
                v = float(cell)
            except ValueError:
                raise DataError(f"{p}: line {line}, column {c!r}: not a number: {cell!r}") \
                    from None
            if not math.isfinite(v):
                raise DataError(f"{p}: line {line}, column {c!r}: {cell} (NaN or infinite)")
            data[i, j] = v
    cols = {c: data[:, j].copy() for j, c in enumerate(known)}
    t = cols["time_s"]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0])
        raise DataError(f"{p}: line {k + 3}: time_s not strictly increasing "
                        f"({t[k]!r} then {t[k + 1]!r})")
    for c in PRESSURE_COLUMNS:
        if c in cols:
            peak = float(np.max(np.abs(cols[c])))
            if peak > PRESSURE_LIMIT_MPA:
                unit = "Pa" if peak > 1e4 else "bar"
                raise DataError(f"{p}: column {c!r} peaks at {peak:g}: looks like {unit}, "
                                "not MPa")
    for c in ("valve_1a_cmd", "valve_1b_cmd"):
        if c in cols and (cols[c].min() < -0.5 or cols[c].max() > 1.5):
            raise DataError(f"{p}: column {c!r} must be an opening 0..1 "
                            f"(found {cols[c].min():g}..{cols[c].max():g})")
    side = _read_sidecar(p)
    extra = tuple(c for c in header if c not in known)
    return Dataset(p, cols, side, extra)


def write_dataset(path: str | Path, columns: dict[str, np.ndarray], sidecar: dict | None = None,
                  fmt: str = "%.9g") -> None:
    """Write CSV (+ sidecar when given) atomically; columns in the given order."""
    p = Path(path)
    names = list(columns)
    arr = np.column_stack([np.asarray(columns[c], dtype=float) for c in names])
    if sidecar is not None:
        with atomic_output(sidecar_path(p)) as fh:
            json.dump(sidecar, fh, indent=2, sort_keys=True)
            fh.write("\n")
    with atomic_output(p) as fh:
        fh.write(",".join(names) + "\n")
        np.savetxt(fh, arr, delimiter=",", fmt=fmt)
