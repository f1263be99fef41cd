"""The hips' circuit integrator as a choice (joints/kernel.with_hip_integrator,
issue 16), checked on a walk's own hip motion: one hip circuit driven by the
logged MuJoCo angle and rate and the walk's demands, under its controller,
against a fine reference (explicit, 10x the sub-steps), which is itself
checked against a different scheme (implicit at 50 us).  The harness is
scripts/hip_integrator_accuracy.py (its table is in docs/notes.md, Speed).

Limits are about 10x the deviations achieved on this 3-step walk (measured
2026-12-15: cross-check 1.1e-5; explicit:40 1.1e-4, implicit:1 4.4e-4,
implicit:2 1.2e-4 of peak pressure, RMS)."""
import runpy
from pathlib import Path

import numpy as np
import pytest

from hydrobiped.joints.kernel import parse_integrator, with_hip_integrator
from hydrobiped.params import load_model
from hydrobiped.robot.hydraulic_hip import HydraulicHips, robot_hip_model_path

ACC = runpy.run_path(str(Path(__file__).resolve().parents[1] / "scripts"
                         / "hip_integrator_accuracy.py"), run_name="hip_integrator_accuracy")


@pytest.fixture(scope="module")
def motion():
    return ACC["logged_motion"](steps=3)


@pytest.fixture(scope="module")
def reference(motion):
    return ACC["drive"](motion, ACC["REFERENCE"])


def test_choice_syntax():
    assert parse_integrator("explicit:40") == ("explicit", 40)
    assert parse_integrator("implicit") == ("implicit", 1)
    assert parse_integrator("explicit") == ("explicit", 40)
    for bad in ("rk4:2", "implicit:0", "implicit:x", "explicit:5", "implicit:-1"):
        with pytest.raises(ValueError):
            parse_integrator(bad)


def test_the_shipped_hips_are_explicit_40():
    m = load_model(robot_hip_model_path())
    assert with_hip_integrator(m, "explicit:40") == m
    assert m.integration.implicit_substep == 0.0
    imp = with_hip_integrator(m, "implicit:4")
    assert imp.integration.implicit_substep == pytest.approx(2.5e-4)
    assert with_hip_integrator(imp, "explicit:40") == m


def test_the_choice_reaches_the_kernel(motion):
    """explicit:40 is bit for bit the default hips; another choice changes
    the result (the kernel runs what the model says)."""
    n = 400
    default = HydraulicHips("proposed", n_steps=n)
    for t, q, qd, a, b, c, ff in motion[:n]:
        default.torque("left", t, q, qd, a, b, 1e-3, c, ff)
    d = default.raw_log("left")
    same = ACC["drive"](motion[:n], "explicit:40")
    other = ACC["drive"](motion[:n], "implicit:1")
    for k in ("p_a", "p_cap", "y", "force", "tau"):
        np.testing.assert_array_equal(same[k], d[k])
    assert np.max(np.abs(other["p_cap"] - d["p_cap"])) > 10.0        # Pa


def test_reference_is_converged_and_the_motion_switches_the_pfcv(motion, reference):
    assert ACC["pfcv_switches"](reference) >= 4
    cross = ACC["deviation"](ACC["drive"](motion, ACC["CROSS_CHECK"]), reference)
    assert cross["pressure_rms"] < 1.1e-4
    assert cross["force_rms"] < 1.6e-4 and cross["poppet_rms"] < 1.7e-4


@pytest.mark.parametrize("choice,p_rms,f_rms,y_rms", [
    ("explicit:40", 1.1e-3, 1.5e-3, 1.4e-3),
    ("implicit:1", 4.4e-3, 5.6e-3, 1.0e-2),
    ("implicit:2", 1.2e-3, 1.8e-3, 2.4e-3),
])
def test_each_choice_against_the_reference(motion, reference, choice, p_rms, f_rms, y_rms):
    dev = ACC["deviation"](ACC["drive"](motion, choice), reference)
    assert dev["pressure_rms"] < p_rms, dev
    assert dev["force_rms"] < f_rms, dev
    assert dev["poppet_rms"] < y_rms, dev
    assert dev["mode_agreement"] > 0.99, dev


def test_implicit_converges_with_its_substeps(motion, reference):
    devs = [ACC["deviation"](ACC["drive"](motion, f"implicit:{m}"), reference)["pressure_rms"]
            for m in (1, 2, 4)]
    assert devs[0] > devs[1] > devs[2], devs


def test_substep_count_replays_the_drive(motion):
    """The count's replay reproduces the drive (checked inside, bit for
    bit) and counts N for explicit, at least M for implicit."""
    short = motion[:1500]
    assert ACC["substeps_per_step"](short, "explicit:40") == 40.0
    assert 1.0 <= ACC["substeps_per_step"](short, "implicit:1") < 1.5


def test_walk_statistics_of_the_integrator_study():
    """scripts/hip_integrator_walks.py: McNemar's exact test on paired falls
    (against scipy's binomial test by hand: 7 vs 1 discordant walks, two-sided
    p = 2 * 9/256), the pooled set keeps each walk once, and the hip error
    difference counts only walks both complete."""
    W = runpy.run_path(str(Path(__file__).resolve().parents[1] / "scripts"
                           / "hip_integrator_walks.py"), run_name="hip_integrator_walks")

    def rows(falls, errs=None):
        return [{"walk": f"w{i}", "fell": f, "fall_time_s": 1.0 if f else None,
                 "hip_max_err_deg": (errs or [1.0] * len(falls))[i]}
                for i, f in enumerate(falls)]
    a = rows([True] * 7 + [False] + [True, False])
    b = rows([False] * 7 + [True] + [True, False])
    only_a, only_b, p = W["mcnemar"](a, b)
    assert (only_a, only_b) == (7, 1)
    assert p == pytest.approx(2 * 9 / 256)
    assert W["mcnemar"](a, a)[2] == 1.0
    med, mx, n = W["err_diff"](rows([False, True, False], [1.0, 5.0, 2.0]),
                               rows([False, False, False], [1.5, 1.0, 4.0]))
    assert (med, mx, n) == (pytest.approx(1.25), pytest.approx(2.0), 2)
    pooled = W["pooled"]({"s1": {"c": rows([True, False])}, "s2": {"c": rows([True, True, False])}})
    assert [x["walk"] for x in pooled["c"]] == ["w0", "w1", "w2"]
