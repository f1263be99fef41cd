"""Four-bar linkage (SPEC 2): closed-form values, finite differences, virtual work."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrobiped.hydraulics.linkage import FourBar, LinkageError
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


# -- lever arm and slider-crank (hydrobiped.attach's alternatives) -----------------

from hydrobiped.hydraulics.linkage import (LeverArm, SliderCrank, kinematics,  # noqa: E402
                                check_working_range)
from hydrobiped.params import load_model  # noqa: E402


def _fd(lk, th, h=1e-6):
    return (lk.x(th + h) - lk.x(th - h)) / (2 * h)


def test_lever_arm_closed_form_and_fd():
    lk = LeverArm(radius=-0.035, x_at_zero=0.07, theta_range=(-1.0, 1.0))
    for th in (-0.9, -0.2, 0.0, 0.4, 0.95):
        assert lk.x(th) == pytest.approx(0.07 - 0.035 * th, abs=1e-15)
        assert lk.dx_dtheta(th) == -0.035
        assert _fd(lk, th) == pytest.approx(-0.035, rel=1e-8)
    check_working_range(lk, 0.132, "lever")


def test_slider_crank_geometry_fd_and_closed_form():
    """Independent truths: the rod length |pin - slider| = l and the slider on
    its line; the in-line closed form x(theta) for e = 0; FD of dx/dtheta."""
    r, ln, e = 0.04, 0.15, 0.01
    lk = SliderCrank(crank=r, rod=ln, offset=e, x_at_zero=0.066, theta_range=(-1.0, 1.0))
    g = lk.g
    for th in np.linspace(-1.0, 1.0, 9):
        _, _, px, py, sx, sy, ok = kinematics(g, th)
        assert ok and sy == e
        assert math.hypot(px - sx, py - sy) == pytest.approx(ln, rel=1e-12)
        assert math.hypot(px, py) == pytest.approx(r, rel=1e-12)
        assert lk.dx_dtheta(th) == pytest.approx(_fd(lk, th), rel=1e-7)
    inline = SliderCrank(crank=r, rod=ln, theta_range=(-1.0, 1.0))
    for th in (-0.7, 0.0, 0.5):
        s = -r * math.sin(th) + math.sqrt(ln ** 2 - (r * math.cos(th)) ** 2)
        s0 = math.sqrt(ln ** 2 - r ** 2)
        assert inline.x(th) == pytest.approx(0.066 - (s - s0), abs=1e-15)
    assert inline.dx_dtheta(0.0) == pytest.approx(r, rel=1e-12)   # largest arm at phase pi/2
    check_working_range(lk, 0.132, "slider-crank")


def test_working_range_guards():
    fb = FourBar(load_model().linkage)
    check_working_range(fb, 0.132, "bench")                    # the model file's range is clean
    with pytest.raises(LinkageError, match=r"knee: slider-crank toggle point at theta = -90"):
        check_working_range(SliderCrank(theta_range=(-1.8, 0.5)), 0.132, "knee")
    with pytest.raises(LinkageError, match=r"knee: slider-crank cannot close|knee: slider-crank toggle"):
        check_working_range(SliderCrank(crank=0.1, rod=0.05, theta_range=(-0.5, 0.5)), 0.132, "knee")
    with pytest.raises(LinkageError, match=r"past the cylinder's stroke end \(0\.\.132\.0 mm\)"):
        check_working_range(LeverArm(radius=0.05, x_at_zero=0.1), 0.132, "knee")
    with pytest.raises(LinkageError, match="cannot close"):
        SliderCrank(crank=0.1, rod=0.05).x(0.0)
