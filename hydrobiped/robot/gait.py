"""Stretched-knee walking pattern generator (WABIAN-2R style).

Builds, on a uniform time grid (default 100 Hz), the task-space targets that
``hydrobiped.robot.ik`` turns into joint trajectories:

* footstep plan: straight walking, alternating feet, first swing foot left,
  the last step is a closing step (feet side by side at the end), so the
  robot advances ``(steps - 1) * step_length``;
* swing-foot trajectories with heel contact (foot lands toe-up by
  ``heel_strike_angle`` and rolls flat about the heel) and toe-off (heel rises
  by rotating about the toe joint, the toe segment stays flat; lift-off at
  ``toe_off_angle``);
* ZMP reference moving heel-to-toe under the stance foot in single support
  and linearly to the next foot in double support;
* CoM (x, y) from Kajita's preview control of the cart-table (linear inverted
  pendulum) model, gains from ``scipy.linalg.solve_discrete_are``;
* pelvis yaw (pelvic rotation: the hip of the leading leg forward) and roll
  (``pelvis_roll_amp``, pelvic list; 0 by default: with the current
  stabiliser any list of 1-3 deg made some step length fall), both cancelled in
  the trunk by the 2-DoF waist (waist_yaw = -yaw, waist_roll = -roll, pelvis
  rotation = Rx(roll) Rz(yaw) so the trunk stays exactly upright);
* pelvis height: as high as the legs allow with the knees at least
  ``knee_min`` flexed (hip-ankle distance <= D(knee_min)), i.e. lowered only as
  needed, smoothed by a moving minimum followed by a triangular average (so
  the smoothed height never exceeds the allowed one); then raised where a
  stance knee would bend more than ``knee_max`` (issue 15: stretched knees
  at 0.30 m steps), by a raise smoothed from above and capped by the reach.

Default timing is the published WABIAN-2R walk: 0.96 s per step of which
0.06 s double support and 0.90 s single support, step length 0.25 m.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg

G = 9.81

# foot geometry in the foot (ankle roll) frame, must match models/wabian.xml
SOLE = np.array([0.0, 0.0, -0.065])      # sole site (IK target point)
HEEL = np.array([-0.055, 0.0, -0.055])   # heel sphere centres (heel rocker axis)
TOE_AXIS = np.array([0.13, 0.0, -0.055])  # toe joint axis (toe rocker)


@dataclass(frozen=True)
class GaitParams:
    steps: int = 20
    step_length: float = 0.25          # m
    step_time: float = 0.96            # s per step (single + double support)
    double_support: float = 0.06       # s
    foot_y: float = 0.069              # m, half lateral distance of the feet
    swing_height: float = 0.05         # m, sole clearance at mid swing
    heel_strike_angle: float = np.deg2rad(3.0)   # rad, toe-up at heel contact
    toe_off_angle: float = np.deg2rad(18.0)      # rad, heel-up at lift-off
    heel_roll_time: float = 0.12       # s, heel contact -> foot flat
    toe_rise_lead: float = 0.15        # s, heel starts rising before double support
    zmp_heel: float = -0.04            # m, ZMP x (from the ankle) while on the heel rocker
    zmp_toe: float = 0.15              # m, ZMP x while on the toe rocker (toe segment)
    zmp_toe_frac: float = 0.6          # the toe ZMP is at most this fraction of the step
                                       # length ahead of the stance ankle, so the CoM is
                                       # near the middle of the feet in double support
                                       # (short steps; 0.25 m steps are unchanged)
    zmp_flat_start: float = 0.0        # m, SS start if the foot did not land on the heel
    zmp_flat_end: float = 0.05         # m, SS end if the foot does not toe off
    zmp_inset: float = 0.0             # m, ZMP y moved towards the centre
    pelvis_yaw_amp: float = np.deg2rad(6.0)    # rad, at 0.25 m steps (scaled)
    pelvis_roll_amp: float = 0.0       # rad, > 0: swing-side hip lowered in single
                                       # support, < 0 raised; 0 by default: 3 deg made
                                       # 0.15 m steps fall sideways, +-1 deg made
                                       # 0.25 / 0.3 m steps fall (8-step runs)
    knee_min: float = np.deg2rad(4.0)  # rad, least knee flexion the height plan allows
    knee_max: float = np.deg2rad(9.0)  # rad, most stance-knee flexion the height plan
                                       # allows where the reach permits (pi: no bound;
                                       # issue 15: <= 10 deg in the walk, docs/robot.md;
                                       # flat ground only: ik.solve_gait)
    hip_accel_max: float = 0.0         # rad/s^2, the hip pitches' planned acceleration
                                       # bound on the plan grid (ik.accel_limited_pass;
                                       # 0: none, the default: 100 cut the hydraulic
                                       # hips' error but made the servo walks fall,
                                       # docs/robot.md, "A gait the hydraulic hip can
                                       # follow")
    height_window: float = 0.08        # s, smoothing window of the pelvis height
    start_time: float = 1.2            # s standing before the first step
    end_time: float = 1.5              # s standing after the last step
    dt: float = 0.01                   # s, planning / IK grid
    preview_time: float = 1.6          # s
    preview_q: float = 1.0
    preview_r: float = 1e-6
    zmp_passes: int = 0                # multibody-ZMP correction passes (ik.solve_gait);
                                       # 1 halves the plan's ZMP error but the current
                                       # feedback walks worse with it

    @property
    def single_support(self) -> float:
        return self.step_time - self.double_support

    @property
    def duration(self) -> float:
        return self.start_time + self.steps * self.step_time + self.end_time


@dataclass
class Footstep:
    index: int
    side: str            # swing side
    t_lift: float        # swing starts (end of the previous double support)
    t_land: float        # heel contact (start of double support)
    x_from: float
    x_to: float
    toe_off: bool
    heel_strike: bool


@dataclass
class GaitPlan:
    params: GaitParams
    t: np.ndarray                      # (n,)
    footsteps: list[Footstep]
    foot_pos: dict[str, np.ndarray]    # sole site position (n, 3)
    foot_pitch: dict[str, np.ndarray]  # rad, rotation about +y (+ = heel up)
    foot_rot: dict[str, np.ndarray]    # (n, 3, 3)
    toe_angle: dict[str, np.ndarray]   # rad, toe joint (keeps toe flat)
    contact: dict[str, np.ndarray]     # bool (n,), foot is on the ground
    stance: dict[str, np.ndarray]      # bool (n,), foot supports weight (not swinging)
    zmp_ref: np.ndarray                # (n, 2)
    com: np.ndarray                    # (n, 2) CoM x, y from preview control
    com_vel: np.ndarray                # (n, 2)
    com_height: float                  # LIPM height used
    pelvis_yaw: np.ndarray
    pelvis_roll: np.ndarray
    pelvis_rot: np.ndarray             # (n, 3, 3)
    pelvis_z: np.ndarray               # (n,) pelvis origin height
    waist: dict[str, np.ndarray] = field(default_factory=dict)


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rot_y_batch(a):
    a = np.asarray(a)
    R = np.zeros(a.shape + (3, 3))
    c, s = np.cos(a), np.sin(a)
    R[..., 0, 0] = c
    R[..., 0, 2] = s
    R[..., 1, 1] = 1.0
    R[..., 2, 0] = -s
    R[..., 2, 2] = c
    return R


def min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s)


def smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3 - 2 * s)


def plan_footsteps(p: GaitParams) -> list[Footstep]:
    steps = []
    pos = {"left": 0.0, "right": 0.0}
    for k in range(p.steps):
        side = "left" if k % 2 == 0 else "right"
        other = "right" if side == "left" else "left"
        x_to = (k + 1) * p.step_length if k < p.steps - 1 else pos[other]
        t_lift = p.start_time + k * p.step_time
        steps.append(Footstep(
            index=k, side=side, t_lift=t_lift, t_land=t_lift + p.single_support,
            x_from=pos[side], x_to=x_to,
            toe_off=pos[side] < pos[other] - 0.05,
            heel_strike=x_to > pos[other] + 0.05))
        pos[side] = x_to
    return steps


def _foot_trajectories(p: GaitParams, t: np.ndarray, steps: list[Footstep]):
    """Sole position / pitch of both feet over t."""
    out = {}
    for side, ysign in (("left", 1.0), ("right", -1.0)):
        y = ysign * p.foot_y
        x = np.zeros_like(t)
        z = np.zeros_like(t)
        pitch = np.zeros_like(t)
        contact = np.ones(t.shape, dtype=bool)
        stance = np.ones(t.shape, dtype=bool)
        mine = [s for s in steps if s.side == side]
        # flat on the ground at x until the first lift
        x[:] = mine[0].x_from if mine else 0.0
        for st in mine:
            # --- toe rise (heel up about the toe axis, fixed in the world)
            if st.toe_off:
                t0 = st.t_lift - p.double_support - p.toe_rise_lead
                m = (t >= t0) & (t < st.t_lift)
                beta = p.toe_off_angle * smoothstep((t[m] - t0) / (st.t_lift - t0))
                axis_w = np.array([st.x_from, 0, 0]) + TOE_AXIS - SOLE
                R = _rot_y_batch(beta)
                ps = axis_w + R @ (SOLE - TOE_AXIS)
                x[m], z[m], pitch[m] = ps[:, 0], ps[:, 2], beta
                beta_lift = p.toe_off_angle
                p_lift = axis_w + rot_y(beta_lift) @ (SOLE - TOE_AXIS)
            else:
                beta_lift = 0.0
                p_lift = np.array([st.x_from, 0, 0])
            # --- landing pose
            if st.heel_strike:
                beta_land = -p.heel_strike_angle
                heel_w = np.array([st.x_to, 0, 0]) + HEEL - SOLE
                p_land = heel_w + rot_y(beta_land) @ (SOLE - HEEL)
            else:
                beta_land = 0.0
                p_land = np.array([st.x_to, 0, 0])
            # --- swing
            m = (t >= st.t_lift) & (t < st.t_land)
            s = (t[m] - st.t_lift) / (st.t_land - st.t_lift)
            w = min_jerk(s)
            x[m] = p_lift[0] + (p_land[0] - p_lift[0]) * w
            z[m] = (p_lift[2] + (p_land[2] - p_lift[2]) * w
                    + p.swing_height * 16 * s ** 2 * (1 - s) ** 2)
            pitch[m] = beta_lift + (beta_land - beta_lift) * w
            contact[m] = False
            stance[m] = False
            # --- heel roll to flat, then flat
            t1 = st.t_land + (p.heel_roll_time if st.heel_strike else 0.0)
            m = t >= st.t_land
            x[m], z[m], pitch[m] = st.x_to, 0.0, 0.0
            if st.heel_strike:
                m = (t >= st.t_land) & (t < t1)
                beta = beta_land * (1 - smoothstep((t[m] - st.t_land) / (t1 - st.t_land)))
                heel_w = np.array([st.x_to, 0, 0]) + HEEL - SOLE
                ps = heel_w + _rot_y_batch(beta) @ (SOLE - HEEL)
                x[m], z[m], pitch[m] = ps[:, 0], ps[:, 2], beta
        pos = np.stack([x, np.full_like(t, y), z], axis=1)
        out[side] = (pos, pitch, contact, stance)
    return out


def _zmp_toe(p: GaitParams) -> float:
    return min(p.zmp_toe, p.zmp_toe_frac * p.step_length)


def _zmp_reference(p: GaitParams, t: np.ndarray, steps: list[Footstep]):
    """Piecewise-linear ZMP reference consistent with the foot rockers.

    In single support the ZMP starts under the heel if the stance foot landed
    heel first (it is still rolling flat), else at ``zmp_flat_start``; it
    moves forward to the toe segment by the time the heel starts rising
    (``toe_rise_lead`` before the next heel contact) and stays there; if the
    stance foot does not toe off (closing step) it ends at ``zmp_flat_end``.
    In double support it moves linearly to the new stance foot.
    """
    kt, kv = [0.0, 0.3], [(0.0, 0.0), (0.0, 0.0)]
    feet = {"left": 0.0, "right": 0.0}
    ys = {"left": p.foot_y - p.zmp_inset, "right": -p.foot_y + p.zmp_inset}
    landed_heel = {"left": False, "right": False}
    for k, st in enumerate(steps):
        stance = "right" if st.side == "left" else "left"
        nxt = next((s for s in steps[k + 1:] if s.side == stance), None)
        toe_off = nxt is not None and nxt.toe_off
        x0 = p.zmp_heel if landed_heel[stance] else p.zmp_flat_start
        x1 = _zmp_toe(p) if toe_off else p.zmp_flat_end
        xs = feet[stance]
        kt.append(st.t_lift)
        kv.append((xs + x0, ys[stance]))
        if toe_off:
            kt.append(st.t_land - p.toe_rise_lead)
            kv.append((xs + x1, ys[stance]))
        kt.append(st.t_land)
        kv.append((xs + x1, ys[stance]))
        feet[st.side] = st.x_to
        landed_heel[st.side] = st.heel_strike
    xe = 0.5 * (feet["left"] + feet["right"])
    kt.append(steps[-1].t_land + p.double_support + 0.3)
    kv.append((xe, 0.0))
    kt.append(max(t[-1], kt[-1]) + 10.0)
    kv.append((xe, 0.0))
    kt = np.array(kt)
    kv = np.array(kv)
    return np.stack([np.interp(t, kt, kv[:, 0]), np.interp(t, kt, kv[:, 1])], axis=1)


def preview_gains(dt: float, zc: float, n_preview: int, q: float = 1.0, r: float = 1e-6):
    """Kajita preview controller for the cart-table model.

    State x = [c, c', c''], input = jerk, output ZMP p = c - zc/g c''.
    Returns (A, B, C, K, f) with u_k = -K x_k + sum_j f[j] p_ref[k+1+j]
    (fresh copies of the values :func:`_preview_gains` keeps per argument
    set: the planner's passes ask for the same gains more than once).
    """
    return tuple(a.copy() for a in _preview_gains(float(dt), float(zc), int(n_preview),
                                                  float(q), float(r)))


@functools.lru_cache(maxsize=16)
def _preview_gains(dt: float, zc: float, n_preview: int, q: float, r: float):
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([[dt ** 3 / 6], [dt * dt / 2], [dt]])
    C = np.array([[1.0, 0.0, -zc / G]])
    Q = q * C.T @ C
    R = np.array([[r]])
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    S = (R + B.T @ P @ B).item()
    K = (B.T @ P @ A) / S
    Ac = A - B @ K
    f = np.zeros(n_preview)
    X = C.T * q
    for j in range(n_preview):
        f[j] = (B.T @ X).item() / S
        X = Ac.T @ X
    K = K.ravel()
    # Tail of the preview sum: the reference beyond the horizon is taken as
    # held at its last previewed value, i.e. the neglected gains
    # sum_{j >= n} f_j = K[0] - sum_{j < n} f_j are added to the last gain.
    # Without this the controller is not translation invariant: for a 1.6 s
    # horizon sum(f) = 0.991 K[0], so the CoM tracks 0.991 x the reference
    # and lags by 0.9 % of the distance walked (4 cm after 20 steps of
    # 0.25 m), which over-stretched the stance leg at the end of long walks.
    f[-1] += K[0] - f.sum()
    return A, B, C, K, f


def preview_com(zmp_ref: np.ndarray, dt: float, zc: float, preview_time: float,
                q: float = 1.0, r: float = 1e-6, x0: np.ndarray | None = None):
    """CoM trajectory (n, 2) and velocity from ZMP preview control."""
    n = len(zmp_ref)
    npv = int(round(preview_time / dt))
    A, B, C, K, f = preview_gains(dt, zc, npv, q, r)
    ref = np.concatenate([zmp_ref, np.repeat(zmp_ref[-1:], npv + 1, axis=0)])
    com = np.zeros((n, 2))
    vel = np.zeros((n, 2))
    zmp = np.zeros((n, 2))
    for ax in range(2):
        x = np.array([zmp_ref[0, ax], 0.0, 0.0]) if x0 is None else x0[ax].copy()
        # preview sum for all k at once: windows of the reference
        win = np.lib.stride_tricks.sliding_window_view(ref[1:, ax], npv)[:n]
        ff = win @ f
        for k in range(n):
            com[k, ax], vel[k, ax] = x[0], x[1]
            zmp[k, ax] = C[0] @ x
            u = -K @ x + ff[k]
            x = A @ x + B[:, 0] * u
    return com, vel, zmp


def _moving_min(a: np.ndarray, w: int) -> np.ndarray:
    pad = np.pad(a, (w, w), mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * w + 1)
    return win.min(axis=1)


def _lower_smooth(a: np.ndarray, w: int) -> np.ndarray:
    """Smooth a from below: moving min (half width w) then a triangular
    average of support 2w+1, so the result is <= a everywhere."""
    if w <= 0:
        return a.copy()
    mn = _moving_min(a, w)
    half = w // 2 + 1
    box = np.ones(half) / half
    kern = np.convolve(box, box)          # triangle, support 2*half-1 <= 2w+1
    pad = np.pad(mn, (len(kern), len(kern)), mode="edge")
    sm = np.convolve(pad, kern, mode="same")[len(kern):-len(kern)]
    return np.minimum(sm, a)


def leg_reach(thigh: float, shank: float, knee: float) -> float:
    """Hip-ankle distance for a given knee flexion."""
    return float(np.sqrt(thigh ** 2 + shank ** 2 + 2 * thigh * shank * np.cos(knee)))


def pelvis_height(p: GaitParams, pelvis_xy: np.ndarray, pelvis_rot: np.ndarray,
                  foot_pos: dict, foot_rot: dict, hip_offset: dict,
                  thigh: float, shank: float, flat: dict | None = None) -> np.ndarray:
    """Highest pelvis height with both hip-ankle distances <= D(knee_min),
    smoothed from below.  Then, if ``flat`` (side -> bool (n,), the samples
    where a leg's knee counts as a stance knee) is given and ``p.knee_max``
    binds somewhere, raised where a stance knee would bend more than
    ``knee_max`` (hip-ankle distance < D(knee_max)): the raise needed is
    smoothed from above over the same window (so the pelvis does not jump)
    and the result is capped by the unsmoothed reach, so knee_min still
    holds; where the cap binds the knee stays above knee_max.  Where the
    bound does not bind the height is the plain one, bit for bit."""
    dmax = leg_reach(thigh, shank, p.knee_min)
    h = np.full(len(pelvis_xy), np.inf)
    lo = np.full(len(pelvis_xy), -np.inf)
    use_max = flat is not None and p.knee_min < p.knee_max < np.pi
    dmin = leg_reach(thigh, shank, p.knee_max) if use_max else 0.0
    for side in ("left", "right"):
        ankle = foot_pos[side] + np.einsum("nij,j->ni", foot_rot[side], -SOLE)
        off = np.einsum("nij,j->ni", pelvis_rot, hip_offset[side])
        dxy = pelvis_xy + off[:, :2] - ankle[:, :2]
        r2 = np.sum(dxy ** 2, axis=1)
        dz = np.sqrt(np.maximum(dmax ** 2 - r2, 0.0))
        h = np.minimum(h, ankle[:, 2] + dz - off[:, 2])
        if use_max:
            zl = ankle[:, 2] + np.sqrt(np.maximum(dmin ** 2 - r2, 0.0)) - off[:, 2]
            lo = np.maximum(lo, np.where(flat[side], zl, -np.inf))
    w = int(round(p.height_window / p.dt / 2))
    z = _lower_smooth(h, w)
    if use_max and np.any(lo > z):
        raise_ = -_lower_smooth(-np.maximum(lo - z, 0.0), w)
        z = np.minimum(h, z + raise_)
    return z


def plan_gait(p: GaitParams, com_height: float, pelvis_from_com=None,
              hip_offset=None, thigh: float = 0.369, shank: float = 0.370,
              com_offset_xy=(0.0, 0.0), ground=None) -> GaitPlan:
    """Plan everything except the pelvis horizontal position, which the IK
    obtains from the CoM target.  ``pelvis_from_com`` (n, 2) is the pelvis xy
    expected for the CoM plan (from a previous IK pass); if None the pelvis is
    assumed at ``com - com_offset_xy``.  ``thigh`` / ``shank``: the leg
    lengths (m; :func:`hydrobiped.robot.ik.solve_gait` passes the MJCF's, read by
    :func:`hydrobiped.robot.ik.leg_lengths`; the defaults are models/wabian.xml's).
    ``ground``: a terrain.Terrain (the feet follow it; None: flat floor)."""
    n = int(round(p.duration / p.dt)) + 1
    t = np.arange(n) * p.dt
    steps = plan_footsteps(p)
    feet = _foot_trajectories(p, t, steps)
    foot_pos = {s: feet[s][0] for s in feet}
    foot_pitch = {s: feet[s][1] for s in feet}
    foot_rot = {s: _rot_y_batch(feet[s][1]) for s in feet}
    if ground is not None:      # issue 15 hook: terrain.py
        foot_pos, foot_rot = ground.adapt_feet(t, steps, foot_pos, foot_pitch)
    # toe joint keeps the toe segment flat while the heel is up (pitch > 0)
    toe = {s: np.maximum(foot_pitch[s], 0.0) * feet[s][2] for s in feet}
    contact = {s: feet[s][2] for s in feet}
    stance = {s: feet[s][3] for s in feet}
    zmp = _zmp_reference(p, t, steps)
    com, com_vel, _ = preview_com(zmp, p.dt, com_height, p.preview_time,
                                  p.preview_q, p.preview_r)
    # pelvis yaw / roll
    yaw = np.zeros(n)
    roll = np.zeros(n)
    amp_yaw = p.pelvis_yaw_amp * p.step_length / 0.25
    prev = 0.0
    for st in steps:
        target = 0.0 if st is steps[-1] else (-amp_yaw if st.side == "left" else amp_yaw)
        m = (t >= st.t_lift) & (t < st.t_land)
        s = (t[m] - st.t_lift) / (st.t_land - st.t_lift)
        yaw[m] = prev + (target - prev) * (1 - np.cos(np.pi * s)) / 2
        yaw[t >= st.t_land] = target
        roll_sign = -1.0 if st.side == "left" else 1.0
        roll[m] = roll_sign * p.pelvis_roll_amp * np.sin(np.pi * s) ** 2
        prev = target
    pelvis_rot = np.einsum("nij,njk->nik",
                           np.stack([rot_x(a) for a in roll]),
                           np.stack([rot_z(a) for a in yaw]))
    if hip_offset is None:
        hip_offset = {"left": np.array([0.0, 0.069, -0.084]),
                      "right": np.array([0.0, -0.069, -0.084])}
    pxy = (com - np.asarray(com_offset_xy)) if pelvis_from_com is None else pelvis_from_com
    pz = pelvis_height(p, pxy, pelvis_rot, foot_pos, foot_rot, hip_offset, thigh, shank,
                       stance_knee_samples(contact, foot_pitch))
    return GaitPlan(params=p, t=t, footsteps=steps, foot_pos=foot_pos,
                    foot_pitch=foot_pitch, foot_rot=foot_rot, toe_angle=toe,
                    contact=contact, stance=stance, zmp_ref=zmp, com=com,
                    com_vel=com_vel, com_height=com_height, pelvis_yaw=yaw,
                    pelvis_roll=roll, pelvis_rot=pelvis_rot, pelvis_z=pz,
                    waist={"waist_yaw": -yaw, "waist_roll": -roll})


def stance_knee_samples(contact: dict, foot_pitch: dict) -> dict:
    """Side -> bool (n,): the plan samples whose knee counts as a stance
    knee: the foot on the ground with its heel down, and the sample before
    each touchdown (the walk's stance-knee measure, ``WalkRefs.support`` at
    1 kHz, starts half a plan interval before the planned contact, where the
    knee is interpolated from that sample)."""
    out = {}
    for s in contact:
        c = contact[s] & (foot_pitch[s] <= 1e-4)
        c[:-1] |= c[1:] & ~contact[s][:-1]
        out[s] = c
    return out


def with_pelvis_xy(plan: GaitPlan, pelvis_xy: np.ndarray, hip_offset, thigh, shank) -> GaitPlan:
    """Re-plan the pelvis height for a known pelvis xy trajectory."""
    pz = pelvis_height(plan.params, pelvis_xy, plan.pelvis_rot, plan.foot_pos,
                       plan.foot_rot, hip_offset, thigh, shank,
                       stance_knee_samples(plan.contact, plan.foot_pitch))
    return replace(plan, pelvis_z=pz)
