"""Accuracy of the hips' circuit integrators on a walk's own hip motion (issue 16).

A walk (default hips: explicit, 40 sub-steps per 1 ms) is run once and the
left hip's prescribed motion is logged every physics step: MuJoCo's hip
angle and rate at the step start (what the hip kernel reads) and the walk's
demand row (angle, rate, acceleration, torque feed-forward).  One hip circuit
is then driven by that motion, under its controller (same seed: the same
sensor noise), once per integrator choice (``explicit:N`` / ``implicit:M``,
:func:`hydrobiped.joints.kernel.with_hip_integrator`), and compared with a
fine reference, the explicit scheme with 10x the sub-steps (``explicit:400``,
2.5 us; the circuit's convergence check), over the whole run:

* pressures: RMS over the four node pressures of (choice - reference), as a
  fraction of the reference's peak pressure; also the maximum;
* cylinder force: RMS of the difference / peak force;
* poppet position: RMS of the difference / the PFCV stroke.

The reference is checked itself against the implicit scheme at 20 sub-steps
(``implicit:20``, 50 us; a different scheme converging to the same answer).
The motion is fixed (prescribed); the controller closes its loop on each
circuit's own pressures, so a choice's deviation includes what the
controller made of it.  The log also counts the reference's PFCV switches
(the poppet crossing mid-stroke), so the run is known to exercise them,
and each choice's circuit sub-steps per physics step (a replay of its own
commands, :func:`substeps_per_step`).

    python scripts/hip_integrator_accuracy.py [--steps 6] [--choices explicit:40 implicit:1 ...] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from hydrobiped.joints.kernel import with_hip_integrator
from hydrobiped.robot import walk
from hydrobiped.params import load_model
from hydrobiped.robot.hydraulic_hip import HydraulicHips, robot_hip_model_path

REFERENCE = "explicit:400"
CROSS_CHECK = "implicit:20"
DEFAULT_CHOICES = ("explicit:40", "explicit:30", "implicit:1", "implicit:2", "implicit:4")
PRESSURES = ("p_a", "p_b", "p_cap", "p_rod")


class _Capture(HydraulicHips):
    """The walk's hips, logging the left hip's input every physics step (a
    subclass overriding ``torque`` gets the walk's per-hip protocol, the same
    arithmetic as the batched step)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.rows = []

    def torque(self, side, t, theta, omega, theta_demand, omega_demand, dt,
               alpha_demand=0.0, torque_ff=0.0):
        if side == "left":
            self.rows.append((t, theta, omega, theta_demand, omega_demand, alpha_demand,
                              torque_ff))
        return super().torque(side, t, theta, omega, theta_demand, omega_demand, dt,
                              alpha_demand, torque_ff)


def logged_motion(steps: int = 6, controller: str = "proposed", seed: int = 0) -> np.ndarray:
    """(n, 7) rows t, q, qd, demand angle, rate, acceleration, torque ff of
    the left hip in a walk of ``steps`` steps with the default hips."""
    hips = _Capture(controller, seed=seed)
    res = walk.run_walk(steps=steps, hip_actuator=hips, seed=seed)
    if res.fell:
        raise RuntimeError(f"the capture walk fell at {res.fall_time_s} s")
    return np.asarray(hips.rows)


def drive(motion: np.ndarray, choice: str, controller: str = "proposed",
          seed: int = 0) -> dict:
    """Drive one hip circuit (the left hip: sensor seed 2 seed) by ``motion``
    with the integrator ``choice``; its kernel log (LOG_COLUMNS) and the wall
    time per step."""
    model = with_hip_integrator(load_model(robot_hip_model_path()), choice)
    hips = HydraulicHips(controller, model=model, seed=seed, n_steps=len(motion))
    dt = walk.DT                      # the physics step the hips were bound with
    torque = hips.torque
    t0 = time.perf_counter()
    for t, q, qd, th_d, om_d, al_d, ff in motion:
        torque("left", t, q, qd, th_d, om_d, dt, al_d, ff)
    wall = time.perf_counter() - t0
    out = hips.raw_log("left")
    out["us_per_step"] = wall / len(motion) * 1e6
    out["stroke"] = hips.model.pfcv.stroke
    return out


