"""Controllers: sensors only, determinism, parameter file, per-step contract."""
import math

import numpy as np
import pytest

from hydrobiped.hydraulics.circuit import Circuit, Z_Y, Z_YD
from hydrobiped.hydraulics.openloop import static_state
from hydrobiped.control.controllers import (CONTROLLERS, Demand, load_controller_params,
                                    make_controller)
from hydrobiped.params import ModelFileError, load_model
from hydrobiped.control.poppet import PoppetPredictor
from hydrobiped.hydraulics.sensors import SensorModel, Sensors


def _closed_loop(name, garbage=False, steps=1500):
    """Run a controller on the plant; optionally scramble the plant's poppet
    state *after* the sensors were read (same sensor readings, garbage
    internal state) -- the controller output must not change."""
    m = load_model()
    plant = Circuit(m)
    plant.z[:] = static_state(m, 0.0)
    sens = SensorModel(m, 0)
    ctrl = make_controller(name, m)
    ctrl.reset(0.0)
    rng = np.random.default_rng(7)
    out, readings = [], []
    for k in range(steps):
        t = k * 1e-3
        s = sens.read(t, plant.z)
        readings.append(s)
        if garbage:
            saved = plant.z[Z_Y], plant.z[Z_YD]
            plant.z[Z_Y], plant.z[Z_YD] = rng.uniform(-1e3, 1e3), rng.uniform(-1e3, 1e3)
        w = 2 * math.pi * 0.5
        c = ctrl.step(s, Demand(0.35 * math.sin(w * t), 0.35 * w * math.cos(w * t),
                                -0.35 * w * w * math.sin(w * t)), 1e-3)
        if garbage:
            plant.z[Z_Y], plant.z[Z_YD] = saved
        out.append((c.n_cmd, c.valve_1a, c.valve_1b, c.mode, c.y_pred))
        plant.step(c.n_cmd, c.valve_1a, c.valve_1b, 1e-3)
    return np.array(out), readings


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_controller_sees_sensors_only(name):
    a, _ = _closed_loop(name, garbage=False)
    b, _ = _closed_loop(name, garbage=True)
    np.testing.assert_array_equal(a, b)


def test_sensor_record_has_no_poppet():
    fields = set(Sensors.__slots__)
    assert fields == {"t", "p_a", "p_b", "p_cap", "p_rod", "theta", "n"}


def test_controller_replay_from_sensor_log_only():
    """Feeding the logged sensor readings to a fresh controller reproduces
    its commands exactly: nothing but the sensors enters."""
    a, readings = _closed_loop("proposed", steps=800)
    m = load_model()
    ctrl = make_controller("proposed", m)
    ctrl.reset(0.0)
    w = 2 * math.pi * 0.5
    for k, s in enumerate(readings):
        t = k * 1e-3
        c = ctrl.step(s, Demand(0.35 * math.sin(w * t), 0.35 * w * math.cos(w * t),
                                -0.35 * w * w * math.sin(w * t)), 1e-3)
        assert (c.n_cmd, c.valve_1a, c.valve_1b, c.mode) == tuple(a[k, :4])


def test_sensor_noise_seeded_and_quantised():
    m = load_model().replace(**{"sensors.pressure_noise": 0.02e6,
                                "sensors.pressure_quantum": 0.001e6,
                                "sensors.angle_offset": math.radians(0.5)})
    z = static_state(m, 0.2)
    r1 = [SensorModel(m, 3).read(0.0, z) for _ in range(1)]
    s1, s2 = SensorModel(m, 3), SensorModel(m, 3)
    a = [s1.read(0.0, z).p_a for _ in range(50)]
    b = [s2.read(0.0, z).p_a for _ in range(50)]
    assert a == b
    assert np.std(np.array(a) - z[0]) == pytest.approx(0.02e6, rel=0.4)
    assert all(abs(v / 1e3 - round(v / 1e3)) < 1e-6 for v in a)
    assert r1[0].theta == pytest.approx(0.2 + math.radians(0.5))


