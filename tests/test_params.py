"""Parameter set: file = SPEC defaults, units, clear errors naming the key."""

from __future__ import annotations

import dataclasses
import math

import pytest

from hydrobiped.params import (Model, ModelFileError, default_model_path, dump_model,
                               load_model)


def test_model_file_equals_spec_defaults():
    m = load_model()
    ref = Model()
    for sec in dataclasses.fields(Model):
        a, b = getattr(m, sec.name), getattr(ref, sec.name)
        if dataclasses.is_dataclass(a):
            for f in dataclasses.fields(a):
                assert getattr(a, f.name) == pytest.approx(getattr(b, f.name), rel=1e-13), \
                    (sec.name, f.name)


def test_derived_spec_numbers():
    m = load_model()
    assert m.cylinder.cap_area == pytest.approx(490.874e-6, rel=1e-6)
    assert m.cylinder.rod_area == pytest.approx(289.812e-6, rel=1e-6)
    assert m.cylinder.alpha == pytest.approx(0.5904, abs=1e-4)
    assert m.pfcv.ball_area == pytest.approx(78.54e-6, rel=1e-4)
    assert m.pfcv.tank_passage_area == pytest.approx(3.1416e-6, rel=1e-4)
    # valves: 5 L/min at 1 MPa through Cd*A = 1.738 mm^2 (turbulent limit)
    q = m.valves.cd_area_max * math.sqrt(2 / m.oil.density * 1e6)
    assert q * 60e3 == pytest.approx(5.0, rel=2e-3)
    assert m.oil.kinematic_viscosity(40.0) * 1e6 == pytest.approx(14.68, rel=1e-9)
    assert m.oil.kinematic_viscosity(100.0) * 1e6 == pytest.approx(3.717, rel=1e-9)
    assert m.oil.kinematic_viscosity(25.0) * 1e6 == pytest.approx(24.88, rel=5e-3)


def test_dump_round_trip(tmp_path):
    m = Model().replace(**{"effects.motor_lag": 0.015, "oil.bulk_modulus": 90e6})
    p = tmp_path / "m.toml"
    p.write_text(dump_model(m))
    m2 = load_model(p)
    assert m2.effects.motor_lag == pytest.approx(0.015, rel=1e-14)
    assert m2.oil.bulk_modulus == pytest.approx(90e6, rel=1e-14)


def test_base_and_override(tmp_path):
    p = tmp_path / "robot.toml"
    p.write_text(f'base = "{default_model_path()}"\n[variable_relief]\nset_pressure_mpa = 12.0\n')
    m = load_model(p)
    assert m.variable_relief.set_pressure == 12e6
    assert m.pump_relief.set_pressure == 21e6


@pytest.mark.parametrize("text,msg", [
    ("[pump]\ndisplacment_cm3_per_rev = 1.6\n", "[pump].displacment_cm3_per_rev: unknown key"),
    ("[pump]\ndisplacement_cm3_per_rev = -1\n", "[pump].displacement_cm3_per_rev: -1 out of range"),
    ("[pump]\ndisplacement_cm3_per_rev = 'x'\n", "expected a number"),
    ("[pumps]\n", "[pumps]: unknown section"),
    ("[pump\n", "not valid TOML"),
    ("[cylinder]\nrod_mm = 30\n", "rod_mm must be smaller than bore_mm"),
])
def test_bad_files_name_the_key(tmp_path, text, msg):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ModelFileError) as ei:
        load_model(p)
    assert msg in str(ei.value) and str(p) in str(ei.value)


def test_missing_file():
    with pytest.raises(ModelFileError, match="cannot read"):
        load_model("/nonexistent/model.toml")
