"""Figures of bench runs and walks, drawn with matplotlib (the paper's
Fig. 9-11 layout): demand and actual joint angle, angle error, pump command
and the predicted and actual PFCV poppet position, with the time spent in
pressure mode shaded.

Presentation only: the functions read :class:`~hydrobiped.runlog.RunLog`
objects and write a PNG (to a temporary name first, then renamed); nothing
here is imported by the physics or the controllers.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["plot_joint_runs", "COLORS"]

COLORS = {"baseline": "#1f77b4", "proposed": "#d62728", "improved": "#2ca02c"}


def _pressure_spans(t: np.ndarray, mode: np.ndarray):
    """(start, end) time intervals where ``mode == 1``."""
    d = np.diff(np.r_[0, (np.asarray(mode) == 1).astype(np.int8), 0])
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return [(t[a], t[b]) for a, b in zip(starts, ends)]


def _panel(ax, ylabel: str) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def _draw_controller(axes, name: str, t, j, window, first: bool) -> None:
    c = COLORS.get(name, None)
    sel = t >= window[0] - 0.5
    tt = t[sel]
    if first:
        axes[0].plot(tt, np.degrees(j.theta_demand[sel]), "k--", lw=1.0, label="demand")
    axes[0].plot(tt, np.degrees(j.theta[sel]), color=c, lw=1.1, label=name)
    axes[1].plot(tt, np.degrees(j.error[sel]), color=c, lw=1.1, label=name)
    axes[2].plot(tt, j.pump_speed_cmd[sel], color=c, lw=1.0, label=name)
    axes[3].plot(tt, j.poppet_y[sel] * 1e3, color=c, lw=1.1, label=f"{name} actual")
    if np.isfinite(j.poppet_y_pred[sel]).any():
        axes[3].plot(tt, j.poppet_y_pred[sel] * 1e3, color=c, lw=1.0, ls=":",
                     label=f"{name} predicted")
    for a, b in _pressure_spans(tt, j.mode[sel]):
        axes[3].axvspan(a, b, color=c, alpha=0.12, lw=0)


def plot_joint_runs(runs: dict, path: str | Path, title: str, joint: str = "hip",
                    max_err: dict | None = None) -> Path:
    """One figure of ``runs`` ({controller: RunLog}) on ``joint``; shaded
    spans: pressure mode.  Returns the written path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True,
                             gridspec_kw={"height_ratios": [3, 2, 2, 2]})
    for i, (name, run) in enumerate(runs.items()):
        _draw_controller(axes, name, run.t, run.joints[joint], run.window, i == 0)
    _panel(axes[0], "joint angle [deg]")
    _panel(axes[1], "error [deg]")
    _panel(axes[2], "pump command [rpm]")
    _panel(axes[3], "PFCV poppet [mm]")
    axes[3].set_xlabel("time [s]  (shaded: pressure mode)")
    for a in axes:
        a.legend(fontsize=7, loc="upper right", ncol=2)
    if max_err:
        title += "   max error: " + ", ".join(f"{k} {v:.2f} deg" for k, v in max_err.items())
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt
    tmp = path.with_name(path.name + ".partial")
    try:
        fig.savefig(tmp, dpi=90, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return path
