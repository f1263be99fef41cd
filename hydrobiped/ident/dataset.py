"""Measured-data format of docs/model.md, Data format: reading, validation, writing.

A dataset is a CSV file with one header row of exact column names, one row
per sample, strictly increasing ``time_s``, and an optional JSON sidecar of
the same name with ``.json`` in place of ``.csv``.  Unknown columns and keys
are kept and ignored.

Validation (each failure raises :class:`DataError` with one line naming the
file, and the row or column): missing required column, empty file, a cell
that is not a number, NaN/inf, non-increasing time, valve openings far
outside 0..1, an unknown ``rig``, a bad sidecar, and channels the model's
circuit cannot reach (pressures, joint angles, pump speeds; the error names
the likely unit mistake, see :mod:`hydrobiped.ident.plausible`).
"""

from __future__ import annotations

import contextlib
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hydrobiped.errors import UserError, atomic_path
from hydrobiped.runlog import PRESSURE_COLUMNS

__all__ = ["DataError", "Dataset", "read_dataset", "write_dataset", "REQUIRED",
           "OPTIONAL", "PRESSURE_COLUMNS", "KNOWN_RIGS"]

REQUIRED = ("time_s", "pump_speed_cmd_rpm", "p_a_mpa", "p_b_mpa")
OPTIONAL = ("valve_1a_cmd", "valve_1b_cmd", "p_cap_mpa", "p_rod_mpa", "joint_deg",
            "joint_demand_deg", "pump_speed_rpm")
KNOWN_RIGS = ("reference-bench",)
SIDECAR_NUMBERS = ("load_mass_kg", "load_arm_m", "oil_temp_c", "joint0_deg", "pfcv_y0_mm")


class DataError(UserError):
    """A dataset violates docs/model.md, Data format."""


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
    import json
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


def read_dataset(path: str | Path, model=None) -> Dataset:
    """Read and validate a dataset (CSV + optional sidecar).  ``model``: the
    model whose circuit the data must be plausible on (default: the default
    model file)."""
    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise DataError(f"{p}: cannot read dataset ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise DataError(f"{p}: not a text CSV file") from None
    header, known = _header(p, rows)
    cols = _columns(p, rows, header, known)
    _check_time(p, cols["time_s"])
    for c in ("valve_1a_cmd", "valve_1b_cmd"):
        if c in cols and (cols[c].min() < -0.5 or cols[c].max() > 1.5):
            raise DataError(f"{p}: column {c!r} must be an opening 0..1 "
                            f"(found {cols[c].min():g}..{cols[c].max():g})")
    side = _read_sidecar(p)
    _check_plausible(p, cols, side, model)
    extra = tuple(c for c in header if c not in known)
    return Dataset(p, cols, side, extra)


def _check_plausible(p: Path, cols: dict, side: dict, model) -> None:
    from hydrobiped.params import load_model
    from hydrobiped.ident.plausible import check_columns, limits_of
    lim = limits_of(model if model is not None else load_model())
    check_columns(str(p), cols, lim)
    j0 = side.get("joint0_deg")
    if j0 is not None and not lim.theta_min <= j0 <= lim.theta_max:
        raise DataError(f"{sidecar_path(p)}: joint0_deg = {j0:g} deg is outside the "
                        f"linkage's working range plus margin ({lim.theta_min:g}.."
                        f"{lim.theta_max:g} deg)")


def _header(p: Path, rows: list) -> tuple[list[str], list[str]]:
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
    return header, [c for c in header if c in REQUIRED or c in OPTIONAL]


def _columns(p: Path, rows: list, header: list[str], known: list[str]) -> dict:
    body = [r for r in rows[1:] if any(c.strip() for c in r)]
    if len(body) < 2:
        raise DataError(f"{p}: needs at least 2 data rows, found {len(body)}")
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
    return {c: data[:, j].copy() for j, c in enumerate(known)}


def _check_time(p: Path, t: np.ndarray) -> None:
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0])
        raise DataError(f"{p}: line {k + 3}: time_s not strictly increasing "
                        f"({t[k]!r} then {t[k + 1]!r})")


def write_dataset(path: str | Path, columns: dict[str, np.ndarray], sidecar: dict | None = None,
                  fmt: str = "%.9g") -> None:
    """Write CSV (+ sidecar when given), columns in the given order.  Both
    files are written to temporary files first and renamed only when both are
    complete; any write error is a :class:`UserError` naming the CSV."""
    from hydrobiped.runlog import json_text
    p = Path(path)
    names = list(columns)
    arr = np.column_stack([np.asarray(columns[c], dtype=float) for c in names])
    if sidecar is not None and p.exists() and not p.is_file():
        raise UserError(f"{p}: a dataset with a sidecar must be a regular file")
    with contextlib.ExitStack() as stack:
        csv_tmp = stack.enter_context(atomic_path(p))
        side_tmp = None
        if sidecar is not None:
            side_tmp = stack.enter_context(atomic_path(sidecar_path(p)))
        with open(csv_tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(",".join(names) + "\n")
            np.savetxt(fh, arr, delimiter=",", fmt=fmt)
        if side_tmp is not None:
            with open(side_tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(json_text(sidecar, sort_keys=True) + "\n")
