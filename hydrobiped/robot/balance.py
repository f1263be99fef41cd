"""The walk's stabiliser and its measurements, one compiled call per physics step.

:class:`Balance` holds the per-step reference signals of a walk (a
:class:`~hydrobiped.robot.references.WalkRefs`, precomputed at 1 kHz), the gains
(:class:`BalanceGains`) and the filter state (support-foot drift, filtered
ZMP, ZMP integral).  :meth:`Balance.step` runs :func:`balance_step`, which

1. measures: the support-relative DCM error (the pelvis roll / pitch from
   the free joint's quaternion, ZYX, are computed before it with numpy), the foot normal forces and the measured ZMP
   from MuJoCo's contacts (the previous step's constraint solution),
2. computes the ankle commands (see :mod:`hydrobiped.robot.walk`'s docstring) and
   writes the 12 servo set-points to ``d.ctrl``,
3. records the step's qpos, CoM, foot forces, ZMP and hip angles.

The arithmetic is the former per-step Python loop's, operation for operation
(the same IEEE double operations in the same order, the foot-force sums in
numpy's summation order), so a walk gives bit-identical trajectories.  One
exception: the measured ZMP ``sum f_i p_i / sum f_i`` is summed in contact
order where numpy's ``fn @ pos`` used BLAS (a different rounding, about
1e-16 relative); it is recorded and feeds only the ZMP integral, which the
shipped gains leave off (``zmp_ki = 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["BalanceGains", "Balance", "balance_step", "pelvis_roll_pitch"]


@dataclass(frozen=True)
class BalanceGains:
    """Gains of the stabiliser (see :mod:`hydrobiped.robot.walk`'s docstring);
    shipped values in ``models/robot.toml``, section ``[balance]``."""
    # body attitude (pelvis roll / pitch error and rate) -> stance ankles
    att_kp: float = 0.5      # rad ankle per rad pelvis tilt
    att_kd: float = 0.2      # rad ankle per rad/s pelvis rate
    # DCM (capture point) feedback: desired ZMP offset
    #   dp_d = (1 + dcm_k / omega) * (xi - xi_ref),  xi = c + c' / omega
    dcm_k: float = 2.0       # 1/s, DCM error decay rate
    zmp_max: float = 0.08    # m, limit of the desired ZMP offset
    # ZMP -> ankle: feed-forward angle per m of desired ZMP offset (about
    # m g / kp_ankle) plus an integral on the measured-ZMP error
    ank_ff: float = 0.15     # rad per m
    zmp_ki: float = 0.0      # rad/s per m of (desired - measured) ZMP offset
    zmp_leak: float = 0.3    # s, leak of the integral
    zmp_tau: float = 0.01    # s, low-pass of the measured ZMP
    int_max: float = 0.08    # rad, limit of the integral term
    # swing foot: cancel the body attitude error in the swing ankle
    swing_att: float = 1.0
    hip_roll_share: float = 0.0  # fraction of the roll correction on the hip roll
    fade_in: float = 0.5     # s
    # 1: the ankles' pitch attitude PD acts on each stance *leg's* attitude,
    # the pelvis pitch error minus that leg's hip-pitch deflection
    # (theta_hip - theta_hip_demand), so that the ankle loop does not close
    # through the compliance of a hydraulic hip; 0: the pelvis attitude
    ankle_leg_att: float = 0.0
    foot_relative: bool = True   # CoM error relative to the supporting feet
    drift_tau: float = 0.05      # s, low-pass of the support-foot drift


# gain vector GV of balance_step
(G_OMEGA, G_KDCM, G_ZMAX, G_AFF, G_AZ, G_KI, G_LEAK, G_IMAX, G_HRS, G_LEG, G_ATTP, G_ATTD,
 G_ADRIFT, G_DT, NG) = range(15)
# state vector SV: support drift (x, y), filtered ZMP offset (x, y), its valid flag, integrals
(S_DRX, S_DRY, S_ZFX, S_ZFY, S_ZFOK, S_IX, S_IY, NS) = range(8)
# index vector IV: servo actuators (12), the ankle pitch / roll and hip roll columns of the
# servo set-points (2 each), hip pitch qpos / qvel addresses (2 each), sole sites (2)
NSERVO = 12
(V_ACT, V_ANKP, V_ANKR, V_HIPR, V_HQ, V_HV, V_SOLE) = (0, 12, 14, 16, 18, 20, 22)
NV = 24


@njit(cache=True)
def _np_sum(a, n):
    """sum(a[:n]) in numpy's (pairwise) order, so the foot forces are numpy's
    to the bit."""
    return _pairwise(a, 0, n)


@njit(cache=True)
def _pairwise(a, i0, n):
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i0 + i]
        return res
    if n > 0:          # numpy splits n > 128 in halves (no foot has 128 contacts)
        r = np.empty(8)
        for j in range(8):
            r[j] = a[i0 + j]
        i = 8
        while i < n - (n % 8):
            for j in range(8):
                r[j] += a[i0 + i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += a[i0 + i]
            i += 1
        return res
    return 0.0


@njit(cache=True)
def _contacts(k, ncon, efc_adr, geom, cpos, efc_force, geom_side, fn, rec_f, rec_zmp):
    """Per-contact normal forces (pyramidal cone: 4 rows), per-foot sums, the
    measured ZMP (recorded when the feet carry > 1 N); returns the total."""
    f_side = np.zeros((2, ncon))
    n_side = np.zeros(2, np.int64)
    for i in range(ncon):
        a = efc_adr[i]
        fn[i] = ((efc_force[a] + efc_force[a + 1]) + efc_force[a + 2]) + efc_force[a + 3]
        gs = geom_side[max(geom[i, 0], geom[i, 1])]
        if gs >= 0:
            f_side[gs, n_side[gs]] = fn[i]
            n_side[gs] += 1
    f0 = _np_sum(f_side[0], n_side[0])
    f1 = _np_sum(f_side[1], n_side[1])
    rec_f[k, 0], rec_f[k, 1] = f0, f1
    ftot = f0 + f1
    if ftot > 1.0:
        zx = 0.0
        zy = 0.0
        for i in range(ncon):
            zx += fn[i] * cpos[i, 0]
            zy += fn[i] * cpos[i, 1]
        rec_zmp[k, 0], rec_zmp[k, 1] = zx / ftot, zy / ftot
    return ftot


def pelvis_roll_pitch(q) -> tuple[float, float]:
    """wxyz -> roll, pitch (rad), ZYX convention: Python floats and numpy's
    own arctan2 / arcsin (numpy's vectorised transcendental functions differ
    from libm's, which compiled code would call, in the last bit)."""
    return _roll_pitch(float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _roll_pitch(w: float, x: float, y: float, z: float) -> tuple[float, float]:
    roll = _arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = _arcsin(min(max(2 * (w * y - z * x), -1.0), 1.0))
    return float(roll), float(pitch)


_arctan2, _arcsin = np.arctan2, np.arcsin


@njit(cache=True)
def _dcm_offset(k, com, comv, site_xpos, wsup, foot, xi, fade, GV, SV, IV):
    """The desired ZMP offset (x, y) from the support-relative DCM error."""
    om = GV[G_OMEGA]
    if GV[G_ADRIFT] != 0.0:
        a = GV[G_ADRIFT]
        s0, s1 = IV[V_SOLE], IV[V_SOLE + 1]
        w0, w1 = wsup[k, 0], wsup[k, 1]
        drx = (w0 * (site_xpos[s0, 0] - foot[k, 0, 0])
               + w1 * (site_xpos[s1, 0] - foot[k, 1, 0]))
        dry = (w0 * (site_xpos[s0, 1] - foot[k, 0, 1])
               + w1 * (site_xpos[s1, 1] - foot[k, 1, 1]))
        SV[S_DRX] += a * (drx - SV[S_DRX])
        SV[S_DRY] += a * (dry - SV[S_DRY])
    exx = com[0] - SV[S_DRX] + comv[0] / om - xi[k, 0]
    exy = com[1] - SV[S_DRY] + comv[1] / om - xi[k, 1]
    w = fade[k]
    zmax, kd = GV[G_ZMAX], GV[G_KDCM]
    return min(max(kd * exx, -zmax), zmax) * w, min(max(kd * exy, -zmax), zmax) * w


@njit(cache=True)
def _zmp_integral(k, ftot, pdx, pdy, zmp_meas, zmp, support, GV, SV):
    """Low-passed measured ZMP offset and the (optional) leaky ZMP integral."""
    if ftot > 100.0 and not math.isnan(zmp_meas[k, 0]):
        ex = zmp_meas[k, 0] - zmp[k, 0]
        ey = zmp_meas[k, 1] - zmp[k, 1]
        if SV[S_ZFOK] != 0.0:
            SV[S_ZFX] += GV[G_AZ] * (ex - SV[S_ZFX])
            SV[S_ZFY] += GV[G_AZ] * (ey - SV[S_ZFY])
        else:
            SV[S_ZFX], SV[S_ZFY], SV[S_ZFOK] = ex, ey, 1.0
    leak = GV[G_LEAK]
    ki = GV[G_KI]
    if ki != 0.0 and ftot > 100.0 and (support[k, 0] or support[k, 1]):
        dt, imax = GV[G_DT], GV[G_IMAX]
        ix = SV[S_IX] + (dt * ki * (pdx - SV[S_ZFX]) - leak * SV[S_IX])
        iy = SV[S_IY] + (dt * ki * (pdy - SV[S_ZFY]) - leak * SV[S_IY])
        SV[S_IX], SV[S_IY] = min(max(ix, -imax), imax), min(max(iy, -imax), imax)
    else:
        SV[S_IX] -= leak * SV[S_IX]
        SV[S_IY] -= leak * SV[S_IY]


@njit(cache=True)
def balance_step(k, roll, pitch, qpos, qvel, ctrl, site_xpos, com, comv, ncon, efc_adr, geom,
                 cpos, efc_force, geom_side, GV, SV, IV, fn,
                 roll_ref, pitch_ref, xi, zmp, wsup, foot, fade, fb_w, sw_w, support, hip,
                 ctrl_ff, rec_f, zmp_meas, rec_ha, rec_q, rec_com):
    """Measurements, stabiliser and servo set-points of physics step ``k``
    (see the module docstring) with the pelvis ``roll`` and ``pitch`` (rad);
    the arguments from ``roll_ref`` on are the fields of a
    :class:`~hydrobiped.robot.references.StepArrays` (references, then records; a
    named tuple itself does not survive numba's cache)."""
    wx, wy = qvel[3], qvel[4]
    e_roll = roll - roll_ref[k]
    e_pitch = pitch - pitch_ref[k]
    pdx, pdy = _dcm_offset(k, com, comv, site_xpos, wsup, foot, xi, fade, GV, SV, IV)
    ftot = _contacts(k, ncon, efc_adr, geom, cpos, efc_force, geom_side, fn, rec_f, zmp_meas)
    _zmp_integral(k, ftot, pdx, pdy, zmp_meas, zmp, support, GV, SV)
    w = fade[k]
    gp, gd, aff, leg, hrs = GV[G_ATTP], GV[G_ATTD], GV[G_AFF], GV[G_LEG], GV[G_HRS]
    u_roll = (gp * e_roll + gd * wx) * w - aff * pdy - SV[S_IY]
    for i in range(NSERVO):
        ctrl[IV[V_ACT + i]] = ctrl_ff[k, i]
    for s in range(2):
        if leg != 0.0:     # per leg: pelvis attitude less the hip's deflection
            ep = e_pitch - leg * (qpos[IV[V_HQ + s]] - hip[k, s, 0])
            ev = wy - leg * (qvel[IV[V_HV + s]] - hip[k, s, 1])
        else:
            ep, ev = e_pitch, wy
        u_pitch = -(gp * ep + gd * ev) * w - aff * pdx - SV[S_IX]
        fw, sw = fb_w[k, s], sw_w[k, s] * w
        ap, ar = IV[V_ACT + IV[V_ANKP + s]], IV[V_ACT + IV[V_ANKR + s]]
        ctrl[ap] = ctrl_ff[k, IV[V_ANKP + s]] + (fw * u_pitch + sw * e_pitch)
        ctrl[ar] = ctrl_ff[k, IV[V_ANKR + s]] + (fw * u_roll * (1.0 - hrs) - sw * e_roll)
        if hrs != 0.0:
            ctrl[IV[V_ACT + IV[V_HIPR + s]]] = ctrl_ff[k, IV[V_HIPR + s]] + fw * u_roll * hrs
        rec_ha[k, s] = qpos[IV[V_HQ + s]]
    rec_q[k, :] = qpos
    rec_com[k, :] = com


class Balance:
    """The stabiliser of one walk: references and records ``R`` (a
    :class:`~hydrobiped.robot.references.StepArrays`), ``gains``, the model's index
    vector ``iv`` and foot map ``geom_side``; :meth:`step` once per physics step."""

    def __init__(self, R, gains: BalanceGains, omega: float, dt: float, iv: np.ndarray,
                 geom_side: np.ndarray, ncon_max: int):
        self.R, self.gains = R, gains
        self.GV = np.zeros(NG)
        g = gains
        self.GV[[G_OMEGA, G_KDCM, G_ZMAX, G_AFF, G_AZ, G_KI, G_LEAK, G_IMAX, G_HRS, G_LEG,
                 G_ATTP, G_ATTD, G_ADRIFT, G_DT]] = (
            omega, 1.0 + g.dcm_k / omega, g.zmp_max, g.ank_ff, dt / max(g.zmp_tau, dt),
            g.zmp_ki, dt / g.zmp_leak, g.int_max, g.hip_roll_share, g.ankle_leg_att, g.att_kp,
            g.att_kd, dt / max(g.drift_tau, dt) if g.foot_relative else 0.0, dt)
        self.SV = np.zeros(NS)
        self.IV = np.ascontiguousarray(iv, dtype=np.int64)
        self.geom_side = np.ascontiguousarray(geom_side, dtype=np.int64)
        self.fn = np.zeros(max(int(ncon_max), 1))

    def step(self, k: int, d) -> None:
        nc = d.ncon
        con = d.contact
        if nc > self.fn.size:
            self.fn = np.zeros(2 * nc)
            self._tail = (self.geom_side, self.GV, self.SV, self.IV, self.fn, *self.R)
        w, x, y, z = self._quat.tolist()
        roll, pitch = _roll_pitch(w, x, y, z)
        balance_step(k, roll, pitch, *self._state, nc, con.efc_address, con.geom, con.pos,
                     d.efc_force, *self._tail)

    def bind(self, d, pelvis_id: int) -> None:
        """Step with ``d``: its state views (stable across ``mj_step``) and
        the pelvis subtree CoM and velocity rows."""
        self.qpos, self.qvel, self.ctrl, self.site_xpos = d.qpos, d.qvel, d.ctrl, d.site_xpos
        self.com = d.subtree_com[pelvis_id]
        self.comv = d.subtree_linvel[pelvis_id]
        # the per-step call's arguments, bound once
        self._quat = self.qpos[3:7]
        self._state = (self.qpos, self.qvel, self.ctrl, self.site_xpos, self.com, self.comv)
        self._tail = (self.geom_side, self.GV, self.SV, self.IV, self.fn, *self.R)
