"""diagnose: hide an effect in synthetic data, find it again (issue 6).

Every case draws the effect's magnitude at random (seeded, log-uniform over
the catalog's plausible range; b_c uniform), adds 0.02 MPa pressure noise
(0.02 deg joint, 2 rpm speed) and a nuisance mismatch: the data's bulk
modulus is 5 % off the nominal (sign drawn).  diagnose gets the nominal model
and the data, nothing else.

Datasets are 6 s at 1 kHz (the benchmark, scripts/diagnose_speed.py, uses
the full 12 s): the valves-closed pattern then sweeps 300 -> 2000 rpm and
0.2 -> 1 Hz in 6 s, the open-loop pattern is the same sum of cosines cut at
6 s.  The gain is measured on the test part (the last 20 %).

These are the issue-6 data (the fitter's own simulator, white noise, only K
off): a regression check that such data are still named as before, on a
subset of the catalog to keep the budget; the bench-like data of issue 13
(nuisances, offsets, coloured noise, another sub-step) are in
tests/test_diagnose_bench.py.
"""

from __future__ import annotations

import json
import math
import zlib
from pathlib import Path

import numpy as np
import pytest

from hydrobiped.cli import main
from hydrobiped.ident.dataset import Dataset, write_dataset
from hydrobiped.ident.diagnose import diagnose
from hydrobiped.ident.effects import draw_plausible, EQUIVALENT, get_effect
from hydrobiped.params import load_model
from hydrobiped.ident.replay import replay
from hydrobiped.ident.synth import make_dataset

DURATION = 6.0
NOISE_MPA = 0.02
TOL = 0.25          # parameter within +-25 %
MIN_GAIN = 0.5      # held-out RMS reduction on the channels the effect moves

CASES = [("valves-closed", "none"), ("valves-closed", "motor_lag"),
         ("bench-open-loop", "internal_leakage"), ("bench-open-loop", "cylinder_friction")]

_cache: dict = {}


def case(scenario: str, effect: str, drop=()):
    key = (scenario, effect, tuple(drop))
    if key in _cache:
        return _cache[key]
    rng = np.random.default_rng(zlib.crc32(f"{scenario}/{effect}".encode()))
    vals = draw_plausible(effect, rng) if effect != "none" else {}
    ks = 1.05 if rng.random() < 0.5 else 0.95
    m = load_model()
    effs = {effect: vals} if vals else {}
    cols, side, mdata = make_dataset(m, scenario, effs, NOISE_MPA, seed=int(rng.integers(1e6)),
                                     duration=DURATION, bulk_scale=ks)
    for c in drop:
        cols.pop(c)
    ds = Dataset(Path(f"{scenario}-{effect}.csv"), cols, side)
    d = diagnose(ds, m)
    _cache[key] = (ds, vals, ks, mdata, d)
    return _cache[key]


def moved_channels(ds, mdata, effect, d) -> list[str]:
    """Channels the hidden effect moves on the held-out part by more than
    3 noise levels (noise-free truth with vs without the effect)."""
    if effect == "none":
        return []
    e = get_effect(effect)
    off = mdata.replace(**{p.field: 0.0 for p in e.params})
    a, b = replay(ds, mdata), replay(ds, off)
    ho = ds.t >= d.test_time
    out = []
    sig = {"p_a_mpa": ("p_a", 1e-6), "p_b_mpa": ("p_b", 1e-6), "p_cap_mpa": ("p_c", 1e-6),
           "p_rod_mpa": ("p_r", 1e-6), "joint_deg": ("theta", 180 / math.pi),
           "pump_speed_rpm": ("n", 1.0)}
    for c in d.channels:
        attr, f = sig[c]
        diff = (getattr(a, attr) - getattr(b, attr))[ho] * f
        if np.sqrt(np.mean(diff ** 2)) > 3.0 * d.noise[c]:
            out.append(c)
    return out


def _report(scenario, effect, vals, ks, d, moved):
    est = {k: f"{v:.4g}" for k, v in d.best.params.items()}
    print(f"\n[{scenario} / {effect}] true {vals} K x{ks}: cause {d.cause} {est} "
          f"K x{d.best.bulk_scale:.4f}, equivalent {[c.effect for c in d.equivalent]}, "
          f"gain {100 * d.gain:.1f} %, moved {moved}: "
          + ", ".join(f"{c} {100 * d.gain_channels[c]:.1f} % (open loop "
                      f"{100 * d.open_loop['gain_channels'][c]:.1f} %)" for c in moved)
          + f" ({d.seconds:.1f} s)")


