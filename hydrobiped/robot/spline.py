"""Not-a-knot cubic spline, the arithmetic of ``scipy.interpolate.CubicSpline``
without importing ``scipy.interpolate`` (which pulls in ``scipy.special``
and ``scipy.optimize``: about 0.5 s of a walk's 3 s start-up).

Same operations in the same order as scipy 1.17: the slopes, the
tridiagonal system for the knot derivatives solved by LAPACK ``dgtsv`` (what
``scipy.linalg.solve_banded`` calls for one sub- and one super-diagonal), the
Hermite coefficients, and the piecewise-polynomial evaluation of
``scipy.interpolate.PPoly`` (interval search with the last interval closed,
extrapolation from the end intervals, the powers and derivative factors
accumulated term by term).  So the values are bit for bit scipy's
(``tests/test_spline.py`` checks it on random data and on a walk's IK
samples), and the walk's trajectories do not change.

Only what the walk uses: ``bc_type="not-a-knot"``, interpolation along
axis 0, at least 4 samples (fewer: scipy's own CubicSpline is used).
"""

from __future__ import annotations

import numpy as np


class CubicSpline:
    """``CubicSpline(x, y)``: ``x`` strictly increasing (n,), ``y`` (n, ...);
    ``spline(xs, nu=0)`` -> values (or the ``nu``-th derivative) at ``xs``,
    shape ``xs.shape + y.shape[1:]``."""

    def __init__(self, x, y, axis: int = 0):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if axis % max(y.ndim, 1) != 0:
            raise ValueError("hydrobiped.robot.spline.CubicSpline interpolates along axis 0 only")
        if x.ndim != 1 or x.shape[0] != y.shape[0]:
            raise ValueError("x must be 1-D with len(x) == len(y)")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("x and y must be finite")
        dx = np.diff(x)
        if np.any(dx <= 0):
            raise ValueError("x must be strictly increasing")
        self._scipy = None
        if len(x) < 4:
            from scipy.interpolate import CubicSpline as _Scipy
            self._scipy = _Scipy(x, y, axis=0)
            return
        self.x = x
        self._c = _coefficients(x, dx, y)        # (4, n - 1, ...), highest power first

    def __call__(self, xs, nu: int = 0) -> np.ndarray:
        if self._scipy is not None:
            return self._scipy(xs, nu)
        if nu not in (0, 1, 2, 3):
            raise ValueError("nu must be 0, 1, 2 or 3")
        xs = np.asarray(xs, dtype=np.float64)
        flat = xs.ravel()
        x, c = self.x, self._c
        i = np.clip(np.searchsorted(x, flat, side="right") - 1, 0, len(x) - 2)
        s = flat - x[i]
        s = s.reshape(s.shape + (1,) * (c.ndim - 2))
        out = _evaluate(c[:, i], s, nu)
        return out.reshape(xs.shape + c.shape[2:])


def _coefficients(x: np.ndarray, dx: np.ndarray, y: np.ndarray) -> np.ndarray:
    """scipy's CubicSpline(bc_type='not-a-knot') for n >= 4: knot derivatives
    from the tridiagonal system, then CubicHermiteSpline's coefficients."""
    from scipy.linalg.lapack import dgtsv
    n = len(x)
    dxr = dx.reshape([dx.shape[0]] + [1] * (y.ndim - 1))
    slope = np.diff(y, axis=0) / dxr
    A = np.zeros((3, n))
    b = np.empty((n,) + y.shape[1:], dtype=y.dtype)
    A[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
    A[0, 2:] = dx[:-1]
    A[-1, :-2] = dx[1:]
    b[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
    A[1, 0] = dx[1]
    A[0, 1] = x[2] - x[0]
    d = x[2] - x[0]
    b[0] = ((dxr[0] + 2 * d) * dxr[1] * slope[0] + dxr[0] ** 2 * slope[1]) / d
    A[1, -1] = dx[-2]
    A[-1, -2] = x[-1] - x[-3]
    d = x[-1] - x[-3]
    b[-1] = ((dxr[-1] ** 2 * slope[-2] + (2 * d + dxr[-1]) * dxr[-2] * slope[-1]) / d)
    _, _, _, sol, info = dgtsv(A[2, :-1], A[1, :], A[0, 1:], b.reshape(n, -1),
                               1, 1, 1, 1)
    if info != 0:
        raise np.linalg.LinAlgError(f"spline system is singular (dgtsv info {info})")
    s = sol.reshape(b.shape)
    # CubicHermiteSpline(x, y, s)
    t = (s[:-1] + s[1:] - 2 * slope) / dxr
    return np.stack((t / dxr, (slope - s[:-1]) / dxr - t, s[:-1], y[:-1]))


def _evaluate(c: np.ndarray, s: np.ndarray, nu: int) -> np.ndarray:
    """PPoly's ``evaluate_poly1``: sum over powers kp = 0..3 of
    ``c[3 - kp] * s**(kp - nu) * kp! / (kp - nu)!``, accumulated from kp = nu
    up, the power built by repeated multiplication, as scipy does."""
    k = c.shape[0]
    res = np.zeros(c.shape[1:])
    z = None                         # s ** (kp - nu); None means 1.0
    for kp in range(nu, k):
        pref = 1.0
        for j in range(kp, kp - nu, -1):
            pref *= j
        term = c[k - kp - 1] if z is None else c[k - kp - 1] * z
        res = res + term * pref
        if kp < k - 1:
            z = s if z is None else z * s
    return res
