"""Four-bar linkage between the cylinder and the output joint (docs/model.md, Bench).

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

Two simpler mechanisms share the same packed-array interface, so the circuit
and the controllers run unchanged on them (the packed array carries a kind
code at index 10; the four-bar's array has no index 10):

* :class:`LeverArm`, a cylinder acting at a fixed arm: ``x = x0 + r theta``;
* :class:`SliderCrank`, an in-line (offset) slider-crank: crank of radius r
  at angle ``phi = theta + phase`` from the slider axis, connecting rod l,
  slider on the line at distance e from the crank pivot, piston position
  ``x = x0 - (s(theta) - s(0))`` with ``s = r cos(phi) + sqrt(l^2 - (r sin(phi) - e)^2)``
  (the cylinder body lies beyond the slider on its axis, so extending pushes
  the slider towards the crank).

Every linkage has a working range; :func:`check_working_range` refuses one
that contains a toggle point (the mechanism cannot close there, or the lever
arm dx/dtheta passes through zero or infinity) or that drives the piston
past a stroke end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hydrobiped.params import Linkage

__all__ = ["FourBar", "LeverArm", "SliderCrank", "geometry_array", "kinematics",
           "LinkageError", "check_working_range", "KIND_FOURBAR", "KIND_LEVER",
           "KIND_SLIDER_CRANK"]

KIND_FOURBAR, KIND_LEVER, KIND_SLIDER_CRANK = 0, 1, 2
_NG = 17     # packed length of the lever arm and slider-crank arrays


class LinkageError(ValueError):
    """The linkage cannot be assembled at the requested angle or length."""


# Packed geometry, SI: [ox, oy, qx, qy, a, b, c, gx, gy, offset]
def geometry_array(lk: Linkage) -> np.ndarray:
    return np.array([lk.output_pivot_x, lk.output_pivot_y, lk.crank_pivot_x,
                     lk.crank_pivot_y, lk.crank_length, lk.output_crank_length,
                     lk.coupler_length, lk.cylinder_base_x, lk.cylinder_base_y,
                     lk.cylinder_length_offset], dtype=np.float64)


@njit(cache=True)
def _lever_kinematics(g, theta):
    """Lever arm: g[11] = r, g[12] = x0; x = x0 + r theta (P, T: the arm's tip)."""
    r = g[11]
    return g[12] + r * theta, r, r * math.cos(theta), r * math.sin(theta), 0.0, 0.0, True


@njit(cache=True)
def _slider_crank_kinematics(g, theta):
    """Slider-crank: g[11..16] = r, l, e, phase, x0, s(0).  P is the crank pin,
    T the slider (the rod end of the cylinder)."""
    r, ln, e, phase, x0, s0 = g[11], g[12], g[13], g[14], g[15], g[16]
    phi = theta + phase
    sp, cp = math.sin(phi), math.cos(phi)
    w = r * sp - e
    root2 = ln * ln - w * w
    ok = root2 > 0.0
    root = math.sqrt(root2) if ok else 0.0
    s = r * cp + root
    dsdphi = -r * sp - (w * r * cp / root if ok else 0.0)
    return x0 - (s - s0), -dsdphi, r * cp, r * sp, s, e, ok


@njit(cache=True)
def kinematics(g, theta):
    """Return (x, dx/dtheta, px, py, tx, ty, ok) at joint angle theta (rad).

    ``ok`` is False where the mechanism cannot close (four-bar: circles do
    not meet; slider-crank: the rod cannot reach the slider line).
    """
    if g.shape[0] > 10:      # a kind code; the four-bar may be padded with KIND_FOURBAR
        if g[10] == KIND_LEVER:
            return _lever_kinematics(g, theta)
        if g[10] == KIND_SLIDER_CRANK:
            return _slider_crank_kinematics(g, theta)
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


class _Linkage:
    """Shared Python face of every linkage: x(theta), dx/dtheta, torque, on
    the compiled ``kinematics`` of its packed geometry ``g``."""

    def _kin(self, theta: float):
        out = kinematics(self.g, float(theta))
        if not out[6]:
            raise LinkageError(f"{self.label} cannot close at theta = "
                               f"{math.degrees(theta):.2f} deg")
        return out

    def x(self, theta: float) -> float:
        """Piston position x (m) at joint angle theta (rad)."""
        return self._kin(theta)[0]

    def dx_dtheta(self, theta: float) -> float:
        """Lever arm dx/dtheta (m/rad)."""
        return self._kin(theta)[1]

    def torque(self, theta: float, force: float) -> float:
        """Joint torque (N m) of a cylinder force (N, positive extending)."""
        return force * self._kin(theta)[1]


@dataclass(frozen=True)
class FourBar(_Linkage):
    """Python face of the linkage kernels (SI units)."""
    params: Linkage
    label = "four-bar"

    @property
    def g(self) -> np.ndarray:
        return geometry_array(self.params)

    def theta(self, x: float) -> float:
        """Joint angle (rad) at piston position x (m), on the working branch."""
        lo = self.params.theta_min - math.radians(30.0)
        hi = self.params.theta_max + math.radians(30.0)
        th = theta_of_x(self.g, float(x), lo, hi)
        if math.isnan(th):
            raise LinkageError(f"piston position {x * 1e3:.2f} mm outside the linkage range")
        return th

    @property
    def working_range(self) -> tuple[float, float]:
        """(theta_min, theta_max), rad: the model file's working range."""
        return self.params.theta_min, self.params.theta_max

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


class _Simple(_Linkage):
    """The lever arm and the slider-crank: a working range of their own."""

    @property
    def working_range(self) -> tuple[float, float]:
        return float(self.theta_range[0]), float(self.theta_range[1])


@dataclass(frozen=True)
class LeverArm(_Simple):
    """Cylinder at a fixed lever arm: ``x = x_at_zero + radius * theta``.

    ``radius`` (m/rad, signed: > 0 means extending raises theta),
    ``x_at_zero`` (m, piston position at theta = 0), ``theta_range`` (rad)."""
    radius: float = 0.04
    x_at_zero: float = 0.066
    theta_range: tuple[float, float] = (-0.8, 0.8)
    label = "lever arm"

    @property
    def g(self) -> np.ndarray:
        g = np.zeros(_NG)
        g[10], g[11], g[12] = KIND_LEVER, self.radius, self.x_at_zero
        return g


@dataclass(frozen=True)
class SliderCrank(_Simple):
    """In-line slider-crank (see the module docstring for the law).

    ``crank`` r and ``rod`` l (m), slider-line ``offset`` e (m), ``phase``
    (rad: crank angle from the slider axis at theta = 0; pi/2 puts the
    mechanism at its largest lever arm, r), ``x_at_zero`` (m),
    ``theta_range`` (rad).  Its toggle points (dead centres) are where the
    crank and the rod line up, near ``phi = 0`` and ``phi = pi``."""
    crank: float = 0.04
    rod: float = 0.15
    offset: float = 0.0
    phase: float = math.pi / 2
    x_at_zero: float = 0.066
    theta_range: tuple[float, float] = (-1.0, 1.0)
    label = "slider-crank"

    @property
    def g(self) -> np.ndarray:
        g = np.zeros(_NG)
        g[10], g[11], g[12], g[13] = KIND_SLIDER_CRANK, self.crank, self.rod, self.offset
        g[14], g[15] = self.phase, self.x_at_zero
        w = self.crank * math.sin(self.phase) - self.offset
        g[16] = self.crank * math.cos(self.phase) + math.sqrt(max(self.rod ** 2 - w * w, 0.0))
        return g


def check_working_range(linkage, stroke: float, where: str, n: int = 2001) -> None:
    """Refuse a working range with a toggle point or a stroke end inside it.

    Samples ``n`` angles over ``linkage.working_range``: the mechanism must
    close everywhere, dx/dtheta must keep one sign without passing through
    zero or infinity (a toggle point), and the piston must stay within
    ``0..stroke``.  Raises :class:`LinkageError` starting with ``where``."""
    lo, hi = linkage.working_range
    if not lo < hi:
        raise LinkageError(f"{where}: empty working range {lo:g}..{hi:g} rad")
    g = linkage.g
    th = np.linspace(lo, hi, n)
    kin = [kinematics(g, float(t)) for t in th]
    ok = np.array([k[6] for k in kin])
    x = np.array([k[0] for k in kin])
    dx = np.array([k[1] for k in kin])
    bad = np.flatnonzero(~ok | (np.sign(dx) != np.sign(dx[0])) | (dx == 0.0))
    if bad.size:
        raise LinkageError(f"{where}: {linkage.label} toggle point at theta = "
                           f"{math.degrees(th[bad[0]]):.1f} deg inside the working range "
                           f"{math.degrees(lo):.1f}..{math.degrees(hi):.1f} deg")
    out = np.flatnonzero((x < 0.0) | (x > stroke))
    if out.size:
        i = out[0]
        raise LinkageError(f"{where}: the {linkage.label} puts the piston at x = "
                           f"{x[i] * 1e3:.1f} mm at theta = {math.degrees(th[i]):.1f} deg, "
                           f"past the cylinder's stroke end (0..{stroke * 1e3:.1f} mm); "
                           f"narrow the working range or move x at theta = 0")
