"""The restarted (multiple-shooting) forecast of the held-out parts (issue 13,
:mod:`hydrobiped.ident.shooting`, :func:`hydrobiped.ident.fit.forecast`).

Checked against truths that do not come from the code under test: a restart
from the model's own, unmoved state continues the open-loop simulation (the
same arithmetic, noise-free data of the same model); a restart from the
measurements removes an integrated-state error whose size is known (the
data start 1 deg away from the angle the sidecar states: open loop, the
joint carries that error through the record; restarted, only what the
lookback mean and the unmeasured states leave)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hydrobiped.ident.dataset import Dataset
from hydrobiped.ident.fit import CHANNELS, FitProblem, forecast
from hydrobiped.ident.noise_model import white_noise_model
from hydrobiped.hydraulics.circuit import Z_OM, Z_TH
from hydrobiped.ident import shooting
from hydrobiped.ident.shooting import restart_state, windows
from hydrobiped.ident.synth import make_dataset
from hydrobiped.params import load_model


def test_windows_cut_a_part_without_gaps():
    for a, b, w in ((0, 100, 30), (600, 800, 500), (10, 11, 500), (3000, 4000, 250)):
        ws = windows(a, b, w)
        assert ws[0][0] == a and ws[-1][1] == b
        assert all(p[1] == q[0] for p, q in zip(ws, ws[1:]))
        lens = [q - p for p, q in ws]
        assert max(lens) - min(lens) <= 1 and len(ws) == max(1, round((b - a) / w))


def test_restart_state_moves_only_the_joint(monkeypatch):
    chans = ["p_a_mpa", "joint_deg", "pump_speed_rpm"]
    scale = [CHANNELS[c][1] for c in chans]
    resid = np.zeros((20, 3))
    resid[5:10] = [0.02, 0.5, 30.0]         # MPa, deg, rpm: a constant offset, no slope
    z0 = np.arange(9.0)
    z = restart_state(z0, resid, chans, scale, 10, 5, 1e-3)
    assert z[Z_TH] == pytest.approx(z0[Z_TH] + math.radians(0.5))
    assert z[Z_OM] == pytest.approx(z0[Z_OM], abs=1e-9)
    assert all(z[i] == z0[i] for i in range(9) if i not in (Z_TH, Z_OM))  # pressures, pump
    # a ramp: the level extrapolated to the window's start; the rate unmoved
    # unless asked (shooting.RATE), then by the line's slope; a partial gain
    resid[:, 1] = 0.1 * np.arange(20)       # deg per 1 ms sample
    z = restart_state(z0, resid, chans, scale, 10, 5, 1e-3)
    assert z[Z_TH] == pytest.approx(z0[Z_TH] + math.radians(1.0))
    assert z[Z_OM] == pytest.approx(z0[Z_OM], abs=1e-9)
    z3 = restart_state(z0, resid, chans, scale, 10, 5, 1e-3, 0.3)
    assert z3[Z_TH] == pytest.approx(z0[Z_TH] + 0.3 * math.radians(1.0))
    monkeypatch.setattr(shooting, "RATE", True)
    z = restart_state(z0, resid, chans, scale, 10, 5, 1e-3)
    assert z[Z_OM] == pytest.approx(z0[Z_OM] + math.radians(100.0))
    # the window's own samples never enter its start
    resid[10:] = 99.0
    assert np.array_equal(restart_state(z0, resid, chans, scale, 10, 5, 1e-3), z)


def _problem(ds, m):
    chans = [c for c in CHANNELS if c in ds.columns]
    nt = ds.t.size
    return FitProblem(ds, m, chans, np.ones(len(chans)), int(0.6 * nt), int(0.8 * nt), 5, [],
                      white_noise_model(len(chans)))


@pytest.fixture(scope="module")
def clean_open_loop():
    m = load_model()
    cols, side, _ = make_dataset(m, "bench-open-loop", {}, 0.0, duration=3.0,
                                 joint_noise_deg=0.0)
    return Dataset(Path("clean.csv"), cols, side), m


def test_restart_from_the_models_own_state_continues_the_open_loop(clean_open_loop):
    ds, m = clean_open_loop
    prob = _problem(ds, m)
    assert len(prob.win_val) == 1 and len(prob.win_test) == 1      # 0.6 s parts
    s, shot, _ = forecast(prob, m, np.zeros(len(prob.chans)))
    scale = np.max(np.abs(s), axis=0)
    assert np.max(np.abs(shot - s) / scale) < 1e-9


def test_restart_removes_an_integrated_state_error(clean_open_loop):
    ds, m = clean_open_loop
    side = dict(ds.sidecar)
    side["joint0_deg"] = float(side.get("joint0_deg", 0.0)) + 1.0     # the model starts 1 deg off
    wrong = Dataset(ds.path, ds.columns, side)
    prob = _problem(wrong, m)
    s, shot, _ = forecast(prob, m, np.zeros(len(prob.chans)))
    j = prob.chans.index("joint_deg")
    n = prob.n_train
    open_err = np.sqrt(np.mean((s[n:, j] - prob.meas[n:, j]) ** 2))
    shot_err = np.sqrt(np.mean((shot[n:, j] - prob.meas[n:, j]) ** 2))
    assert 0.5 < open_err < 1.5                 # the known error, carried open loop
    assert shot_err < 0.25 * open_err, (open_err, shot_err)     # measured 0.103 of 0.735
