"""Compiled physics step of every hydraulic joint attached to one MuJoCo model.

One call per ``mj_step`` (from the ``mjcb_control`` callback) steps all the
model's hydraulic joints: for each joint it reads MuJoCo's joint angle and
rate, maps them to the linkage angle, runs the sensors and the controller
(:func:`hydrobiped.control.controllers.control_step`) at the controller's period,
advances the circuit (:func:`hydrobiped.hydraulics.circuit.advance`, prescribed motion)
over the physics step and writes ``ctrl = sign * F * dx/dtheta / gear`` into
the joint's actuator.  The arithmetic of the plant and the controller is
theirs: this kernel only wires them to MuJoCo's arrays.

Per joint the arrays are rows of 2-D arrays (``Z[j]`` the circuit state,
``P[j]`` its packed parameters, ``G[j]`` the packed linkage, ``CP[j]`` /
``CS[j]`` / ``CG[j]`` / ``PP[j]`` the controller's), so several joints cost
one call.

Integrator.  :func:`~hydrobiped.hydraulics.circuit.advance` takes the
scheme from the joint's packed circuit (``P[j]``, the model's
``[integration]`` keys): ``implicit_substep_s = 0`` (the default) the
explicit scheme with sub-steps of at most ``max_substep_s`` (``JF[j,
F_MAXH]``; 25 us: 40 per 1 ms), ``> 0`` the implicit TR-BDF2 scheme with
sub-steps of at most that (more where a poppet event or the pressure floor
cuts one; docs/circuit.md, Integrators).  :func:`with_hip_integrator` sets
both from a choice written ``explicit:N`` / ``implicit:M`` (N or M sub-steps
per control period), for a hip circuit file's model or any joint's; the
walk's default stays the model file's (explicit, 40).

Sensors: the model file's imperfections in :class:`~hydrobiped.hydraulics.sensors.SensorModel`'s
order (angle noise, speed noise, the four pressures; each noise, then the
offset, then the quantum), drawing normals from a per-joint buffer that the
caller fills from the same generator in the same blocks, so a seeded run
reads exactly what ``SensorModel.read`` would.
"""

from __future__ import annotations

import math

from numba import njit

from hydrobiped.hydraulics.circuit import (MECH_PRESCRIBED, Z_N, Z_OM, Z_PA, Z_PB, Z_PC, Z_PR, Z_TH, Z_Y, advance,
                      cylinder_force)
from hydrobiped.control.controllers import control_step
from hydrobiped.hydraulics.linkage import kinematics

# integer joint table JI[j]: MuJoCo addresses and the control schedule
(I_QADR, I_DADR, I_ACT, I_NCTL, I_HOLD, I_COUNT, NJI) = range(7)
# float joint table JF[j]
(F_OFFSET, F_SIGN, F_GEAR, F_LO, F_HI, F_MAXH, F_CTL_DT, F_SUB_DT, F_TAU, NJF) = range(10)
# demand table DEM[j]: angle, rate, acceleration, torque feed-forward (joint coordinates)
NDEM = 4
# sensor table SQ[j]: noise (sd), offset, quantum for pressure and angle; speed noise
(Q_PN, Q_PO, Q_PQ, Q_AN, Q_AO, Q_AQ, Q_NN, NSQ) = range(8)
NORMALS_PER_READ = 6

INTEGRATOR_SCHEMES = ("explicit", "implicit")


def parse_integrator(text: str) -> tuple[str, int]:
    """``"explicit:40"`` -> ("explicit", 40); ``"implicit"`` -> ("implicit", 1);
    ``"explicit"`` -> ("explicit", 40).  ValueError on anything else."""
    scheme, _, n = str(text).partition(":")
    if scheme not in INTEGRATOR_SCHEMES:
        raise ValueError(f"integrator {text!r}: the scheme is one of "
                         f"{', '.join(INTEGRATOR_SCHEMES)} (written SCHEME:SUBSTEPS)")
    if not n:
        return scheme, 40 if scheme == "explicit" else 1
    if not n.isdigit() or not 1 <= int(n) <= 100000:
        raise ValueError(f"integrator {text!r}: SUBSTEPS must be an integer 1..100000")
    if scheme == "explicit" and int(n) < 10:
        raise ValueError(f"integrator {text!r}: the explicit scheme takes >= 10 sub-steps "
                         f"(integration.max_substep <= 0.1 ms; stable from about 28)")
    return scheme, int(n)


