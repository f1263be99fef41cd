"""Hydraulic joints on any MuJoCo model: ``hydrobiped.attach``.

``hyd = attach(m, {"knee": HydraulicJoint(...)})`` (or ``attach(m)`` for the
joints the MJCF declares, see :mod:`hydrobiped.joints.mjcf`) installs one
process-wide ``mjcb_control`` callback that dispatches on the model, so
several models can carry hydraulic joints in one process (a callback that
was installed before keeps running, after the hydraulic step, for every
model: it may drive the model's other actuators); plain
``mujoco.mj_step(m, d)`` then steps them.  ``hyd.detach()`` (or leaving a
``with attach(...)`` block) removes the model and, when no model is left,
puts back the callback that was installed before.

Each ``mj_step`` of timestep h, per joint (:mod:`hydrobiped.joints.kernel`):
MuJoCo's joint angle and rate are the circuit's prescribed motion over the
step; sensors and controller run at the controller's period T (the circuit
file's ``integration.control_period``); the circuit advances over h; the
torque ``tau = sign F dx/dtheta_l`` at the end of the step is written to the
joint's motor as ``ctrl = tau / gear`` and MuJoCo applies it over the step.
If h = n T the controller runs n times per step (the circuit between them);
if T = k h it runs every k-th step and its command is held while the circuit
advances every step.  Other ratios are refused.  MuJoCo's ``ctrlrange`` (when
``ctrllimited``) still clips the torque: the log keeps what the cylinder
delivered (``tau``) and what was written (``ctrl``).

The callback runs from ``mj_forward`` too.  The circuit steps once per new
``d.time``: a call at the same time as the last one only rewrites the last
torque, so ``mj_forward`` between steps (a viewer, a user's check) does the
coming step's hydraulics early and changes no result.  Time going back
(``mj_resetData``) is refused until ``reset()``; one ``MjData`` per
attachment.  The RK4 integrator (callback at intermediate stages) is refused.

MuJoCo 4.0.1's Python bindings cannot compile a model while any Python
control callback is installed (``ValueError: ... Python exception raised``
from ``MjModel.from_xml_*``): compile every model before attaching.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import mujoco
import numpy as np

from hydrobiped.hydraulics.circuit import NACC, NZ
from hydrobiped.control.actuation import actuation_stats
from hydrobiped.control.controllers import NCOUT
from hydrobiped.joints.kernel import (F_CTL_DT, F_GEAR, F_HI, F_LO, F_MAXH, F_OFFSET, F_SIGN, F_SUB_DT,
                           F_TAU, I_ACT, I_DADR, I_HOLD, I_NCTL, I_QADR, LOG_COLUMNS, NJF,
                           NDEM, NJI, NLOG, NORMALS_PER_READ, NSQ, Q_AN, Q_AO, Q_AQ, Q_NN, Q_PN,
                           Q_PO, Q_PQ, step_joints)
from hydrobiped.joints.spec import AttachError, HydraulicJoint, ResolvedJoint, resolve
from hydrobiped.joints.mjcf import declared_joints
from hydrobiped.hydraulics.sensors import _BLOCK          # SensorModel's block of normals: the same stream

__all__ = ["attach", "Attachment", "HydraulicJoint", "AttachError", "LOG_COLUMNS"]

_ATTACHED: dict[int, "Attachment"] = {}
_PREVIOUS: list = []     # the callback found when the first model was attached


def _dispatch(m, d) -> None:
    att = _ATTACHED.get(m._address)
    if att is not None:
        att._control(m, d)
    if _PREVIOUS and _PREVIOUS[0] is not None:     # chained: it still runs, after ours
        _PREVIOUS[0](m, d)


def _schedule(h: float, period: float, where: str) -> tuple[int, int]:
    """(controller runs per physics step, physics steps per controller run)."""
    for n, k in ((round(h / period), 1), (1, round(period / h))):
        if n >= 1 and k >= 1 and math.isclose(h * k, period * n, rel_tol=1e-9):
            return n, k
    raise AttachError(f"{where}: timestep {h:g} s and control period {period:g} s: one "
                      f"must be a whole multiple of the other")


class Demands(dict):
    """``hyd.demand[name] =`` an angle (rad, MuJoCo's joint coordinate), a
    tuple (angle, rate, acceleration), or a function of time returning either."""

    def __init__(self, names):
        super().__init__()
        self._names = set(names)

    def __setitem__(self, name, value) -> None:
        if name not in self._names:
            raise KeyError(f"no hydraulic joint {name!r} (attached: {', '.join(sorted(self._names))})")
        if isinstance(value, (tuple, list)):
            if len(value) != 3:
                raise ValueError(f"demand for {name!r}: expected (angle, rate, acceleration)")
            value = (float(value[0]), float(value[1]), float(value[2]))
        elif not callable(value):
            value = float(value)
        super().__setitem__(name, value)


class Attachment:
    """The hydraulic joints of one model; see the module docstring."""

    def __init__(self, m: mujoco.MjModel, joints: list[ResolvedJoint], n_steps: int = 4096):
        self.m = m
        self.joints = joints
        self.names = [j.name for j in joints]
        self.demand = Demands(self.names)
        self._cap = max(int(n_steps), 16)
        if m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            raise AttachError(f"joint {self.names[0]!r}: the RK4 integrator calls the control "
                              f"callback at intermediate stages; use Euler or implicitfast")
        self.h = float(m.opt.timestep)
        self.sched = [_schedule(self.h, j.model.integration.control_period, f"joint {j.name!r}")
                      for j in joints]
        self.attached = False
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the start: circuits at rest (tank pressure, poppet on the
        port-A seat), controllers and noise streams restarted, logs emptied."""
        J = self.joints
        nj = len(J)
        self.JI = np.zeros((nj, NJI), dtype=np.int64)
        self.JF = np.zeros((nj, NJF))
        self.Z, self.U = np.zeros((nj, NZ)), np.zeros((nj, 3))
        self.ACC, self.OUT = np.zeros((nj, NACC)), np.zeros((nj, NCOUT))
        self.P = np.stack([j.circuit.P for j in J])
        ng = max(np.asarray(j.linkage.g).size for j in J)
        self.G = np.zeros((nj, ng))
        self.SQ = np.zeros((nj, NSQ))
        self.DEM = np.full((nj, NDEM), np.nan)
        for i, j in enumerate(J):
            self._fill_joint(i, j)
        self.CP = np.stack([j.controller.CP for j in J])
        self.CS = np.stack([j.controller.CS for j in J])
        self.CG = self.G.copy()
        self.PP = np.stack([j.controller.PP for j in J])
        self._init_noise()
        self.LOG = np.full((nj, self._cap, NLOG), np.nan)
        self.row = 0
        self.last_t = None
        self._data = None

    def _fill_joint(self, i: int, j: ResolvedJoint) -> None:
        n, k = self.sched[i]
        lo, hi = j.linkage.working_range
        self.JI[i, [I_QADR, I_DADR, I_ACT, I_NCTL, I_HOLD]] = j.qadr, j.dadr, j.act, n, k
        sp = j.spec
        self.JF[i, [F_OFFSET, F_SIGN, F_GEAR, F_LO, F_HI]] = sp.offset, sp.sign, j.gear, lo, hi
        self.JF[i, F_MAXH] = j.circuit.max_h
        self.JF[i, F_CTL_DT] = self.h / n if k == 1 else j.model.integration.control_period
        self.JF[i, F_SUB_DT] = self.h / n
        g = np.asarray(j.linkage.g, dtype=np.float64)
        self.G[i, :g.size] = g
        j.circuit.reset()
        j.controller.reset(0.0)
        j.sensors = type(j.sensors)(j.model, seed=sp.seed)
        s = j.sensors
        self.SQ[i, [Q_PN, Q_PO, Q_PQ, Q_AN, Q_AO, Q_AQ, Q_NN]] = (
            s.p_noise, s.p_off, s.p_q, s.a_noise, s.a_off, s.a_q, s.n_noise)

    def _init_noise(self) -> None:
        nj = len(self.joints)
        self._noisy = bool(np.any(self.SQ[:, [Q_PN, Q_AN, Q_NN]] > 0.0))
        need = NORMALS_PER_READ * int(self.JI[:, I_NCTL].max())
        self._need = need
        self.NB = np.zeros((nj, _BLOCK + need))
        self.NI = np.zeros(nj, dtype=np.int64)
        self._avail = np.zeros(nj, dtype=np.int64)

    def _refill_noise(self) -> None:
        """Keep at least one step's normals per joint, drawn in SensorModel's blocks."""
        for i, j in enumerate(self.joints):
            a, k = self._avail[i], self.NI[i]
            if a - k < self._need:
                rem = a - k
                self.NB[i, :rem] = self.NB[i, k:a]
                self.NB[i, rem:rem + _BLOCK] = j.sensors.rng.standard_normal(_BLOCK)
                self._avail[i], self.NI[i] = rem + _BLOCK, 0

    # --------------------------------------------------------------- stepping
    def _demands(self, t: float) -> None:
        dem = self.DEM
        for i, name in enumerate(self.names):
            v = self.demand.get(name)
            if v is None:
                continue
            if callable(v):
                dem[i, :3] = _evaluate(v, t, self.h)
            elif isinstance(v, tuple):
                dem[i, :3] = v
            else:
                dem[i, 0], dem[i, 1], dem[i, 2] = v, 0.0, 0.0

    def _control(self, m, d) -> None:
        t = d.time
        if self.last_t is not None:
            if d._address != self._data:
                raise AttachError(f"joint {self.names[0]!r}: stepped with a second MjData; "
                                  f"call reset() before switching data")
            if t == self.last_t:
                d.ctrl[self.JI[:, I_ACT]] = self.JF[:, F_TAU] / self.JF[:, F_GEAR]
                return
            if t < self.last_t:
                raise AttachError(f"joint {self.names[0]!r}: time went back from "
                                  f"{self.last_t:g} to {t:g} s; call reset() after mj_resetData")
        else:
            self._data = d._address
            unset = np.isnan(self.DEM[:, 0])     # no demand yet: hold the starting pose
            self.DEM[unset, 0] = d.qpos[self.JI[unset, I_QADR]]
            self.DEM[unset, 1:] = 0.0
        self._demands(t)
        if self.row >= self.LOG.shape[1]:
            self.LOG = np.concatenate([self.LOG, np.full(self.LOG.shape, np.nan)], axis=1)
        if self._noisy:
            self._refill_noise()
        bad = step_joints(d.qpos, d.qvel, d.ctrl, t, self.JI, self.JF, self.DEM, self.Z,
                          self.U, self.ACC, self.P, self.G, self.CP, self.CS, self.CG, self.PP,
                          self.SQ, self.NB, self.NI, self.OUT, self.LOG, self.row)
        if bad:
            raise self._range_error(bad - 1, d, t)
        self.row += 1
        self.last_t = t

    def _range_error(self, i: int, d, t: float) -> AttachError:
        return self._range_error_at(i, float(d.qpos[self.joints[i].qadr]), t)

    def _range_error_at(self, i: int, q: float, t: float) -> AttachError:
        j = self.joints[i]
        lo, hi = j.linkage.working_range
        qa, qb = sorted(j.spec.offset + j.spec.sign * v for v in (lo, hi))
        return AttachError(f"joint {j.name!r}: angle {math.degrees(q):.2f} deg at t = {t:.4f} s "
                           f"is outside the {j.linkage.label}'s working range "
                           f"{math.degrees(qa):.2f}..{math.degrees(qb):.2f} deg")

    # ------------------------------------------------------------------- logs
    def log(self, name: str) -> dict[str, np.ndarray]:
        """Everything logged for joint ``name``, one row per physics step (at
        its end): ``t`` s; ``p_a, p_b, p_cap, p_rod`` Pa; ``y`` (poppet) and
        ``y_pred`` (the controller's prediction) m; ``mode`` (0 flow, 1
        pressure); ``n_cmd``, ``n`` rpm; ``u1a, u1b`` valve openings; ``x`` m;
        ``dxdtheta`` m/rad (linkage); ``force`` N; ``theta_d`` and ``theta``
        rad (MuJoCo's joint coordinate; ``theta`` as the circuit moved it
        over the step); ``tau`` N m (joint torque); ``ctrl`` (written)."""
        if name not in self.names:
            raise KeyError(f"no hydraulic joint {name!r} (attached: {', '.join(self.names)})")
        L = self.LOG[self.names.index(name), :self.row]
        return {c: L[:, k].copy() for k, c in enumerate(LOG_COLUMNS)}

    def actuation(self, name: str, window: tuple[float, float]) -> dict:
        """What joint ``name`` asked of its drive over ``window`` (s), the
        bench's five figures (:func:`hydrobiped.control.actuation.actuation_stats`):
        pump reversals and completed PFCV switches per demand reversal, the
        pressure-mode fraction, the fraction at the speed limit, the largest
        command slew (rpm/s)."""
        L = self.log(name)
        j = self.joints[self.names.index(name)]
        rows = SimpleNamespace(pump_speed_cmd=L["n_cmd"], theta_demand=L["theta_d"],
                               poppet_y=L["y"], mode=L["mode"])
        return actuation_stats(L["t"], rows, window, j.model.pfcv.stroke,
                               j.controller.model.pump.speed_limit)

    # ------------------------------------------------------------- lifecycle
    def detach(self) -> None:
        """Stop stepping this model's joints; with no model left, put back the
        callback found before the first attach (unless someone replaced ours)."""
        if not self.attached:
            return
        _ATTACHED.pop(self.m._address, None)
        self.attached = False
        if not _ATTACHED and _PREVIOUS:
            prev = _PREVIOUS.pop()
            if mujoco.get_mjcb_control() is _dispatch:
                mujoco.set_mjcb_control(prev)

    def __enter__(self) -> "Attachment":
        return self

    def __exit__(self, *exc) -> None:
        self.detach()


def _evaluate(f, t: float, h: float):
    """(angle, rate, acceleration) of a demand function at t; an angle-only
    function gets its rate and acceleration by central differences over h."""
    v = f(t)
    if isinstance(v, (tuple, list)):
        return float(v[0]), float(v[1]), float(v[2]) if len(v) > 2 else 0.0
    a, b = f(t - h), f(t + h)
    return float(v), (b - a) / (2.0 * h), (b - 2.0 * v + a) / (h * h)


def attach(m: mujoco.MjModel, joints: dict[str, HydraulicJoint] | None = None,
           n_steps: int = 4096) -> Attachment:
    """Attach hydraulic joints to ``m`` and install the ``mjcb_control``
    dispatcher; ``joints=None`` reads the MJCF's ``hydrobiped:<joint>``
    declarations.  ``n_steps`` preallocates the logs (they grow as needed)."""
    if joints is None:
        joints = declared_joints(m)
        if not joints:
            raise AttachError("the model declares no hydraulic joints (custom text "
                              "'hydrobiped:<joint>') and none were given")
    if m._address in _ATTACHED:
        raise AttachError(f"joint {next(iter(joints))!r}: the model already has hydraulic "
                          f"joints attached; detach() them first")
    att = Attachment(m, [resolve(m, name, spec) for name, spec in joints.items()], n_steps)
    if not _ATTACHED:
        cur = mujoco.get_mjcb_control()
        _PREVIOUS[:] = [None if cur is _dispatch else cur]
        mujoco.set_mjcb_control(_dispatch)
    _ATTACHED[m._address] = att
    att.attached = True
    return att
