"""The one column map between run logs, bench traces and datasets
(runlog.COLUMNS), and the recorded cylinder force against statics."""
import math

import numpy as np
import pytest

from hydrobiped.hydraulics.openloop import TRACE_COLUMNS, simulate, static_state, trace_force
from hydrobiped.ident.dataset import OPTIONAL, REQUIRED, read_dataset, write_dataset
from hydrobiped.params import load_model
from hydrobiped.record.diagnosis import _measured_joint
from hydrobiped.runlog import COLUMNS, JointLog, columns_from_joint, columns_from_trace


def test_every_name_in_the_map_exists():
    fields = set(JointLog.__dataclass_fields__)
    for c in COLUMNS:
        assert c.name in REQUIRED + OPTIONAL or c.name == "pfcv_y_mm", c.name
        assert c.log in fields, c.log
        assert c.trace is None or c.trace in TRACE_COLUMNS, c.trace
    assert set(REQUIRED + OPTIONAL) - {"time_s"} <= {c.name for c in COLUMNS}


def test_joint_log_round_trips_through_a_dataset_file(tmp_path):
    rng = np.random.default_rng(3)
    n = 50
    j = JointLog.empty(n)
    j.p_a, j.p_b, j.p_cap, j.p_rod = (rng.uniform(0.1e6, 5e6, n) for _ in range(4))
    j.theta = j.theta_demand = rng.uniform(-0.3, 0.3, n)
    j.pump_speed = j.pump_speed_cmd = rng.uniform(-900, 900, n)
    j.valve_1a = j.valve_1b = np.ones(n)
    j.poppet_y = rng.uniform(0, 1e-3, n)
    t = np.arange(n) * 1e-3
    path = tmp_path / "d.csv"
    write_dataset(path, columns_from_joint(t, j), sidecar={"rig": "reference-bench"})
    ds = read_dataset(path, load_model())
    back = _measured_joint(ds, ds.inputs())
    for name in ("p_a", "p_b", "p_cap", "p_rod", "theta", "pump_speed", "pump_speed_cmd"):
        scale = max(1.0, float(np.max(np.abs(getattr(j, name)))))
        np.testing.assert_allclose(getattr(back, name), getattr(j, name), rtol=1e-6,
                                   atol=1e-9 * scale, err_msg=name)


@pytest.mark.parametrize("theta0_deg", [-20.0, 15.0])
def test_trace_force_holds_the_load_at_rest(theta0_deg):
    """Statics: at rest the cylinder's torque F dx/dtheta carries m g l sin(theta)."""
    from hydrobiped.hydraulics.linkage import geometry_array, kinematics
    m = load_model()
    th0 = math.radians(theta0_deg)
    t = np.arange(0.0, 0.05, 1e-3)
    u = np.column_stack([np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)])
    tr = simulate(m, t, u, static_state(m, th0))
    f = trace_force(m, tr)
    dxdth = kinematics(geometry_array(m.linkage), th0)[1]
    tau_g = m.load.mass * m.load.gravity * m.load.arm * math.sin(th0)
    np.testing.assert_allclose(f[0] * dxdth, tau_g, rtol=1e-6)
    cols = columns_from_trace(t, tr, u)
    assert "joint_demand_deg" not in cols
    np.testing.assert_array_equal(cols["p_cap_mpa"], tr.p_c * 1e-6)
