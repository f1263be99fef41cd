"""Coloured measurement noise: an autoregressive model per channel and the
whitening filter a diagnosis applies before its criterion.

A correlated residual looks like structure, so a likelihood that assumes
white noise lets a spurious effect "explain" coloured noise.  The diagnosis
fits an AR(p) model to each channel of the training residual of its
best-fitting candidate (``none`` first; at the fit's decimated rate) and filters every residual with ``e_k = r_k - sum_i
a_i r_{k-i}`` divided by the innovation standard deviation, so the criterion
sums squares of (nearly) independent unit-variance values.

The ``none`` residual also holds the slow signature of any effect the
nominal model misses; fitted as it is, an AR model would call that slow
error "noise" (a coefficient near 1) and whiten it away.  The noise the
bench may carry is correlated over at most ~10 ms, so the AR model is fitted
to the residual minus its centred moving average over ``DETREND_S``
(0.25 s): what remains is the fast part, where noise and not model error
dominates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["NoiseModel", "fit_noise_model", "white_noise_model", "DETREND_S", "AR_ORDER"]

AR_ORDER = 2
DETREND_S = 0.25


@dataclass
class NoiseModel:
    """Per channel AR coefficients ``a`` (shape (k, p)) and innovation sd
    (in the residual's units)."""
    a: np.ndarray
    sd: np.ndarray
    var: np.ndarray = None      # variance of the (detrended) residual it was fitted on

    @property
    def order(self) -> int:
        return self.a.shape[1]

    def whiten(self, r: np.ndarray) -> np.ndarray:
        """(n, k) residual -> (n - p, k) whitened, unit-variance residual."""
        p = self.order
        e = r[p:].copy()
        for i in range(p):
            e -= self.a[:, i] * r[p - 1 - i:r.shape[0] - 1 - i]
        return e / self.sd

    def inflation(self) -> float:
        """Factor on least-squares (white-noise) standard deviations: the
        square root of the median over channels of the long-run variance
        ``sd^2 / (1 - sum a)^2`` over the variance (1 for white noise,
        never below 1)."""
        if self.var is None:
            return 1.0
        lr = (self.sd / np.maximum(np.abs(1.0 - self.a.sum(axis=1)), 1e-3)) ** 2
        return max(1.0, math.sqrt(float(np.median(lr / np.maximum(self.var, 1e-300)))))

    def long_run_sd(self) -> float:
        """Median over channels of the long-run standard deviation
        ``sd / |1 - sum a|`` (the noise level that limits slow estimates)."""
        lr = self.sd / np.maximum(np.abs(1.0 - self.a.sum(axis=1)), 1e-3)
        return float(np.median(lr))

    def as_json(self, chans) -> dict:
        return {c: {"ar": [float(v) for v in self.a[j]], "innovation_sd": float(self.sd[j])}
                for j, c in enumerate(chans)}


def white_noise_model(k: int, order: int = AR_ORDER) -> NoiseModel:
    return NoiseModel(np.zeros((k, order)), np.ones(k), None)


def _moving_average(x: np.ndarray, w: int) -> np.ndarray:
    if w < 3:
        return np.zeros_like(x)
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    h = w // 2
    n = x.shape[0]
    lo = np.clip(np.arange(n) - h, 0, n)
    hi = np.clip(np.arange(n) + h + 1, 0, n)
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def _fit_channel(x: np.ndarray, p: int) -> tuple[np.ndarray, float]:
    """Least-squares AR(p); falls back to lower orders when unstable."""
    for q in range(p, 0, -1):
        X = np.column_stack([x[q - 1 - i:x.size - 1 - i] for i in range(q)])
        y = x[q:]
        a, *_ = np.linalg.lstsq(X, y, rcond=None)
        roots = np.roots(np.concatenate([[1.0], -a]))
        if np.all(np.abs(roots) < 0.98):
            e = y - X @ a
            return np.concatenate([a, np.zeros(p - q)]), float(np.std(e))
    return np.zeros(p), float(np.std(x))


def fit_noise_model(r: np.ndarray, dt: float, order: int = AR_ORDER,
                    detrend_s: float = DETREND_S, floor: float = 1e-3) -> NoiseModel:
    """AR(order) per column of a (n, k) residual sampled every ``dt`` s."""
    w = int(round(detrend_s / dt)) | 1
    x = r - _moving_average(r, w)
    k = r.shape[1]
    a = np.zeros((k, order))
    sd = np.ones(k)
    for j in range(k):
        a[j], s = _fit_channel(x[:, j], order)
        sd[j] = max(s, floor) if math.isfinite(s) else 1.0
    return NoiseModel(a, sd, np.var(x, axis=0))
