"""Four-bar linkage between the cylinder and the output joint (SPEC section 2).

Geometry (bench plane, x right, y up, gravity -y):

* output joint pivot O, output crank of length b at angle 90 deg + theta, tip T;
* input crank pivot Q, crank of length a at angle phi, tip P (the cylinder's
  rod end); coupler |P - T| = c;
* cylinder from base pivot G to P; cylinder length L = |P - G|, piston
  position x = L - offset.

The assembly branch is the one continuous with the neutral pose (both cranks
up): P is the intersection of the circle (Q, a) and the circle (T, c) to the
left of the directed line Q -> T.  Extending the cylinder lowers theta.

Differential kinematics by implicit differentiation of the coupler constraint
(P - T).(P - T) = c^2:  dphi/dtheta = ((P - T).dT/dtheta) / ((P - T).dP/dphi),
dx/dtheta = ((P - G)/L).dP/dphi * dphi/dtheta.  The joint torque of a cylinder
force F (positive extending) follows from virtual work: tau = F * dx/dtheta.

The scalar kernels are numba-compiled so the circuit integrator can call them
in its inner loop; :class:`FourBar` wraps them for Python use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .params import Linkage

__all__ = ["FourBar", "geometry_array", "kinematics", "LinkageError"]


class LinkageError(ValueError):
    """The linkage cannot be assembled at the requested angle or length."""


# Packed geometry, SI: [ox, oy, qx, qy, a, b, c, gx, gy, offset]
def geometry_array(lk: Linkage) -> np.ndarray:
    return np.array([lk.output_pivot_x, lk.output_pivot_y, lk.crank_pivot_x,
                     lk.crank_pivot_y, lk.crank_length, lk.output_crank_length,
                     lk.coupler_length, lk.cylinder_base_x, lk.cylinder_base_y,
                     lk.cylinder_length_offset], dtype=np.float64)


@njit(cache=True)
def kinematics(g, theta):
    """Return (x, dx/dtheta, px, py, tx, ty, ok) at joint angle theta (rad).

    ``ok`` is False where the four-bar cannot close (circles do not meet).
    """
    ox, oy, qx, qy, a, b, c, gx, gy, off = (g[0], g[1], g[2], g[3], g[4], g[5],
                                            g[6], g[7], g[8], g[9])
    st, ct = math.sin(theta), math.cos(theta)
    tx = ox - b * st
    ty = oy + b * ct
    dx_ = tx - qx
    dy_ = ty - qy
    d = math.sqrt(dx_ * dx_ + dy_ * dy_)
    ex, ey = dx_ / d, dy_ / d
    ha = (a * a - c * c + d * d) / (2.0 * d)
    h2 = a * a - ha * ha
    ok = h2 > 0.0
    h = math.sqrt(h2) if ok else 0.0
    px = qx + ha * ex - h * ey
    py = qy + ha * ey + h * ex
    # cylinder length and piston position
    lx, ly = px - gx, py - gy
    L = math.sqrt(lx * lx + ly * ly)
    x = L - off
    # dphi/dtheta from the coupler constraint
    cpx, cpy = px - tx, py - ty            # P - T
    ppx, ppy = -(py - qy), (px - qx)       # dP/dphi = a(-sin phi, cos phi)
    dtx, dty = -b * ct, -b * st            # dT/dtheta
    den = cpx * ppx + cpy * ppy
    dphi = (cpx * dtx + cpy * dty) / den if den != 0.0 else 0.0
    dxdth = (lx * ppx + ly * ppy) / L * dphi
    return x, dxdth, px, py, tx, ty, ok


@njit(cache=True)
def theta_of_x(g, x, lo, hi):
    """Invert x(theta) on [lo, hi] (x decreasing in theta) by safeguarded Newton."""
    xlo = kinematics(g, lo)[0]
    xhi = kinematics(g, hi)[0]
    if not (xhi <= x <= xlo):
        return math.nan
    th = 0.5 * (lo + hi)
    a, b = lo, hi
    for _ in range(100):
        xv, dx, _, _, _, _, _ = kinematics(g, th)
        f = xv - x
        if f > 0.0:
            a = th
        else:
            b = th
        if abs(f) < 1e-15:
            break
        nt = th - f / dx if dx != 0.0 else 0.5 * (a + b)
        if not (a < nt < b):
            nt = 0.5 * (a + b)
        if abs(nt - th) < 1e-16:
            th = nt
            break
        th = nt
    return th


@dataclass(frozen=True)
class FourBar:
    """Python face of the linkage kernels (SI units)."""
    params: Linkage

    @property
    def g(self) -> np.ndarray:
        return geometry_array(self.params)

    def _kin(self, theta: float):
        out = kinematics(self.g, float(theta))
        if not out[6]:
            raise LinkageError(f"four-bar cannot close at theta = {math.degrees(theta):.2f} deg")
        return out

    def x(self, theta: float) -> float:
        """Piston position x (m) at joint angle theta (rad)."""
        return self._kin(theta)[0]

    def dx_dtheta(self, theta: float) -> float:
        """Lever arm dx/dtheta (m/rad); negative: extending lowers theta."""
        return self._kin(theta)[1]

    def torque(self, theta: float, force: float) -> float:
        """Joint torque (N m) of a cylinder force (N, positive extending)."""
        return force * self._kin(theta)[1]

    def theta(self, x: float) -> float:
        """Joint angle (rad) at piston position x (m), on the working branch."""
        lo = self.params.theta_min - math.radians(30.0)
        hi = self.params.theta_max + math.radians(30.0)
        th = theta_of_x(self.g, float(x), lo, hi)
        if math.isnan(th):
            raise LinkageError(f"piston position {x * 1e3:.2f} mm outside the linkage range")
        return th

    def points(self, theta: float) -> dict[str, tuple[float, float]]:
        """Pivot and tip coordinates (m) for drawing: O, Q, G, P (rod end), T."""
        _, _, px, py, tx, ty, _ = self._kin(theta)
        p = self.params
        return {"O": (p.output_pivot_x, p.output_pivot_y),
                "Q": (p.crank_pivot_x, p.crank_pivot_y),
                "G": (p.cylinder_base_x, p.cylinder_base_y),
                "P": (px, py), "T": (tx, ty)}

    def transmission_angle(self, theta: float) -> float:
        """Angle (rad, in [0, pi/2]) between coupler and output crank."""
        pts = self.points(theta)
        (px, py), (tx, ty), (ox, oy) = pts["P"], pts["T"], pts["O"]
        u = np.array([px - tx, py - ty])
        v = np.array([tx - ox, ty - oy])
        cosang = abs(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v))
        return math.acos(min(1.0, cosang))