def with_hip_integrator(model, choice):
    """``model`` (a :class:`~hydrobiped.params.Model`) whose circuit advances
    with ``choice`` (``"explicit:N"``, ``"implicit:M"`` or a (scheme, count)
    pair): N equal explicit sub-steps, or implicit sub-steps of at most 1/M
    of the control period (``integration.control_period``, the hips' 1 ms
    physics step).  ``explicit:40`` is the shipped model's own setting."""
    scheme, n = parse_integrator(choice) if isinstance(choice, str) else choice
    h = model.integration.control_period / n
    if scheme == "explicit":
        return model.replace(**{"integration.implicit_substep": 0.0,
                                "integration.max_substep": h})
    return model.replace(**{"integration.implicit_substep": h})


LOG_COLUMNS = ("t", "p_a", "p_b", "p_cap", "p_rod", "y", "y_pred", "mode", "n_cmd", "n",
               "u1a", "u1b", "x", "dxdtheta", "force", "theta_d", "theta", "tau", "ctrl")
NLOG = len(LOG_COLUMNS)


@njit(cache=True)
def _quant(v, q):
    # the sensor model's quantiser (sensors._quant), compiled
    return q * math.floor(v / q + 0.5) if q > 0.0 else v


@njit(cache=True)
def _noise(sq_noise, NB, NI, j):
    if sq_noise > 0.0:
        v = sq_noise * NB[j, NI[j]]
        NI[j] += 1
        return v
    return 0.0


@njit(cache=True)
def _control(j, SQ, NB, NI, Z, CP, CS, CG, PP, th_d, om_d, al_d, tau_ff, dt, out):
    """Sensors, then one controller period of joint ``j``; fills ``out``."""
    s, z = SQ[j], Z[j]
    th = _quant(z[Z_TH] + _noise(s[Q_AN], NB, NI, j) + s[Q_AO], s[Q_AQ])
    _noise(s[Q_NN], NB, NI, j)         # the pump speed reading (not used by the controllers)
    pa = _quant(z[Z_PA] + _noise(s[Q_PN], NB, NI, j) + s[Q_PO], s[Q_PQ])
    pb = _quant(z[Z_PB] + _noise(s[Q_PN], NB, NI, j) + s[Q_PO], s[Q_PQ])
    pc = _quant(z[Z_PC] + _noise(s[Q_PN], NB, NI, j) + s[Q_PO], s[Q_PQ])
    pr = _quant(z[Z_PR] + _noise(s[Q_PN], NB, NI, j) + s[Q_PO], s[Q_PQ])
    control_step(CP[j], CS[j], CG[j], PP[j], pa, pb, pc, pr, th, th_d, om_d, al_d, tau_ff, dt, out)


@njit(cache=True)
def _log_row(r, t, z, out, x, dxdth, force, th_d, q_end, tau, ctrl):
    r[0] = t
    r[1], r[2], r[3], r[4], r[5] = z[Z_PA], z[Z_PB], z[Z_PC], z[Z_PR], z[Z_Y]
    r[6], r[7], r[8], r[9] = out[4], out[3], out[0], z[Z_N]
    r[10], r[11], r[12], r[13], r[14] = out[1], out[2], x, dxdth, force
    r[15], r[16], r[17], r[18] = th_d, q_end, tau, ctrl


