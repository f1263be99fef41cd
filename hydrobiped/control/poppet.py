"""PFCV poppet predictor (paper eq. 6) for controllers.

A controller cannot measure the poppet; it integrates the poppet's equation
of motion, m y'' + B_f y' = (p_B - p_A) A_p - friction (Karnopp stick-slip,
inelastic stops), driven by the *measured* pump port pressures.  The physics
is the plant's own kernel :func:`hydrobiped.hydraulics.circuit._poppet` (not a fork),
called with the controller's own packed parameter array, so the predictor's
mass, friction, ball area and stroke can differ from the plant's.

Sub-stepping: the measured pressures are held over the control period
(zero-order hold, they are the only information there is) and the kernel is
sub-stepped at ``substep`` (default 20 us, the plant's sub-step), so a 1 ms
control step costs 50 kernel calls inside one compiled loop (about 1 us).

:func:`port_flows` gives the predicted flow from each pump port to tank
through the PFCV (orifice law with the predicted lifts), which the improved
controller feeds forward.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hydrobiped.hydraulics.circuit import K_POPPET_STROKE, K_POPPET_CD, K_VALVE_DP_CRITICAL, K_OIL_DENSITY, _poppet, pack, pfcv_area
from hydrobiped.hydraulics.laws import orifice_flow
from hydrobiped.params import Model

__all__ = ["PoppetPredictor", "predict", "port_flows"]


@njit(cache=True)
def predict(P, y, yd, pa, pb, dt, h):
    """Advance the poppet (y, yd) by dt with pressures held; returns (y, yd)."""
    nsub = int(math.ceil(dt / h - 1e-9))
    if nsub < 1:
        nsub = 1
    hh = dt / nsub
    for _ in range(nsub):
        y, yd = _poppet(P, y, yd, pa, pb, hh)
    return y, yd


@njit(cache=True)
def port_flows(P, y, pa, pb):
    """Predicted PFCV flows (m^3/s) node A -> tank and node B -> tank."""
    rho, dpcr, cd = P[K_OIL_DENSITY], P[K_VALVE_DP_CRITICAL], P[K_POPPET_CD]
    qa = orifice_flow(cd * pfcv_area(P, y), pa, rho, dpcr)
    qb = orifice_flow(cd * pfcv_area(P, P[K_POPPET_STROKE] - y), pb, rho, dpcr)
    return qa, qb


class PoppetPredictor:
    """Internal PFCV model of a controller.

    ``PoppetPredictor(model, substep=2e-5, state=None)``; ``reset(y)``;
    ``step(p_a, p_b, dt) -> y``; ``flows(p_a, p_b) -> (q_a, q_b)``.
    ``state``: an optional 2-element float array holding (y, yd) (a view
    into a controller's kernel state, so that the compiled controller and
    this object share one poppet state).
    """

    def __init__(self, model: Model, substep: float = 2e-5, state=None):
        self.P = pack(model)
        self.lx = model.pfcv.stroke
        self.h = substep
        self._s = np.zeros(2) if state is None else state

    @property
    def y(self) -> float:
        return float(self._s[0])

    @y.setter
    def y(self, v: float) -> None:
        self._s[0] = v

    @property
    def yd(self) -> float:
        return float(self._s[1])

    @yd.setter
    def yd(self, v: float) -> None:
        self._s[1] = v

    def reset(self, y: float = 0.0, yd: float = 0.0) -> None:
        self._s[0] = min(max(y, 0.0), self.lx)
        self._s[1] = yd

    def step(self, p_a: float, p_b: float, dt: float) -> float:
        s = self._s
        s[0], s[1] = predict(self.P, s[0], s[1], p_a, p_b, dt, self.h)
        return float(s[0])

    def flows(self, p_a: float, p_b: float) -> tuple[float, float]:
        return port_flows(self.P, self._s[0], p_a, p_b)