def test_predictor_matches_plant_poppet_with_exact_pressures():
    """Valves closed, the plant's own pressures fed to the predictor: the
    predicted poppet follows the plant's (same kernel, ZOH pressures)."""
    m = load_model()
    plant = Circuit(m)
    plant.reset()
    pred = PoppetPredictor(m)
    worst = 0.0
    for k in range(1500):
        n = 800.0 if k < 500 else -800.0
        pa, pb = plant.z[0], plant.z[1]
        plant.step(n, 0.0, 0.0, 1e-3)
        pred.step(pa, pb, 1e-3)
        worst = max(worst, abs(pred.y - plant.z[Z_Y]))
    assert plant.z[Z_Y] == pytest.approx(m.pfcv.stroke)
    assert worst < 0.05 * m.pfcv.stroke


def test_controller_params_file_errors(tmp_path):
    p = load_controller_params()
    assert p.pressure_mode.v0_over_k == pytest.approx(104.1e-15, rel=1e-9)
    assert p.for_controller("improved").pressure_mode.switch_dp == pytest.approx(0.05e6)
    assert p.for_controller("improved").improved.seat_reaction == pytest.approx(0.0055)
    bad = tmp_path / "c.toml"
    bad.write_text("[feedback]\nkp = 3\n")
    with pytest.raises(ModelFileError, match="kp"):
        load_controller_params(bad)
    bad.write_text("[feedback]\nkp_per_s = -3\n")
    with pytest.raises(ModelFileError, match="out of range"):
        load_controller_params(bad)
    bad.write_text("[gains]\n")
    with pytest.raises(ModelFileError, match="unknown section"):
        load_controller_params(bad)


def test_controller_own_model_mismatch():
    """The controller's model is its own: changing it changes the prediction only."""
    m = load_model()
    c1 = make_controller("proposed", m)
    c2 = make_controller("proposed", m.replace(**{"pfcv.mass": 10.0}))
    s = Sensors(0.0, 0.0, 0.3e6, 0.0, 0.0, 0.0, 0.0)
    for c in (c1, c2):
        c.reset(0.0)
        for _ in range(50):
            c.step(s, Demand(0.0), 1e-3)
    assert c2.pred.y > c1.pred.y > 0.0


def test_own_outer_loop_tables(tmp_path):
    """``[own.NAME.feedback]`` / ``[own.NAME.valves]``: that controller's own
    outer loop on top of the shared tables; the others keep the shared
    values; a study that sets a shared key sets it for every controller."""
    f = tmp_path / "c.toml"
    f.write_text("[feedback]\nkp_per_s = 10.0\n[own.proposed.feedback]\nkp_per_s = 20.0\n"
                 "[own.proposed.valves]\nmeter_out_dp_mpa = 0.7\n")
    p = load_controller_params(f)
    m = load_model()
    kp = {n: make_controller(n, m, p).params.feedback.kp for n in CONTROLLERS}
    assert kp == {"baseline": 10.0, "proposed": 20.0, "improved": 10.0}
    assert make_controller("proposed", m, p).params.valves.meter_out_dp == pytest.approx(0.7e6)
    assert make_controller("improved", m, p).params.valves.meter_out_dp == \
        p.valves.meter_out_dp
    swept = p.replace(**{"feedback.kp": 12.0})
    assert {n: swept.for_controller(n).feedback.kp for n in CONTROLLERS} == \
        {"baseline": 12.0, "proposed": 12.0, "improved": 12.0}
    mine = p.replace(**{"improved.feedback.kp": 30.0})
    assert mine.for_controller("improved").feedback.kp == 30.0
    assert mine.for_controller("baseline").feedback.kp == 10.0
    for text, msg in (("[own.nobody.feedback]\nkp_per_s = 1.0\n", "unknown controller"),
                      ("[own.proposed.drive]\nmax_slew_rpm_per_s = 1.0\n", "unknown section"),
                      ("[own.proposed.feedback]\nkp = 1.0\n", "kp")):
        f.write_text(text)
        with pytest.raises(ModelFileError, match=msg):
            load_controller_params(f)