@pytest.mark.slow
@pytest.mark.parametrize("scenario, effect", CASES)
def test_hidden_effect_is_found(scenario, effect):
    ds, vals, ks, mdata, d = case(scenario, effect)
    moved = moved_channels(ds, mdata, effect, d)
    _report(scenario, effect, vals, ks, d, moved)
    if effect == "none":
        assert d.cause == "none", [(c.effect, c.criterion) for c in d.ranking]
        return
    pair = [p for p in EQUIVALENT.get(scenario, ()) if effect in p]
    if d.cause != effect and pair:
        # SPEC 4: with valves open the two leaks may be equivalent; then the
        # true one must be reported as the equivalent explanation.
        eq = {c.effect: c for c in d.equivalent}
        assert d.cause in pair[0] and effect in eq, (d.cause, list(eq))
        found = eq[effect].params
    else:
        assert d.cause == effect, [(c.effect, c.criterion) for c in d.ranking]
        found = d.best.params
    primary = get_effect(effect).primary.name
    assert abs(found[primary] / vals[primary] - 1.0) <= TOL, (found, vals)
    assert moved, "the effect moves no channel beyond the noise: case not meaningful"
    assert d.gain >= MIN_GAIN, d.gain        # overall, the restarted forecast
    # `moved` is an open-loop property (the truth with and without the effect,
    # simulated from the start), so each moved channel's gain is the open-loop
    # one; the restarted forecast takes a drifting channel's error out of the
    # nominal and the extended model alike (bench-open-loop friction: p_b 18.5 %
    # restarted; docs/diagnosis.md)
    for c in moved:
        assert d.open_loop["gain_channels"][c] >= MIN_GAIN, (c, d.open_loop["gain_channels"],
                                                             d.gain_channels)


@pytest.mark.slow
@pytest.mark.parametrize("truth, other", [("entrained_air", "motor_lag"),
                                          ("motor_lag", "entrained_air")])
def test_air_and_motor_lag_told_apart_from_pressures_alone(truth, other):
    """Entrained air and motor lag both delay the pressure build-up after a
    reversal.  Without the pump speed channel (which shows the lag directly)
    the pressures alone must still separate them, valves closed."""
    ds, vals, ks, mdata, d = case("valves-closed", truth, drop=("pump_speed_rpm",))
    _report("valves-closed (no speed channel)", truth, vals, ks, d, [])
    assert d.cause == truth
    crit = {c.effect: c.criterion for c in d.ranking}
    assert crit[other] > crit[truth] + 10.0, crit
    assert other not in [c.effect for c in d.equivalent]


@pytest.mark.slow
def test_valves_closed_does_not_claim_unobservable_effects():
    ds, vals, ks, mdata, d = case("valves-closed", "pump_leakage")
    tried = {c.effect for c in d.ranking if len(c.effects) <= 1}
    assert tried == {"none", "pump_leakage", "entrained_air", "motor_lag"}
    for c in d.ranking:
        assert set(c.effects) <= {"pump_leakage", "entrained_air", "motor_lag"}


def test_json_cli_and_write_model(tmp_path, capsys):
    """CLI: --json object, --write-model file that replay accepts (short data,
    two candidates, to stay cheap)."""
    data = tmp_path / "d.csv"
    assert main(["make-data", "--scenario", "valves-closed", "--effect", "motor_lag=0.03",
                 "--duration", "3", "--seed", "2", "--out", str(data)]) == 0
    capsys.readouterr()
    mf = tmp_path / "ext.toml"
    assert main(["diagnose", str(data), "--json", "--quiet", "--effects",
                 "motor_lag,pump_leakage", "--write-model", str(mf)]) == 0
    res = json.loads(capsys.readouterr().out)
    for k in ("cause", "causes", "parameters", "uncertainty", "nominal_rmse",
              "extended_rmse", "gain", "ranking", "equivalent", "nuisance"):
        assert k in res
    assert res["cause"] == "motor_lag" and res["causes"] == ["motor_lag"]
    assert abs(res["parameters"]["tau_m"] / 0.03 - 1) < TOL
    assert res["uncertainty"]["tau_m"] > 0
    # the pair is tried: fitted, or rejected early (its added effect switched off)
    assert ({r["effect"] for r in res["ranking"]} | set(res["rejected_pairs"])
            == {"none", "motor_lag", "pump_leakage", "motor_lag+pump_leakage"})
    assert res["nuisance"]["bulk_modulus"]["sigma"] > 0
    m = load_model(mf)
    assert abs(m.effects.motor_lag / res["parameters"]["tau_m"] - 1) < 1e-9
    sim = tmp_path / "sim.csv"
    assert main(["replay", str(data), "--model", str(mf), "--out", str(sim)]) == 0


@pytest.mark.parametrize("mutate, words", [
    (lambda c: c.pop("p_b_mpa"), "missing required column"),
    (lambda c: c.__setitem__("p_a_mpa", c["p_a_mpa"] * 10), "looks like bar"),
    (lambda c: c["time_s"].__setitem__(5, c["time_s"][4]), "not strictly increasing"),
])
def test_bad_data_is_a_clear_error(tmp_path, capsys, mutate, words):
    m = load_model()
    cols, side, _ = make_dataset(m, "valves-closed", {}, 0.02, duration=0.2)
    cols = {k: np.array(v) for k, v in cols.items()}
    mutate(cols)
    p = tmp_path / "bad.csv"
    write_dataset(p, cols, side)
    rc = main(["diagnose", str(p), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("hydrobiped: error:") and words in err
    assert "\n" not in err


def test_unknown_effect_option(tmp_path, capsys):
    rc = main(["diagnose", str(tmp_path / "x.csv"), "--effects", "gremlins"])
    assert rc == 2 and "unknown effect" in capsys.readouterr().err
