"""What a study's rows say: groups (every axis but the random draws and the
seeds), per metric the median and the maximum; plots as PNG."""

from __future__ import annotations

import itertools
import math
from collections import Counter

__all__ = ["group_axes", "summarise", "format_table", "plot_study"]


def group_axes(study) -> list[str]:
    """The columns a summary groups by: case, controller, file, grid keys."""
    cols = []
    if study.what == "bench" and len(study.cases) >= 1:
        cols.append("case")
    if study.what != "diagnose":
        cols.append("controller")
    else:
        cols.append("file")
    cols += [a.target.key for a in study.grid]
    return cols


def _stat(values: list) -> dict:
    vals = [v for v in values if v is not None]
    if not vals:
        return {}
    if all(isinstance(v, bool) for v in vals):
        return {"count_true": sum(vals)}
    if all(isinstance(v, (int, float)) for v in vals):
        fin = sorted(float(v) for v in vals if not math.isnan(float(v)))
        if not fin:
            return {}
        n = len(fin)
        med = fin[n // 2] if n % 2 else 0.5 * (fin[n // 2 - 1] + fin[n // 2])
        return {"median": med, "max": fin[-1]}
    return {"values": ", ".join(f"{k} x{c}" for k, c in Counter(map(str, vals)).most_common())}


def summarise(study, rows: list[dict]) -> list[dict]:
    """One dict per group: the group's axis values, n, failed, and per metric
    ``METRIC_median`` / ``METRIC_max`` (numbers), ``METRIC_count_true``
    (flags) or ``METRIC_values`` (names)."""
    cols = group_axes(study)
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(c) for c in cols), []).append(r)
    out = []
    for key, rs in groups.items():
        g = dict(zip(cols, key))
        ok = [r for r in rs if r["status"] == "ok"]
        g["n"], g["failed"] = len(rs), len(rs) - len(ok)
        for m in study.metrics:
            for k, v in _stat([r.get(m) for r in ok]).items():
                g[f"{m}_{k}"] = v
        out.append(g)
    return out


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "-" if v is None else str(v)


def format_table(study, groups: list[dict]) -> str:
    """The summary as an aligned text table."""
    if not groups:
        return "(no rows)"
    cols = list(dict.fromkeys(k for g in groups for k in g))
    cells = [[_cell(g.get(c)) for c in cols] for g in groups]
    w = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w[i]) for i, c in enumerate(cols))]
    lines += ["  ".join(x.rjust(w[i]) for i, x in enumerate(r)) for r in cells]
    return "\n".join(lines)


def _numeric_inputs(study) -> list[tuple[str, str]]:
    """(column, axis label) of every varied numeric parameter."""
    out = [(a.target.key, a.target.key) for a in study.grid]
    out += [(d.target.key, d.target.key + (" (x nominal)" if d.relative else ""))
            for d in study.draws]
    return out


def _series(study, rows):
    """Rows split by (case, controller) for the plots' legends."""
    split = {}
    for r in rows:
        if r["status"] != "ok" or not isinstance(r.get(study.metrics[0]), (int, float)):
            continue
        lab = " / ".join(str(r[c]) for c in ("case", "controller") if r.get(c) is not None)
        split.setdefault(lab or study.name, []).append(r)
    return split


def plot_study(study, rows: list[dict], out_dir) -> list[str]:
    """PNG files: the first metric against each varied parameter, and a heat
    map (median over everything else) for each pair of grid parameters."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pathlib import Path
    from hydrobiped.errors import atomic_path
    out = Path(out_dir) / "plots"
    out.mkdir(parents=True, exist_ok=True)
    m = study.metrics[0]
    written = []
    split = _series(study, rows)
    for col, label in _numeric_inputs(study):
        fig = _scatter(study, rows, col, label, m, plt)
        written.append(_save(fig, out / f"{m}_vs_{col}.png", atomic_path, plt))
    keys = [a.target.key for a in study.grid]
    for a, b in itertools.combinations(keys, 2):
        for lab, rs in split.items():
            written.append(_heatmap(study, rs, a, b, m, lab, out, atomic_path, plt))
    return written


def _scatter(study, rows, col, label, m, plt):
    """One panel per case (bench), one series per controller."""
    ok = [r for r in rows if r["status"] == "ok" and isinstance(r.get(m), (int, float))]
    panels = sorted({r.get("case") for r in ok}, key=lambda c: (c is None, str(c))) or [None]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels) + 1.0, 3.8),
                             squeeze=False, sharey=False)
    for ax, case in zip(axes[0], panels):
        sub = [r for r in ok if r.get("case") == case]
        ctrls = study.controllers if study.what != "diagnose" else (None,)
        for i, ctrl in enumerate(ctrls):       # the same colour per controller everywhere
            rs = sorted((r for r in sub if r.get("controller") == ctrl), key=lambda r: r[col])
            ax.plot([r[col] for r in rs], [r[m] for r in rs], "o" if study.draws else "o-",
                    ms=4, alpha=0.8, color=f"C{i}", label=str(ctrl or study.name))
        ax.set_xlabel(label)
        ax.set_title(str(case or study.name), fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(m)
    axes[0][-1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(f"{study.name}: {m} vs {col}", fontsize=11)
    return fig


def _save(fig, path, atomic_path, plt) -> str:
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return str(path)


def _heatmap(study, rows, a, b, m, lab, out, atomic_path, plt) -> str:
    import numpy as np
    xa = sorted({r[a] for r in rows})
    xb = sorted({r[b] for r in rows})
    cells = {}
    for r in rows:
        cells.setdefault((r[a], r[b]), []).append(r[m])
    z = np.full((len(xb), len(xa)), np.nan)
    for (va, vb), vs in cells.items():
        z[xb.index(vb), xa.index(va)] = float(np.median(vs))
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xa)), [f"{v:g}" for v in xa], rotation=45)
    ax.set_yticks(range(len(xb)), [f"{v:g}" for v in xb])
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    mid = np.nanmean([np.nanmin(z), np.nanmax(z)])
    for (i, j), v in np.ndenumerate(z):
        if np.isfinite(v):       # dark text on the light (high) end of viridis
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7,
                    color="k" if v > mid else "w")
    fig.colorbar(im, ax=ax, label=f"{m} (median over the other axes)")
    ax.set_title(f"{study.name}: {lab}")
    safe = lab.replace(" / ", "_").replace(" ", "_")
    return _save(fig, out / f"heatmap_{m}_{a}_{b}_{safe}.png", atomic_path, plt)