@pytest.mark.parametrize("name", ["proposed", "improved"])
def test_no_pressure_mode_for_a_demand_at_rest(name):
    """Fig. 5 selects the mode from the demanded motion: a demand at rest has
    no discharge side, so a poppet that leaves a port open (here port B, the
    poppet seated at A) is no reason for pressure mode.  (Before: the demand
    side started as 'extending' and a step response began with a spurious
    pressure-mode cycle.)"""
    m = load_model()
    c = make_controller(name, m)
    c.reset(0.0)                                  # poppet at A: port B open
    s = Sensors(0.0, 0.0, 0.0, 0.5e6, 0.5e6, 0.0, 0.0)
    modes = {c.step(s, Demand(0.0), 1e-3).mode for _ in range(100)}
    assert modes == {0}
    # the first demanded motion that discharges through B does enter it
    d = Demand(-0.1, -0.2)                        # lowering theta: extending, B discharges
    assert any(c.step(s, d, 1e-3).mode == 1 for _ in range(20))


@pytest.mark.parametrize("name", ["proposed", "improved"])
def test_rest_hold_gives_a_feedback_reversal_its_pressure_mode(name):
    """``pressure_mode.rest_hold``: once the demand has been at rest that long,
    a reversal that only the feedback asks for (the standing robot's load
    reversal) gets a pressure-mode cycle; with 0 (the bench files) it is left
    to flow mode, as Fig. 5 has it.  Demand at rest at 0, the joint 0.05 rad
    above it (the feedback lowers theta: extending, port B discharges) and the
    poppet seated at A (port B open)."""
    m = load_model()
    s = Sensors(0.0, 0.0, 0.0, 0.5e6, 0.5e6, 0.05, 0.0)
    modes = {}
    for hold in (0.0, 0.05):
        p = load_controller_params().replace(**{"pressure_mode.rest_hold": hold})
        c = make_controller(name, m, p)
        c.reset(0.0)
        modes[hold] = [c.step(s, Demand(0.0), 1e-3).mode for _ in range(100)]
    assert set(modes[0.0]) == {0}
    first = modes[0.05].index(1)        # enters pressure mode once the hold has passed
    assert 49 <= first <= 51


def test_seat_allowance_less_the_drive_reaction_time():
    """Improved's seat anticipation, closed form: the pump flow beyond Q_in
    is at most slew x (time to the predicted seat - seat_reaction) x
    displacement, and none once the seat is nearer than the reaction time.
    Extending (B discharges): lift of B = stroke - y, closing speed = y'."""
    from hydrobiped.control import controllers as cc
    m = load_model()
    p = load_controller_params()
    for t_react in (0.0, 0.01, 0.04):
        q = p.replace(**{"improved.seat_reaction": t_react, "improved.seat_anticipation": 1.0})
        CP, _, _ = cc.controller_arrays(cc.KIND_IMPROVED, m, q.for_controller("improved"))
        CS = np.zeros(cc.NCS)
        lx = CP[cc.C_LX]
        y, yd = 0.25 * lx, 0.5 * lx / 0.1          # 0.75 of the stroke left, at 5 strokes/s
        CS[cc.S_YD] = yd
        t_seat = (lx - y) / yd                      # 0.15 s
        got = cc._seat_allowance(CP, CS, 1.0, y)
        want = max(0.0, t_seat - t_react) * CP[cc.C_SLEW] * CP[cc.C_DISP_RPM]
        assert got == pytest.approx(want, rel=1e-12)
        assert got > 0.0
        CS[cc.S_YD] = 0.5 * lx / 0.005              # seat 7.5 ms away
        assert (cc._seat_allowance(CP, CS, 1.0, y) == 0.0) == (t_react >= 0.0075)
