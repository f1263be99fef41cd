"""Multiple shooting: the held-out forecast restarted from the measurements
at the start of each window (issue 13).

A single open-loop simulation of the whole record lets any small error that
integrates (a bulk-modulus factor a per cent off, the joint's slow drift, the
floating poppet's position, which static friction makes a memory of the
whole history) grow over seconds; on the lightly damped open-loop bench that
drift, not the effect's signature, then dominates the residual of the
validation and test parts.  Here each of those parts is cut into windows of
about ``WINDOW_S`` and every window is simulated from its own start state:

* the state comes from an *observer* run of the model over the record: the
  record simulated in chunks of ``OBSERVE_S``, each chunk continuing from
  the end of the one before with the joint angle moved ``OBSERVE_GAIN`` of
  the way onto the measurement (the residual, measured minus simulated, at
  the chunk's start, extrapolated by a straight line fitted over the
  ``LOOKBACK_S`` before it: only data before the chunk).  The unmeasured
  states (poppet, the pump speed behind a motor lag, the joint rate) and the
  pressures evolve by the model's own dynamics along the corrected joint.
* inside a window the model runs free: no sample of the window enters its
  start.

Why only the joint angle, a partial gain and no rate
(``scripts/diagnose_shooting_truth.py``, fresh bench-like cases): the
pressures are fast states slaved to the load and the flows, and moving them
onto noisy measurements pushes the poppet across its switching threshold
(the true model's held-out RSS 3.1x the noise's median, 29x worst); a rate
from a line through coloured noise is noise (joint angle + rate: 2.3x, 9x
worst; nudged every 0.1 s at full gain: 15x, 217x).  The joint angle,
nudged 30 % of the way every 0.1 s, keeps the true model at 1.3x the noise
(3.1x worst, open loop 4.7x worst: the fitter's coarser sub-step drifts too)
and cuts the weight of a 1 % bulk-modulus error from 5.8x (open loop) to
1.5x (medians).
"""

from __future__ import annotations

import numpy as np

from hydrobiped.hydraulics.circuit import Z_OM, Z_PA, Z_PB, Z_PC, Z_PR, Z_TH

__all__ = ["WINDOW_S", "LOOKBACK_S", "STATE_OF", "windows", "restart_state"]

WINDOW_S = 0.5
LOOKBACK_S = 0.05
OBSERVE_S = 0.1        # the state at a window's start: chunks nudged onto the joint (0: open loop)
OBSERVE_GAIN = 0.3
RATE = False            # True: the joint rate moved by the line's slope too (measured worse)
# measured channel -> the state a restart moves onto the measurement: the joint
# angle only (the pressures, the pump speed: the model's own; module docstring)
STATE_OF = {"joint_deg": Z_TH}
PRESSURE_STATES = {"p_a_mpa": Z_PA, "p_b_mpa": Z_PB, "p_cap_mpa": Z_PC, "p_rod_mpa": Z_PR}


def windows(a: int, b: int, w: int) -> list[tuple[int, int]]:
    """Samples ``[a, b)`` cut into about ``(b - a) / w`` windows of equal length
    (at least one)."""
    n = max(1, int(round((b - a) / max(w, 1))))
    edges = np.linspace(a, b, n + 1).round().astype(int)
    return [(int(p), int(q)) for p, q in zip(edges[:-1], edges[1:]) if q > p]


def restart_state(z: np.ndarray, resid: np.ndarray, chans, scale, a: int, lookback: int,
                  dt: float, gain: float = 1.0) -> np.ndarray:
    """State at sample ``a``: the model's ``z`` with each measured state
    moved by the residual (file units, measured minus simulated) at ``a``,
    extrapolated by a straight line fitted to samples ``[a - lookback, a)``
    (divided by the channel's file-unit factor), times ``gain``; with
    ``RATE`` the joint rate is also moved by that line's slope of the joint
    angle (off: measured worse, module docstring)."""
    z = np.array(z, dtype=np.float64)
    lo = max(0, a - max(lookback, 2))
    if a - lo < 2:
        return z
    k = np.arange(lo - a, 0, dtype=np.float64)        # sample offsets before a
    A = np.column_stack([np.ones_like(k), k])
    coef, *_ = np.linalg.lstsq(A, resid[lo:a], rcond=None)   # level at a, slope per sample
    for j, c in enumerate(chans):
        if c in STATE_OF:
            z[STATE_OF[c]] += gain * coef[0, j] / scale[j]
        if c == "joint_deg" and RATE:
            z[Z_OM] += gain * coef[1, j] / (scale[j] * dt)
    return z
