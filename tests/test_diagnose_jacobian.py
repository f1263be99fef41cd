"""diagnose_fit: the Jacobian a fit hands to ``fill`` (the uncertainties)
is the forward-difference one at the returned point, whether scipy's last
Jacobian is reused or recomputed (issue 13: one simulation per parameter
saved per candidate)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hydrobiped.ident.calibration import NUISANCES
from hydrobiped.ident.dataset import Dataset
from hydrobiped.ident.diagnose import _setup
from hydrobiped.ident.fit import FitProblem, fd_jacobian, lsq, resid_task
from hydrobiped.ident.noise_model import white_noise_model
from hydrobiped.params import load_model
from hydrobiped.ident.synth import make_dataset


@pytest.fixture(scope="module")
def prob():
    m = load_model()
    cols, side, _ = make_dataset(m, "valves-closed", {"motor_lag": {"tau_m": 0.03}}, 0.02,
                                 seed=5, duration=2.0, bulk_scale=1.04)
    ds = Dataset(Path("jac.csv"), cols, side)
    chans, noise, sc, _, dec, n_train, n_val = _setup(ds, m, None)
    active = [nu for nu in NUISANCES if nu.name in ("bulk_modulus", "pfcv_friction")]
    p = FitProblem(ds, m, chans, [noise[c] for c in chans], n_train, n_val, dec, active,
                   white_noise_model(len(chans)))
    p.set_horizon(n_train)
    return p


@pytest.mark.parametrize("refresh", [0, 3])
def test_reused_jacobian_is_the_forward_difference_one(prob, refresh):
    eff = ("motor_lag",)
    x0 = prob.x_from(eff, {}, {"tau_m": 0.01})
    res = lsq(prob, eff, x0, 6, 1e-6, None, refresh)
    _, hi = prob.bounds(eff)
    fresh = fd_jacobian(prob, eff, res.x, prob.resid(eff, res.x), hi,
                        lambda tasks: [resid_task(prob, t) for t in tasks])
    if refresh == 0:
        assert res.jac_fd is not None          # always forward differences: reused
    if res.jac_fd is not None:
        np.testing.assert_array_equal(res.jac_fd, fresh)
    assert res.x[-1] > np.log(0.01 / 0.02) + 0.1     # the fit moved tau_m towards 0.03


@pytest.fixture(scope="module")
def prob_open():
    m = load_model()
    cols, side, _ = make_dataset(m, "bench-open-loop",
                                 {"cylinder_friction": {"F_c": 40.0, "b_c": 200.0}}, 0.02,
                                 seed=6, duration=2.0, bulk_scale=0.96)
    ds = Dataset(Path("jac-open.csv"), cols, side)
    chans, noise, sc, _, dec, n_train, n_val = _setup(ds, m, None)
    active = [nu for nu in NUISANCES if sc in nu.scenarios]
    p = FitProblem(ds, m, chans, [noise[c] for c in chans], n_train, n_val, dec, active,
                   white_noise_model(len(chans)))
    p.set_horizon(n_train)
    return p


@pytest.mark.parametrize("which", ["valves-closed", "bench-open-loop"])
def test_cheap_jacobian_against_the_explicit_one(prob, prob_open, which, monkeypatch):
    """The Jacobian columns from the cheaper implicit scheme (JAC_CHEAP)
    against forward differences of the explicit scheme at the same point
    and steps (the independent truth): each column within 5 % of its norm,
    and the Gauss-Newton step they give within 0.5 % (measured: columns
    within 0.42 % (valves closed) and 0.04 % (open loop), steps 1.5e-4 and 7.7e-5)."""
    from hydrobiped.ident import fit as fitmod
    p = prob if which == "valves-closed" else prob_open
    eff = ("motor_lag",) if which == "valves-closed" else ("cylinder_friction",)
    vals = {"tau_m": 0.025} if which == "valves-closed" else {"F_c": 30.0, "b_c": 150.0}
    x = p.x_from(eff, {nu.name: 1.02 for nu in p.active}, vals)
    f0 = p.resid(eff, x)
    _, hi = p.bounds(eff)
    run = lambda tasks: [resid_task(p, t) for t in tasks]     # noqa: E731
    monkeypatch.setattr(fitmod, "JAC_CHEAP", True)
    cheap = fd_jacobian(p, eff, x, f0, hi, run)
    monkeypatch.setattr(fitmod, "JAC_CHEAP", False)
    exact = fd_jacobian(p, eff, x, f0, hi, run)
    assert not np.array_equal(cheap, exact)           # really another scheme
    col = np.linalg.norm(cheap - exact, axis=0) / np.linalg.norm(exact, axis=0)
    assert np.all(col < 0.05), col
    step = lambda J: np.linalg.lstsq(J, -f0, rcond=None)[0]     # noqa: E731
    s_c, s_e = step(cheap), step(exact)
    assert np.linalg.norm(s_c - s_e) <= 0.005 * np.linalg.norm(s_e), (s_c, s_e)