def _replay_setup(motion, choice, controller, seed):
    from hydrobiped.joints.kernel import F_MAXH, F_SUB_DT
    model = with_hip_integrator(load_model(robot_hip_model_path()), choice)
    hips = HydraulicHips(controller, model=model, seed=seed, n_steps=len(motion))
    att = hips._bound()
    log = drive(motion, choice, controller, seed)
    U = np.stack([log["n_cmd"], log["u1a"], log["u1b"]], 1)
    return (att.Z[0].copy(), att.P[0], att.G[0], att.JF[0, F_SUB_DT], att.JF[0, F_MAXH],
            U, log, hips.offset)


def circuit_us_per_step(motion: np.ndarray, choice: str, controller: str = "proposed",
                        seed: int = 0, repeats: int = 3) -> tuple[float, float]:
    """Wall time of the circuit alone per physics step (the replay of
    :func:`substeps_per_step`, the fastest of ``repeats``), and of the same
    Python loop calling a compiled no-op instead (its overhead)."""
    from numba import njit

    from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED, NACC, Z_OM, Z_TH, advance

    @njit
    def noop(z, u0, u1, P, g, dt, max_h, mode, acc):
        return 1
    z0, P, g, dt, max_h, U, _, off = _replay_setup(motion, choice, controller, seed)
    best = {}
    for name, fn in (("advance", advance), ("noop", noop)):
        fn(z0.copy(), U[0], U[0], P, g, dt, max_h, MECH_PRESCRIBED, np.zeros(NACC))
        for _ in range(repeats):
            z, acc, u = z0.copy(), np.zeros(NACC), np.zeros(3)
            t0 = time.perf_counter()
            for k in range(len(motion)):
                z[Z_TH], z[Z_OM] = motion[k, 1] - off, motion[k, 2]
                u[:] = U[k]
                fn(z, u, u, P, g, dt, max_h, MECH_PRESCRIBED, acc)
            w = (time.perf_counter() - t0) / len(motion) * 1e6
            best[name] = min(best.get(name, w), w)
    return best["advance"], best["noop"]


def substeps_per_step(motion: np.ndarray, choice: str, controller: str = "proposed",
                      seed: int = 0) -> float:
    """Mean number of circuit sub-steps per physics step that ``choice``
    takes on ``motion`` (the implicit scheme's events and rejected steps
    add to M).  The hip kernel drops :func:`circuit.advance`'s count, so the
    circuit is replayed from the same start with the drive's own logged
    commands and the same prescribed angle and rate: the same arithmetic in
    the same order, hence the same states, counted."""
    from hydrobiped.hydraulics.circuit import MECH_PRESCRIBED, NACC, Z_OM, Z_TH, advance
    z, P, g, dt, max_h, U, log, off = _replay_setup(motion, choice, controller, seed)
    acc, u, total = np.zeros(NACC), np.zeros(3), 0
    for k in range(len(motion)):
        z[Z_TH], z[Z_OM] = motion[k, 1] - off, motion[k, 2]
        u[:] = U[k]
        total += advance(z, u, u, P, g, dt, max_h, MECH_PRESCRIBED, acc)
    if not np.array_equal(z[:4], [log[c][-1] for c in PRESSURES]):
        raise RuntimeError(f"{choice}: the replay did not reproduce the drive")
    return total / len(motion)