@njit(cache=True)
def step_joint(j, q, qd, t, JI, JF, DEM, Z, U, ACC, P, G, CP, CS, CG, PP, SQ, NB, NI, OUT, LOG,
               row):
    """One physics step of joint ``j`` from MuJoCo's joint angle ``q`` and
    rate ``qd`` (checked against the working range by the caller); returns
    the joint torque (also in ``JF[j, F_TAU]``) and logs row ``row``.
    ``DEM[j]`` = demanded joint angle, rate, acceleration and a torque
    feed-forward (MuJoCo's coordinates: rad, rad/s, rad/s^2, N m)."""
    ji, jf, z, u, out = JI[j], JF[j], Z[j], U[j], OUT[j]
    off, sg = jf[F_OFFSET], jf[F_SIGN]
    z[Z_TH] = sg * (q - off)
    z[Z_OM] = sg * qd
    th_d, om_d, al_d = sg * (DEM[j, 0] - off), sg * DEM[j, 1], sg * DEM[j, 2]
    tau_ff = sg * DEM[j, 3]
    for _ in range(ji[I_NCTL]):
        if ji[I_COUNT] == 0:
            _control(j, SQ, NB, NI, Z, CP, CS, CG, PP, th_d, om_d, al_d, tau_ff, jf[F_CTL_DT],
                     out)
            u[0], u[1], u[2] = out[0], out[1], out[2]
        ji[I_COUNT] = (ji[I_COUNT] + 1) % ji[I_HOLD]
        advance(z, u, u, P[j], G[j], jf[F_SUB_DT], jf[F_MAXH], MECH_PRESCRIBED, ACC[j])
    x, dxdth, _, _, _, _, _ = kinematics(G[j], z[Z_TH])
    force = cylinder_force(P[j], x, dxdth * z[Z_OM], z[Z_PC], z[Z_PR])
    tau = sg * force * dxdth
    jf[F_TAU] = tau
    _log_row(LOG[j, row], t + jf[F_SUB_DT] * ji[I_NCTL], z, out, x, dxdth, force,
             DEM[j, 0], off + sg * z[Z_TH], tau, tau / jf[F_GEAR])
    return tau


@njit(cache=True)
def in_range(j, q, JF):
    """Whether MuJoCo angle ``q`` is inside joint ``j``'s linkage working range."""
    th = JF[j, F_SIGN] * (q - JF[j, F_OFFSET])
    return JF[j, F_LO] <= th <= JF[j, F_HI]


@njit(cache=True)
def step_joints(qpos, qvel, ctrl, t, JI, JF, DEM, Z, U, ACC, P, G, CP, CS, CG, PP, SQ, NB, NI,
                OUT, LOG, row):
    """One physics step (``JF[:, F_SUB_DT] * JI[:, I_NCTL]`` seconds) of every
    joint (:func:`step_joint`), torques written to ``ctrl`` as ``tau / gear``.
    Returns 0, or j + 1 for the first joint found outside its linkage's
    working range (then no joint is stepped)."""
    for j in range(JI.shape[0]):
        if not in_range(j, qpos[JI[j, I_QADR]], JF):
            return j + 1
    for j in range(JI.shape[0]):
        tau = step_joint(j, qpos[JI[j, I_QADR]], qvel[JI[j, I_DADR]], t, JI, JF, DEM, Z, U, ACC,
                         P, G, CP, CS, CG, PP, SQ, NB, NI, OUT, LOG, row)
        ctrl[JI[j, I_ACT]] = tau / JF[j, F_GEAR]
    return 0


@njit(cache=True)
def step_joints_fed(qpos, qvel, ctrl, t, demand, JI, JF, DEM, Z, U, ACC, P, G, CP, CS, CG, PP,
                    SQ, NB, NI, OUT, LOG, row, AVAIL, need):
    """:func:`step_joints` with the demands ``demand`` (copied into ``DEM``)
    and the noise buffer's check in the same call (a caller stepping every
    physics step saves the Python work): returns -1, stepping nothing, when
    a joint has fewer than ``need`` normals left (``AVAIL[j] - NI[j]``; the
    caller refills and calls again; ``need = 0``: noise-free joints), else
    what :func:`step_joints` returns."""
    for j in range(JI.shape[0]):
        if AVAIL[j] - NI[j] < need:
            return -1
    DEM[:, :] = demand
    return step_joints(qpos, qvel, ctrl, t, JI, JF, DEM, Z, U, ACC, P, G, CP, CS, CG, PP, SQ, NB,
                       NI, OUT, LOG, row)
