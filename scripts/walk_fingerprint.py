"""Bit-identity harness of the walk: run four 20-step walks and hash their
trajectories, or compare them with a saved reference.

Cases: hydraulic hips with the proposed (seed 0), improved (seed 1) and
baseline (seed 2) controllers, and the electric servo hips (seed 0), each
20 steps or until it falls.  Per case the arrays (qpos, hip demand / angle /
torque, foot forces, ZMP, CoM, contact samples and, for hydraulic hips, every
logged circuit signal) are saved to an .npz and hashed.

    python scripts/walk_fingerprint.py --save /tmp/walk_ref.npz
    python scripts/walk_fingerprint.py --compare /tmp/walk_ref.npz
"""

from __future__ import annotations

import argparse
import hashlib
import sys

import numpy as np

from hydrobiped.robot import walk
from hydrobiped.robot.hydraulic_hip import HydraulicHips

CASES = (("proposed", 0), ("improved", 1), ("baseline", 2), ("servo", 0))


def _run(kind: str, seed: int, steps: int) -> dict:
    hips = walk.ServoHipActuator() if kind == "servo" else HydraulicHips(kind, seed=seed)
    r = walk.run_walk(steps=steps, hip_actuator=hips, seed=seed)
    out = {"qpos": r.qpos, "hip_demand": r.hip_demand, "hip_actual": r.hip_actual,
           "hip_torque": r.hip_torque, "foot_force": r.foot_force, "zmp": r.zmp,
           "com": r.com, "t_contacts": r.t_contacts,
           "contact_pts": np.concatenate([c[0] for c in r.contacts] or [np.zeros((0, 3))]),
           "contact_frc": np.concatenate([c[1] for c in r.contacts] or [np.zeros((0, 3))]),
           "poly": np.concatenate([p for p in r.support_polygon] or [np.zeros((0, 3))])}
    if hasattr(hips, "raw_log"):
        for side in ("left", "right"):
            for name, a in hips.raw_log(side).items():
                out[f"log_{side}_{name}"] = a
    out["fell_at"] = np.array([r.fall_time_s if r.fell else -1.0])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save")
    g.add_argument("--compare")
    ap.add_argument("--steps", type=int, default=20)
    a = ap.parse_args()
    flat, bad = {}, 0
    ref = np.load(a.compare) if a.compare else None
    for kind, seed in CASES:
        arrs = _run(kind, seed, a.steps)
        h = hashlib.sha256()
        for name in sorted(arrs):
            h.update(name.encode() + np.ascontiguousarray(arrs[name]).tobytes())
            flat[f"{kind}{seed}/{name}"] = arrs[name]
        line = f"{kind} seed {seed}: fell_at {arrs['fell_at'][0]:.3f} sha256 {h.hexdigest()[:16]}"
        if ref is not None:
            diffs = []
            for name, v in arrs.items():
                key = f"{kind}{seed}/{name}"
                if key not in ref.files:
                    continue
                r = ref[key]
                if r.shape != v.shape:
                    diffs.append(f"{name}: shape {r.shape} -> {v.shape}")
                elif not np.array_equal(r, v, equal_nan=True):
                    diffs.append(f"{name}: max |diff| {np.nanmax(np.abs(r - v)):.3g}")
            line += "  IDENTICAL" if not diffs else "  DIFFERS: " + "; ".join(diffs[:6])
            bad += bool(diffs)
        print(line, flush=True)
    if a.save:
        np.savez_compressed(a.save, **flat)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
