"""hydrobiped.robot.spline.CubicSpline is scipy's not-a-knot CubicSpline bit for bit
(scipy is the independent truth here: the walk's references must not change
when the walk stops importing scipy.interpolate)."""
import numpy as np
import pytest
from scipy.interpolate import CubicSpline as ScipySpline

from hydrobiped.robot.spline import CubicSpline


def _points(x, rng):
    """Evaluation points: inside, on every knot, the ends, outside."""
    inside = rng.uniform(x[0], x[-1], 500)
    return np.concatenate([inside, x, [x[0] - 0.3, x[-1] + 0.2, x[-1]],
                           np.linspace(x[0], x[-1], 333)])


@pytest.mark.parametrize("n", [2, 3, 4, 5, 17, 200])
@pytest.mark.parametrize("shape", [(), (3,), (2, 5)])
def test_equals_scipy_bit_for_bit(n, shape):
    rng = np.random.default_rng(n * 10 + len(shape))
    x = np.cumsum(rng.uniform(0.01, 0.5, n)) - 1.0
    y = rng.normal(size=(n,) + shape) * 3.0
    a, b = CubicSpline(x, y, axis=0), ScipySpline(x, y, axis=0)
    xs = _points(x, rng)
    for nu in range(4):
        va, vb = a(xs, nu), b(xs, nu)
        assert va.shape == vb.shape == xs.shape + shape
        assert np.array_equal(va, vb), (nu, np.abs(va - vb).max())


def test_uniform_grid_like_the_walk():
    """The walk's case: IK samples every 10 ms, evaluated every 1 ms."""
    rng = np.random.default_rng(7)
    t = np.arange(2201) * 0.01
    q = np.cumsum(rng.normal(scale=0.01, size=(t.size, 14)), axis=0)
    ts = np.arange(int(round(t[-1] / 0.001)) + 1) * 0.001
    a, b = CubicSpline(t, q, axis=0), ScipySpline(t, q, axis=0)
    for nu in range(3):
        assert np.array_equal(a(ts, nu), b(ts, nu))


def test_cubic_is_reproduced_exactly_enough():
    """Independent of scipy: a not-a-knot spline reproduces a cubic."""
    x = np.linspace(-1.0, 2.0, 9)
    f = lambda u: 0.5 * u**3 - u**2 + 2.0 * u - 1.0        # noqa: E731
    xs = np.linspace(-1.0, 2.0, 101)
    sp = CubicSpline(x, f(x))
    assert np.allclose(sp(xs), f(xs), atol=1e-12)
    assert np.allclose(sp(xs, 1), 1.5 * xs**2 - 2.0 * xs + 2.0, atol=1e-11)
    assert np.allclose(sp(xs, 2), 3.0 * xs - 2.0, atol=1e-10)
    assert np.allclose(sp(xs, 3), 3.0, atol=1e-9)


def test_rejects_what_scipy_rejects():
    with pytest.raises(ValueError):
        CubicSpline([0.0, 1.0, 1.0, 2.0], np.zeros(4))
    with pytest.raises(ValueError):
        CubicSpline([0.0, 1.0, 2.0, np.nan], np.zeros(4))
    with pytest.raises(ValueError):
        CubicSpline(np.arange(5.0), np.zeros((5, 2)), axis=1)
