"""Pushes on the pelvis: ``walk --push T:FX:FY:DUR`` (issue 15).

A push is a constant horizontal force (FX, FY) in N, world frame, applied at
the pelvis body's centre of mass (MuJoCo ``xfrc_applied``) for DUR seconds
from time T.  Pushes may overlap; their forces add.

Timing is in whole physics steps: a push acts on the steps k with
``round(T / dt) <= k < round(T / dt) + round(DUR / dt)``, so its impulse is
exactly ``F * round(DUR / dt) * dt`` (the test checks it on a free body).

:func:`parse_push` turns the command-line text into a :class:`Push` and says
in one line (``ValueError``) what is wrong; :class:`PushSchedule` applies
the schedule every step and gives the series the recording draws as an
arrow (:meth:`PushSchedule.arrow_series`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PUSH_FORMAT = "T:FX:FY:DUR (s, N, N, s), e.g. 3.0:40:0:0.1"
MAX_FORCE_N = 2000.0     # beyond this a "push" is a crash, not a disturbance
MAX_DURATION_S = 10.0


@dataclass(frozen=True)
class Push:
    t_s: float      # start time
    fx_n: float     # world x (forward)
    fy_n: float     # world y (left)
    dur_s: float    # duration


def parse_push(text: str) -> Push:
    """``"T:FX:FY:DUR"`` -> :class:`Push`; ``ValueError`` with a one-line
    message naming the bad field otherwise."""
    parts = str(text).split(":")
    if len(parts) != 4:
        raise ValueError(f"--push {text!r}: expected {PUSH_FORMAT}")
    names = ("T", "FX", "FY", "DUR")
    vals = []
    for name, p in zip(names, parts):
        try:
            v = float(p)
        except ValueError:
            raise ValueError(f"--push {text!r}: {name} = {p!r} is not a number; "
                             f"expected {PUSH_FORMAT}") from None
        if not math.isfinite(v):
            raise ValueError(f"--push {text!r}: {name} must be finite")
        vals.append(v)
    t, fx, fy, dur = vals
    if t < 0.0:
        raise ValueError(f"--push {text!r}: T must be >= 0 s, got {t:g}")
    if not (0.0 < dur <= MAX_DURATION_S):
        raise ValueError(f"--push {text!r}: DUR must be within (0, {MAX_DURATION_S:g}] s, "
                         f"got {dur:g}")
    if math.hypot(fx, fy) > MAX_FORCE_N:
        raise ValueError(f"--push {text!r}: |F| must be <= {MAX_FORCE_N:g} N, "
                         f"got {math.hypot(fx, fy):g}")
    return Push(t, fx, fy, dur)


class PushSchedule:
    """The pushes of a run, applied on one body every physics step."""

    def __init__(self, pushes, dt: float):
        self.pushes = tuple(pushes)
        self.dt = float(dt)
        self._k = []        # (first step, end step, fx, fy)
        for p in self.pushes:
            k0 = int(round(p.t_s / dt))
            self._k.append((k0, k0 + max(int(round(p.dur_s / dt)), 1), p.fx_n, p.fy_n))

    def __bool__(self) -> bool:
        return bool(self.pushes)

    def force_at_step(self, k: int) -> tuple[float, float]:
        """Total (FX, FY) in N acting during physics step k."""
        fx = fy = 0.0
        for k0, k1, px, py in self._k:
            if k0 <= k < k1:
                fx += px
                fy += py
        return fx, fy

    def apply(self, d, body_id: int, k: int) -> None:
        """Write step k's force into ``d.xfrc_applied[body_id]`` (zero when
        no push acts, so a finished push leaves nothing behind)."""
        fx, fy = self.force_at_step(k)
        f = d.xfrc_applied[body_id]
        f[0], f[1] = fx, fy

    def impulse(self) -> np.ndarray:
        """Total impulse (N s, xy) the schedule delivers."""
        return np.array([sum((k1 - k0) * self.dt * px for k0, k1, px, _ in self._k),
                         sum((k1 - k0) * self.dt * py for k0, k1, _, py in self._k)])

    def force_series(self, n: int) -> np.ndarray:
        """(n, 2) force in N on the steps 0..n-1."""
        out = np.zeros((n, 2))
        for k0, k1, px, py in self._k:
            out[max(k0, 0):max(min(k1, n), 0)] += (px, py)
        return out

    def arrow_series(self, t: np.ndarray, origin: np.ndarray) -> dict | None:
        """The push arrow for the recording: ``{"t", "origin", "force"}``
        with one row per sample of ``t`` (s, on the physics-step grid) where
        a push acts; origin (k, 3) m (the pelvis there), force (k, 3) N.
        None when no push acts within ``t``."""
        t = np.asarray(t, float)
        k = np.rint(t / self.dt).astype(int)
        f = self.force_series(int(k.max()) + 1 if k.size else 0)[k] if k.size else np.zeros((0, 2))
        on = np.any(f != 0.0, axis=1)
        if not on.any():
            return None
        return {"t": t[on], "origin": np.asarray(origin, float)[on],
                "force": np.c_[f[on], np.zeros(int(on.sum()))]}

    def describe(self) -> list[dict]:
        """The pushes as JSON-ready dicts."""
        return [{"t_s": p.t_s, "fx_n": p.fx_n, "fy_n": p.fy_n, "dur_s": p.dur_s}
                for p in self.pushes]
