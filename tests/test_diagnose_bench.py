"""diagnose on bench-like data that the fitter's own simulator did not make
(issue 13).

Every case is drawn (seeded by its name) inside the published conditions and
simulated by a *differently configured* simulator: a 4x finer integration
sub-step (6.25 us instead of 25 us), every rig constant scaled at random
inside its range (bulk modulus +-10 %, valve CdA +-5 %, PFCV fs0 +-15 %,
poppet mass +-10 %, load mass +-3 %, the sidecar stating the nominal load),
constant pressure-sensor offsets up to +-0.05 MPa, Gaussian noise of random
level (0.01-0.03 MPa, 0.01-0.03 deg) coloured with a random correlation time
(0-10 ms).  Effect magnitudes are drawn log-uniform over the catalog's
plausible range (b_c uniform).  diagnose gets the nominal model and the data,
nothing else.

Cases: 20, both scenarios, none, singles and pairs; the one the method
gets wrong is a strict xfail with their measured numbers (``MISSES``).  Datasets are 6 s at
1 kHz (valves-closed) and 5 s (bench-open-loop), shorter than the 12 s a user
would record, to fit the test budget; the benchmark
(scripts/diagnose_speed.py) uses 12 s.

Asserted: the named cause (with valves open, a leak may be named as the
other leak when the true one is listed as equivalent), every true effect's
main parameter within 30 %, and the gain on the test part (the last 20 %,
never used for any choice; scored, like the criterion, on the forecast
restarted every 0.5 s window, docs/diagnosis.md): the calibrated model with
the named effects cuts the nominal model's noise-normalised RMS by at least
half and does better than the calibrated ``none``.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest

from hydrobiped.ident.calibration import NUISANCES, OFFSET_RANGE_MPA
from hydrobiped.ident.dataset import Dataset
from hydrobiped.ident.diagnose import diagnose
from hydrobiped.ident.effects import draw_plausible, EQUIVALENT, get_effect
from hydrobiped.params import load_model
from hydrobiped.ident.synth import make_dataset

TOL = 0.30
FINE_SUBSTEP = 6.25e-6
DURATION = {"valves-closed": 6.0, "bench-open-loop": 5.0}

VC, OL = "valves-closed", "bench-open-loop"
CASES = [
    (VC, ()), (VC, ()), (VC, ("pump_leakage",)), (VC, ("entrained_air",)),
    (VC, ("motor_lag",)), (VC, ("entrained_air", "motor_lag")),
    (VC, ("motor_lag", "pump_leakage")), (VC, ("entrained_air", "pump_leakage")),
    (OL, ()), (OL, ()), (OL, ("internal_leakage",)), (OL, ("pump_leakage",)),
    (OL, ("entrained_air",)), (OL, ("cylinder_friction",)), (OL, ("motor_lag",)),
    (OL, ("cylinder_friction", "internal_leakage")), (OL, ("entrained_air", "motor_lag")),
    (OL, ("motor_lag", "pump_leakage")), (OL, ("cylinder_friction", "entrained_air")),
    (OL, ("entrained_air", "internal_leakage")),
]
IDS = [f"{i:02d}-{sc}-{'+'.join(e) or 'none'}" for i, (sc, e) in enumerate(CASES)]

# Misses, measured (deterministic; kept as strict xfail with the numbers).
# 16 and 18 were misses of the earlier pair search; 19 (the true pair 84 of
# validation BIC behind the other leak's pair, open loop) is named right
# since the held-out parts are scored on the restarted forecast
# (hydrobiped/ident/shooting.py; the other leak's pair, which fits training
# alike, is listed as equivalent).  12 remains: named right, but the fitted
# model's unmeasured poppet, floating at 0.10 mm where the data's is at
# 0.17 mm at the last test window's start, seats about 40 ms early there.
MISSES = {
    "12-bench-open-loop-entrained_air": "named entrained_air, x0 -1.4 %, K fitted x0.926 "
    "(true x0.937), the search's training optimum is the oracle's; test-part gain 29.8 % "
    "against the nominal model, 32.7 % against calibrated none, restarted forecast (open "
    "loop: 37.2 % / -36.0 %): the fitted model's poppet (0.10 mm, the data's 0.17 mm at the "
    "last window's start) seats about 40 ms early and the joint then errs by up to 4 deg",
}
PARAMS = [pytest.param(sc, e, id=i, marks=[pytest.mark.xfail(strict=True, reason=MISSES[i])]
                       if i in MISSES else []) for (sc, e), i in zip(CASES, IDS)]


def bench_case(case_id: str, scenario: str, effects):
    """A dataset from the differently configured simulator; the truth."""
    rng = np.random.default_rng(zlib.crc32(case_id.encode()))
    truth = {e: draw_plausible(e, rng) for e in effects}
    rig = {nu.name: float(1.0 + rng.uniform(-nu.rel_range, nu.rel_range)) for nu in NUISANCES}
    offsets = {c: float(rng.uniform(-OFFSET_RANGE_MPA, OFFSET_RANGE_MPA))
               for c in ("p_a_mpa", "p_b_mpa", "p_cap_mpa", "p_rod_mpa")}
    noise = float(rng.uniform(0.01, 0.03))
    m = load_model()
    cols, side, _ = make_dataset(
        m, scenario, truth, noise, seed=int(rng.integers(1 << 30)),
        duration=DURATION[scenario], rig=rig, offsets_mpa=offsets,
        noise_tau=float(rng.uniform(0.0, 0.01)), joint_noise_deg=float(rng.uniform(0.01, 0.03)),
        max_substep=FINE_SUBSTEP)
    return Dataset(Path(f"{case_id}.csv"), cols, side), truth, rig, offsets, m


def _swap_leak(name: str, scenario: str) -> str:
    for pair in EQUIVALENT.get(scenario, ()):
        if name in pair:
            return pair[1] if name == pair[0] else pair[0]
    return name


def accepted_causes(scenario: str, effects) -> set[str]:
    """The true cause, and with valves open the same with a leak named as
    the other leak (SPEC 4: equivalent explanations)."""
    names = sorted(effects)
    out = {"+".join(names) or "none"}
    for i, n in enumerate(names):
        alt = _swap_leak(n, scenario)
        if alt != n and alt not in names:
            out.add("+".join(sorted(names[:i] + [alt] + names[i + 1:])))
    return out


def found_parameters(d, truth, scenario) -> dict:
    """The estimate of every true effect's parameters: from the winner, or
    from the equivalent explanation that names the true effects."""
    want = "+".join(sorted(truth))
    if d.cause == want:
        return d.best.params
    for c in d.equivalent:
        if c.effect == want:
            return c.params
    return {}


def _report(case_id, truth, rig, d, found):
    errs = {p: found.get(p, float("nan")) / v - 1.0 for e in truth.values() for p, v in e.items()}
    print(f"\nCASE {case_id}: cause {d.cause}, equivalent {[c.effect for c in d.equivalent]}, "
          f"param errors {', '.join(f'{k} {100 * v:+.1f}%' for k, v in errs.items()) or '-'}, "
          f"K x{d.best.scales.get('bulk_modulus', 1):.4f} (true x{rig['bulk_modulus']:.4f}), "
          f"gain {100 * d.gain:.1f} %, effect gain {100 * d.effect_gain:.1f} %, "
          f"{d.seconds:.1f} s")


@pytest.mark.slow
@pytest.mark.parametrize("scenario, effects", PARAMS)
def test_bench_like_case(scenario, effects, request):
    case_id = request.node.callspec.id
    ds, truth, rig, offsets, m = bench_case(case_id, scenario, effects)
    d = diagnose(ds, m)
    found = found_parameters(d, truth, scenario)
    _report(case_id, truth, rig, d, found)
    assert d.cause in accepted_causes(scenario, effects), \
        [(c.effect, round(c.criterion, 1)) for c in d.ranking]
    if d.cause != "+".join(sorted(effects)) and effects:
        assert found, ("the true cause is not among the equivalent explanations",
                       [c.effect for c in d.equivalent])
    for name, vals in truth.items():
        p = get_effect(name).primary.name
        assert abs(found[p] / vals[p] - 1.0) <= TOL, (name, found, vals)
    if effects:
        assert d.gain >= 0.5, d.gain
        assert d.effect_gain > 0.0, d.effect_gain
