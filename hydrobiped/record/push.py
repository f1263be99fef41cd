"""The push arrow of a walk recording (issue 15; kept apart from
recording.py, which another change is editing).

``world/push``: one Arrows3D per 3D frame while a push acts, pointing at
the pelvis along the force, ``PUSH_SCALE`` m per N (a 40 N push: a 0.4 m
arrow); cleared (an empty batch) at the first frame after each push.
"""
from __future__ import annotations

import numpy as np

E_PUSH = "world/push"
PUSH_SCALE = 0.01     # m of arrow per N
TIMELINE = "sim_time"


def push_columns(push: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """(t, origins, vectors, lengths) of the arrow batches: one arrow per
    sample of ``push`` (dict of t (k,), origin (k, 3), force (k, 3)), the
    arrow ending at the origin; an empty batch after each run of samples."""
    t = np.asarray(push["t"], float)
    o = np.asarray(push["origin"], float)
    v = np.asarray(push["force"], float) * PUSH_SCALE
    if t.size == 0:
        return t, o, v, []
    dt = np.min(np.diff(t)) if t.size > 1 else 1e-3
    ends = np.flatnonzero(np.r_[np.diff(t) > 1.5 * dt, True])
    ts, os_, vs, ln = [], [], [], []
    start = 0
    for e in ends:
        ts += list(t[start:e + 1]) + [t[e] + dt]
        os_.append(o[start:e + 1] - v[start:e + 1])
        vs.append(v[start:e + 1])
        ln += [1] * (e + 1 - start) + [0]
        start = e + 1
    return np.array(ts), np.concatenate(os_), np.concatenate(vs), ln


def send_push(rec, push: dict | None) -> None:
    """Log the push arrow into the open RecordingStream ``rec``."""
    if not push:
        return
    import rerun as rr
    t, o, v, ln = push_columns(push)
    if not ln:
        return
    ns = np.round(t * 1e9).astype(np.int64).astype("timedelta64[ns]")
    idx = [rr.TimeColumn(TIMELINE, duration=ns)]
    rec.send_columns(E_PUSH, indexes=idx,
                     columns=rr.Arrows3D.columns(origins=o, vectors=v,
                                                 colors=np.tile([[230, 60, 40]], (len(o), 1))
                                                 ).partition(ln))
