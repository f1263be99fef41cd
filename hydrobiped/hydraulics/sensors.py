"""What a controller sees of the bench: sensor signals, never plant state.

Bench sensors (docs/model.md): pressures at nodes A, B, C, R, the joint angle and the pump
speed.  :class:`SensorModel` turns the plant state vector ``z`` into a
:class:`Sensors` record with the imperfections of the model file's
``[sensors]`` section (white Gaussian noise from a seeded numpy Generator, a
constant offset, then quantisation to a step).  The poppet position and
velocity (``z[Z_Y]``, ``z[Z_YD]``) and the joint rate are deliberately not
copied: a controller can only predict the poppet.

Per-step cost: the noise is drawn in blocks of 4096 normals, so a read is a
handful of Python float operations (about 2 us).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hydrobiped.hydraulics.circuit import Z_N, Z_PA, Z_PB, Z_PC, Z_PR, Z_TH
from hydrobiped.params import Model

__all__ = ["Sensors", "SensorModel"]

_BLOCK = 4096


@dataclass(slots=True)
class Sensors:
    """One sample of the bench sensors, SI (Pa gauge, rad, rpm; t in s)."""
    t: float
    p_a: float
    p_b: float
    p_cap: float
    p_rod: float
    theta: float
    n: float


def _quant(v: float, q: float) -> float:
    return q * math.floor(v / q + 0.5) if q > 0.0 else v


class SensorModel:
    """Reads the plant state through the ``[sensors]`` imperfections.

    ``SensorModel(model, seed)``; ``read(t, z) -> Sensors``.  The same seed
    gives the same noise sequence.
    """

    def __init__(self, model: Model, seed: int | None = 0):
        s = model.sensors
        self.p_noise, self.p_off, self.p_q = s.pressure_noise, s.pressure_offset, s.pressure_quantum
        self.a_noise, self.a_off, self.a_q = s.angle_noise, s.angle_offset, s.angle_quantum
        self.n_noise = s.speed_noise
        self.noisy = self.p_noise > 0.0 or self.a_noise > 0.0 or self.n_noise > 0.0
        self.rng = np.random.default_rng(seed)
        self._buf: list[float] = []
        self._i = 0

    def _normal(self) -> float:
        if self._i >= len(self._buf):
            self._buf = self.rng.standard_normal(_BLOCK).tolist()
            self._i = 0
        v = self._buf[self._i]
        self._i += 1
        return v

    def _p(self, p: float) -> float:
        if self.p_noise > 0.0:
            p += self.p_noise * self._normal()
        return _quant(p + self.p_off, self.p_q)

    def read(self, t: float, z) -> Sensors:
        th = float(z[Z_TH])
        if self.a_noise > 0.0:
            th += self.a_noise * self._normal()
        th = _quant(th + self.a_off, self.a_q)
        n = float(z[Z_N])
        if self.n_noise > 0.0:
            n += self.n_noise * self._normal()
        return Sensors(t, self._p(float(z[Z_PA])), self._p(float(z[Z_PB])),
                       self._p(float(z[Z_PC])), self._p(float(z[Z_PR])), th, n)
