"""A diagnosis as a recording: measured, nominal and extended model side by side."""

from __future__ import annotations

import json

import numpy as np

from hydrobiped.record.recording import record_run
from hydrobiped.runlog import COLUMNS, JointLog, RunLog


# ---------------------------------------------------------------- diagnosis
def _measured_joint(ds, u: np.ndarray) -> JointLog:
    """A dataset's measured signals as a joint log, SI (through the one column
    map, ``runlog.COLUMNS``); what the data do not hold is nan."""
    j = JointLog.empty(ds.t.size)
    for c in COLUMNS:
        if c.log is not None and c.name in ds.columns:
            setattr(j, c.log, ds.columns[c.name] / c.scale)
    j.pump_speed_cmd, j.valve_1a, j.valve_1b = u[:, 0].copy(), u[:, 1].copy(), u[:, 2].copy()
    j.theta_demand = j.theta            # a dataset's demand is what it measured
    j.poppet_y = np.full(ds.t.size, np.nan)   # not a measured signal of the bench
    return j


def record_diagnosis(path, ds, diagnosis, nominal_model, *, pose_rate_hz: float = 50.0) -> dict:
    """Record a diagnosis: the measured channels and the nominal and extended
    models' replays of the same inputs, as three "joints" of one bench log
    (``measured``, ``nominal``, ``extended``).  For ``nominal`` and
    ``extended`` the joint "demand" is the *measured* angle, so their joint
    error is the model's residual and ``review`` reports it.  The diagnosis
    JSON is kept in ``meta/text/diagnosis``."""
    from hydrobiped import __version__
    from hydrobiped.hydraulics.openloop import trace_force
    from hydrobiped.ident.replay import replay

    t = np.asarray(ds.t, dtype=np.float64) - float(ds.t[0])
    n = t.size
    nan = np.full(n, np.nan)

    u = ds.inputs()
    measured = _measured_joint(ds, u)
    joints = {"measured": measured}
    for name, model in (("nominal", nominal_model), ("extended", diagnosis.model)):
        tr = replay(ds, model)
        joints[name] = JointLog(
            p_a=tr.p_a, p_b=tr.p_b, p_cap=tr.p_c, p_rod=tr.p_r, poppet_y=tr.y,
            poppet_y_pred=nan.copy(), mode=np.zeros(n, dtype=np.int8),
            pump_speed_cmd=u[:, 0].copy(), pump_speed=tr.n, valve_1a=u[:, 1].copy(),
            valve_1b=u[:, 2].copy(), x=tr.x, force=trace_force(model, tr),
            theta_demand=measured.theta if ds.has("joint_deg") else tr.theta.copy(),
            theta=tr.theta)
    report = diagnosis.as_json()
    meta = {"command": "diagnose", "dataset": str(ds.path), "cause": report.get("cause"),
            "package_version": __version__, "model": nominal_model.source,
            "diagnosis": json.dumps(report, indent=2, default=float)}
    split = float(getattr(diagnosis, "split_time", 0.0) or 0.0)
    log = RunLog(kind="bench", t=t, joints=joints, window=(split, float(t[-1])),
                 meta=meta, summary={"cause": report.get("cause"),
                                     "gain": report.get("gain")})
    return record_run(log, path, pose_rate_hz=pose_rate_hz)