def deviation(a: dict, ref: dict) -> dict:
    """Deviations of log ``a`` from ``ref`` (fractions; see the module doc)."""
    dp = np.stack([a[k] - ref[k] for k in PRESSURES])
    peak_p = max(float(np.max(np.abs(ref[k]))) for k in PRESSURES)
    peak_f = float(np.max(np.abs(ref["force"])))
    return {"pressure_rms": float(np.sqrt(np.mean(dp ** 2))) / peak_p,
            "pressure_max": float(np.max(np.abs(dp))) / peak_p,
            "force_rms": float(np.sqrt(np.mean((a["force"] - ref["force"]) ** 2))) / peak_f,
            "poppet_rms": float(np.sqrt(np.mean((a["y"] - ref["y"]) ** 2))) / ref["stroke"],
            "mode_agreement": float(np.mean(a["mode"] == ref["mode"]))}


def pfcv_switches(log: dict) -> int:
    """Times the poppet crosses mid-stroke."""
    side = np.sign(log["y"] - 0.5 * log["stroke"])
    side = side[side != 0]
    return int(np.count_nonzero(np.diff(side)))


def compare(motion: np.ndarray, choices, controller: str = "proposed", seed: int = 0) -> dict:
    ref = drive(motion, REFERENCE, controller, seed)
    cross = drive(motion, CROSS_CHECK, controller, seed)
    rows = {c: drive(motion, c, controller, seed) for c in choices}
    return {"steps": int(len(motion)), "duration_s": float(motion[-1, 0] - motion[0, 0]),
            "reference": REFERENCE, "pfcv_switches_reference": pfcv_switches(ref),
            "peak_pressure_mpa": max(float(np.max(np.abs(ref[k]))) for k in PRESSURES) / 1e6,
            "peak_force_n": float(np.max(np.abs(ref["force"]))),
            "cross_check": {CROSS_CHECK: deviation(cross, ref)},
            "choices": {c: dict(deviation(r, ref), us_per_step=r["us_per_step"],
                                substeps_per_step=substeps_per_step(motion, c, controller,
                                                                    seed),
                                circuit_us_per_step=circuit_us_per_step(motion, c, controller,
                                                                        seed)[0])
                        for c, r in rows.items()},
            "python_loop_us_per_step": circuit_us_per_step(motion, "explicit:40", controller,
                                                           seed)[1],
            "reference_us_per_step": ref["us_per_step"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=6, help="walk steps captured (default 6)")
    ap.add_argument("--controller", default="proposed",
                    choices=("baseline", "proposed", "improved"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--choices", nargs="+", default=list(DEFAULT_CHOICES))
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    motion = logged_motion(a.steps, a.controller, a.seed)
    out = compare(motion, a.choices, a.controller, a.seed)
    if a.json:
        print(json.dumps(out))
        return
    print(f"left hip of a {a.steps}-step walk ({a.controller}, seed {a.seed}): "
          f"{out['duration_s']:.2f} s at 1 kHz, reference {REFERENCE}; "
          f"PFCV switches {out['pfcv_switches_reference']}, peak pressure "
          f"{out['peak_pressure_mpa']:.2f} MPa, peak force {out['peak_force_n']:.0f} N")
    print(f"{'choice':<14}{'p RMS':>10}{'p max':>10}{'F RMS':>10}{'y RMS':>10}"
          f"{'mode eq':>9}{'us/step':>9}{'sub/step':>9}{'circuit':>9}")
    for c, r in {**out["cross_check"], **out["choices"]}.items():
        print(f"{c:<14}{r['pressure_rms']:10.2e}{r['pressure_max']:10.2e}"
              f"{r['force_rms']:10.2e}{r['poppet_rms']:10.2e}{r['mode_agreement']:9.4f}"
              f"{r.get('us_per_step', float('nan')):9.1f}"
              f"{r.get('substeps_per_step', float('nan')):9.3f}"
              f"{r.get('circuit_us_per_step', float('nan')):9.2f}")
    print(f"circuit us/step: the circuit replayed alone from Python, fastest of 3, "
          f"including the loop's own {out['python_loop_us_per_step']:.2f} us/step")
    print("(fractions of the reference's peak pressure / peak force / the PFCV stroke; "
          "us/step: one hip from Python, not the walk's cost: see bench_walk.py)")


if __name__ == "__main__":
    main()
