"""Summary numbers of a run, computed in one place (recording, review, commands)."""

from __future__ import annotations

from typing import Any

import numpy as np

from hydrobiped.runlog import MODE_PRESSURE, JointLog, RunLog, error_stats


# ---------------------------------------------------------------- summary
# One place for the summary keys: summarize_log (in memory) and
# review.summarize_recording (from the file) both go through _summary().
K_MAX_ERR = "max_err_deg"
K_RMS_ERR = "rms_err_deg"
K_PRESSURE_TIME = "pressure_mode_time_s"
K_SWITCHES = "mode_switches"
K_PEAK = "peak_pressure_mpa"
K_PEAK_FIELDS = ("p_a", "p_b", "p_cap", "p_rod")
K_WALK_MAX = "hip_pitch_max_err_deg"
K_WALK_RMS = "hip_pitch_rms_err_deg"
K_FELL = "fell"
K_STEPS = "steps_completed"
SUMMARY_KEYS = {
    "run": ("kind", "duration_s", "samples", "window_s", "joints"),
    "joint": (K_MAX_ERR, K_RMS_ERR, K_PRESSURE_TIME, K_SWITCHES, K_PEAK),
    "walk": (K_WALK_MAX, K_WALK_RMS, K_FELL, K_STEPS),
}


def _side(joint: str) -> str:
    """Walk joints "left"/"left_hip_pitch"/... -> "left" (else the name)."""
    for s in ("left", "right"):
        if joint == s or joint.startswith(s + "_") or joint.startswith(s):
            return s
    return joint


def _nanmax(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=np.float64)
    ok = np.isfinite(a)
    return float(a[ok].max()) if ok.any() else float("nan")


def joint_summary(t: np.ndarray, j: JointLog, window) -> dict:
    mx, rms = error_stats(t, j.error, window)
    mode = np.asarray(j.mode)
    dt = np.diff(t)
    press = (mode[:-1] == MODE_PRESSURE) if mode.size > 1 else np.zeros(0, bool)
    return {
        K_MAX_ERR: mx,
        K_RMS_ERR: rms,
        K_PRESSURE_TIME: float(dt[press].sum()) if dt.size else 0.0,   # sample-and-hold
        K_SWITCHES: int(np.count_nonzero(np.diff(mode.astype(np.int64)))) if mode.size else 0,
        K_PEAK: {k: _nanmax(getattr(j, k)) / 1e6 for k in K_PEAK_FIELDS},
    }


def summarize_log(log: RunLog) -> dict:
    """Summary numbers of a run, from its in-memory :class:`RunLog`.

    Keys: ``kind``, ``duration_s``, ``samples``, ``window_s``, ``joints``
    ({joint: {max_err_deg, rms_err_deg (over the window), pressure_mode_time_s,
    mode_switches, peak_pressure_mpa {p_a, p_b, p_cap, p_rod}} (whole run)}).
    Bench runs with one joint also carry that joint's keys at top level.
    Walks add ``hip_pitch_max_err_deg`` / ``hip_pitch_rms_err_deg``
    ({"left": .., "right": ..}) and ``fell``, ``steps_completed`` (from the
    run's own ``summary``; None if it did not say).
    """
    t = np.asarray(log.t, dtype=np.float64)
    joints = {name: joint_summary(t, j, log.window) for name, j in log.joints.items()}
    out: dict[str, Any] = {
        "kind": log.kind,
        "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
        "samples": int(t.size),
        "window_s": [float(log.window[0]), float(log.window[1])],
        "joints": joints,
    }
    if log.kind == "walk":
        out[K_WALK_MAX] = {_side(n): s[K_MAX_ERR] for n, s in joints.items()}
        out[K_WALK_RMS] = {_side(n): s[K_RMS_ERR] for n, s in joints.items()}
        out[K_FELL] = log.summary.get(K_FELL)
        out[K_STEPS] = log.summary.get(K_STEPS)
    elif len(joints) == 1:
        out.update(next(iter(joints.values())))
    return out
