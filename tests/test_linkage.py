"""Four-bar linkage (SPEC 2): closed-form values, finite differences, virtual work."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrobiped.linkage import FourBar, LinkageError
from hydrobiped.params import Model

FB = FourBar(Model().linkage)
ANGLES = np.radians(np.linspace(-60.0, 45.0, 22))


def test_spec_values():
    assert FB.x(0.0) == pytest.approx(0.066, abs=1e-12)
    assert FB.x(math.radians(-60.0)) == pytest.approx(0.1025, abs=1e-4)
    assert FB.x(math.radians(45.0)) == pytest.approx(0.0388, abs=1e-4)
    # neutral pose: both cranks up, P = (-120, 60) mm, T = (0, 40) mm
    pts = FB.points(0.0)
    assert pts["P"] == pytest.approx((-0.120, 0.060), abs=1e-12)
    assert pts["T"] == pytest.approx((0.0, 0.040), abs=1e-12)


def test_extending_lowers_theta_and_transmission_angle():
    xs = [FB.x(t) for t in ANGLES]
    assert np.all(np.diff(xs) < 0)
    assert min(FB.transmission_angle(t) for t in ANGLES) > math.radians(33.0)


def test_constraints_hold():
    p = Model().linkage
    for th in ANGLES:
        pts = FB.points(th)
        (px, py), (tx, ty), (qx, qy), (ox, oy) = pts["P"], pts["T"], pts["Q"], pts["O"]
        assert math.hypot(px - qx, py - qy) == pytest.approx(p.crank_length, abs=1e-12)
        assert math.hypot(px - tx, py - ty) == pytest.approx(p.coupler_length, abs=1e-12)
        assert math.hypot(tx - ox, ty - oy) == pytest.approx(p.output_crank_length, abs=1e-12)


def test_dx_dtheta_matches_finite_differences():
    h = 1e-6
    for th in ANGLES:
        fd = (FB.x(th + h) - FB.x(th - h)) / (2 * h)
        assert FB.dx_dtheta(th) == pytest.approx(fd, rel=1e-7)


def test_inverse_round_trip():
    for th in ANGLES:
        assert FB.theta(FB.x(th)) == pytest.approx(th, abs=1e-12)
    with pytest.raises(LinkageError):
        FB.theta(0.5)


def test_virtual_work_equals_statics():
    """tau = F dx/dtheta equals the torque found from the force balance of the
    members: the coupler is a two-force member, the massless input crank is
    in moment balance about Q under the cylinder and coupler forces."""
    F = 1000.0
    g = Model().linkage
    G = np.array([g.cylinder_base_x, g.cylinder_base_y])

    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]

    for th in ANGLES:
        pts = {k: np.array(v) for k, v in FB.points(th).items()}
        P, T, Q, O = pts["P"], pts["T"], pts["Q"], pts["O"]
        e_cyl = (P - G) / np.linalg.norm(P - G)      # extending pushes P away from G
        e_c = (P - T) / np.linalg.norm(P - T)        # coupler force on P: S e_c
        S = -F * cross(P - Q, e_cyl) / cross(P - Q, e_c)
        tau_statics = cross(T - O, -S * e_c)          # coupler force on T: -S e_c
        assert FB.torque(th, F) == pytest.approx(tau_statics, rel=1e-9)
