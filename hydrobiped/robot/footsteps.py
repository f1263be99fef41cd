"""Steps from foot contacts, and falls with their cause (issue 15, item 7).

**Steps.** A planned footstep counts as completed when its swing foot

1. unloads during the step (normal force below ``F_OFF`` = 20 N for
   ``SWING_MIN_S`` = 30 ms without a break, starting between its planned
   lift-off and its planned landing: the hydraulic-hip walk's feet bounce,
   a toe that leaves the floor for a few ms at toe-off and drops back is
   not a swing), then
2. touches down (force rises above ``F_ON`` = 50 N) after that and after
   the planned mid swing (a scuff early in the swing that lifts off again
   is not the step's touchdown; one that stays down is, and is then judged
   by where it is) before the next planned lift-off of that foot, and
3. lands within ``TOL_M`` = 5 cm (horizontal distance) of the planned
   footstep *relative to the stance foot*: the vector, in the stance
   foot's own (yawed) frame, from the stance sole site at mid swing (that
   foot is flat then) to the swing sole site
   ``SETTLE_S`` = 0.12 s after the touchdown (the heel roll is over, the
   foot is flat) against the same vector of the plan (stance foot at the
   planned mid swing, swing foot ``SETTLE_S`` after the planned landing).

Relative, because a footstep plan is a stepping pattern: the walk drifts
and turns as a whole (the 4-step servo-hip walk ends 7 cm to the right and
turned 5 deg right: the feet spin on the floor, torsional friction 0.005),
and a world-frame test would call every step after the second a miss while
each one lands where the plan puts it from the other foot.  The world-frame distance is kept as
``world_error_m`` and reported (``footstep_world_error_max_m``).

Forces are the per-foot normal contact forces of the walk (foot and toe
bodies), positions the sole sites from forward kinematics of the recorded
``qpos``; nothing of the plan's timing decides a step but the windows.

**Falls.** :class:`FallMonitor` is checked by the walk every 10 ms and
returns the first cause it sees, in this order:

* ``"pelvis_height"``: pelvis origin below 0.55 m (nominal 0.88 m);
* ``"trunk_tilt"``: trunk more than 35 deg from vertical;
* ``"foot_off_plan"``: in double support (both feet planned flat on the
  ground and each carrying > 50 N), the vector from the right to the left
  sole, in the feet's mean yaw frame, is more than ``FOOT_OFF_M`` = 0.15 m
  from the plan's: a foot slid or was put down elsewhere, and the plan no
  longer describes the robot.  Relative, like the steps above and the
  walk's own feedback: the walk drifts and turns as a whole (the 20-step
  servo-hip walk: 15 cm off the world-frame plan after 5 steps), which is
  not a fall;
* ``"non_finite"``: the simulation state is not finite.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hydrobiped.robot.parameters import FallLimits

F_ON = 50.0          # N, touchdown
F_OFF = 20.0         # N, foot unloaded (swing)
TOL_M = 0.05         # m, touchdown within this of the planned footstep
SETTLE_S = 0.12      # s, after touchdown: foot flat (heel roll time)
SWING_MIN_S = 0.03   # s, the foot unloaded at least this long: a swing
FOOT_OFF_M = 0.15              # m
# what walk --json reports as fall_cause (hip_out_of_range: set by the walk)
CAUSES = ("pelvis_height", "trunk_tilt", "foot_off_plan", "non_finite", "hip_out_of_range")
_FALL = FallLimits()           # the pelvis / tilt limits of models/robot.toml [fall]


@dataclass
class Touchdown:
    index: int              # planned footstep index
    side: str
    t_planned_s: float      # planned landing (heel contact)
    t_touch_s: float | None  # measured touchdown (None: none in the window)
    error_m: float | None   # horizontal distance to the planned footstep (stance relative)
    world_error_m: float | None  # the same in the world frame (includes the walk's drift)
    counted: bool

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _sole_pose(m, qpos: np.ndarray, site_id: int, d) -> tuple[np.ndarray, float]:
    """(xy, yaw) of a sole site at ``qpos``."""
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    R = d.site_xmat[site_id]
    return d.site_xpos[site_id, :2].copy(), math.atan2(R[3], R[0])


def _in_frame(v: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def _touchdown_index(force: np.ndarray, k_lift: int, k_land: int, k_end: int,
                     n_low: int = 1) -> int | None:
    """First sample in [.., k_end), not before the middle of [k_lift,
    k_land), at which ``force`` is above F_ON after a run of ``n_low``
    samples below F_OFF that starts in [k_lift, k_land); None if not."""
    if k_lift >= len(force):
        return None
    low = force[k_lift:min(k_end, len(force))] < F_OFF
    if n_low > 1:       # low[i]: samples i .. i + n_low - 1 all below F_OFF
        c = np.r_[0, np.cumsum(low)]
        low = np.zeros(len(low), bool)
        m = len(c) - n_low
        if m > 0:
            low[:m] = (c[n_low:n_low + m] - c[:m]) == n_low
    start = np.flatnonzero(low[:max(k_land - k_lift, 0)])
    if not start.size:
        return None
    k0 = max(k_lift + int(start[0]) + n_low - 1, (k_lift + k_land) // 2)
    up = np.flatnonzero(force[k0:min(k_end, len(force))] > F_ON)
    return k0 + int(up[0]) if up.size else None


def count_steps(m, time: np.ndarray, qpos: np.ndarray, foot_force: np.ndarray,
                plan, sole_sites: dict, sides=("left", "right"),
                tol_m: float = TOL_M) -> tuple[int, list[Touchdown]]:
    """(completed steps, one :class:`Touchdown` per planned footstep) of a
    walk: ``time`` (n,) s on a uniform grid, ``qpos`` (n, nq), ``foot_force``
    (n, 2) N per foot in ``sides`` order, ``plan`` a gait.GaitPlan,
    ``sole_sites`` {side: MuJoCo site id}."""
    n = len(time)
    if n == 0:
        return 0, []
    dt = float(time[1] - time[0]) if n > 1 else 1e-3
    col = {s: i for i, s in enumerate(sides)}
    steps = plan.footsteps
    d = mujoco.MjData(m)
    out = []
    for st in steps:
        nxt = [s2.t_lift for s2 in steps if s2.side == st.side and s2.t_lift > st.t_lift]
        t_end = nxt[0] if nxt else st.t_land + plan.params.step_time
        k_lift, k_land = (int(round(x / dt)) for x in (st.t_lift, st.t_land))
        k = _touchdown_index(foot_force[:, col[st.side]], k_lift, k_land, int(round(t_end / dt)),
                             max(int(round(SWING_MIN_S / dt)), 1))
        if k is None or k + int(round(SETTLE_S / dt)) >= n:
            out.append(Touchdown(st.index, st.side, st.t_land, None if k is None
                                 else float(time[k]), None, None, False))
            continue
        other = sides[1 - col[st.side]]
        t_mid = 0.5 * (st.t_lift + st.t_land)
        ref = np.array([[np.interp(t, plan.t, plan.foot_pos[s][:, i]) for i in (0, 1)]
                        for s, t in ((st.side, st.t_land + SETTLE_S), (other, t_mid))])
        j = int(np.argmin(np.abs(plan.t - t_mid)))
        yaw_ref = math.atan2(plan.foot_rot[other][j, 1, 0], plan.foot_rot[other][j, 0, 0])
        sw, _ = _sole_pose(m, qpos[k + int(round(SETTLE_S / dt))], sole_sites[st.side], d)
        so, yaw = _sole_pose(m, qpos[int(round(t_mid / dt))], sole_sites[other], d)
        err = float(np.hypot(*(_in_frame(sw - so, yaw) - _in_frame(ref[0] - ref[1], yaw_ref))))
        werr = float(np.hypot(*(sw - ref[0])))
        out.append(Touchdown(st.index, st.side, st.t_land, float(time[k]), err, werr,
                             err <= tol_m))
    return sum(td.counted for td in out), out


class FallMonitor:
    """Fall check with its cause (module docstring).  ``foot_plan`` (n, 2, 2)
    planned sole xy per physics step and foot, ``stance`` (n, 2) bool: the
    plan has that foot flat on the ground; ``foot_yaw_plan`` (n, 2) rad the
    planned yaw of the feet (default: 0, a straight walk along x)."""

    def __init__(self, trunk_id: int, sole_site_ids, foot_plan: np.ndarray,
                 stance: np.ndarray, foot_off_m: float = FOOT_OFF_M,
                 foot_yaw_plan: np.ndarray | None = None,
                 pelvis_z_min: float = _FALL.pelvis_z_min,
                 tilt_max: float = _FALL.tilt_max):
        self.trunk_id = int(trunk_id)
        self.pelvis_z_min, self.tilt_max = float(pelvis_z_min), float(tilt_max)
        self.sole = [int(s) for s in sole_site_ids]
        self.foot_plan = foot_plan
        self.stance = stance
        self.foot_yaw_plan = foot_yaw_plan
        self.foot_off_m = float(foot_off_m)
        self.cause: str | None = None
        self.detail: str = ""

    def check(self, k: int, d, foot_force=None) -> str | None:
        """The cause of a fall at physics step k (None: standing).  Sets
        ``cause`` and ``detail`` on the first fall."""
        z = float(d.qpos[2])
        tilt = math.acos(min(max(float(d.xmat[self.trunk_id][8]), -1.0), 1.0))
        cause, detail = None, ""
        if not math.isfinite(z) or not math.isfinite(tilt):
            cause, detail = "non_finite", "simulation state not finite"
        elif z < self.pelvis_z_min:
            cause, detail = "pelvis_height", f"pelvis at {z:.3f} m < {self.pelvis_z_min} m"
        elif tilt > self.tilt_max:
            cause, detail = "trunk_tilt", (f"trunk tilted {math.degrees(tilt):.1f} deg > "
                                           f"{math.degrees(self.tilt_max):.0f} deg")
        else:
            cause, detail = self._foot_off(k, d, foot_force)
        if cause is not None and self.cause is None:
            self.cause, self.detail = cause, detail
        return cause

    def _foot_off(self, k, d, foot_force):
        if not (self.stance[k, 0] and self.stance[k, 1]):
            return None, ""
        if foot_force is not None and min(foot_force[0], foot_force[1]) <= F_ON:
            return None, ""
        a, b = self.sole
        yaw = [math.atan2(d.site_xmat[s][3], d.site_xmat[s][0]) for s in (a, b)]
        yp = (0.0, 0.0) if self.foot_yaw_plan is None else self.foot_yaw_plan[k]
        v = _in_frame(d.site_xpos[a, :2] - d.site_xpos[b, :2], 0.5 * (yaw[0] + yaw[1]))
        vp = _in_frame(self.foot_plan[k, 0] - self.foot_plan[k, 1], 0.5 * (yp[0] + yp[1]))
        e = float(np.hypot(*(v - vp)))
        if e > self.foot_off_m:
            return "foot_off_plan", (f"feet {e:.3f} m off their planned relative position "
                                     f"> {self.foot_off_m} m")
        return None, ""
