"""Ground that is not flat: a slope and a single step in the walk's path
(issue 15, ``walk --slope DEG``, ``walk --step-height M``).

**Ground.** :class:`Terrain` is a height profile along the walking
direction x, the same for all y:

* a ramp of ``slope_deg`` (positive: uphill) starting at ``ramp_x_m``
  (default: the heel of the first footstep, ``step_length - 0.065`` m, so
  the standing feet are flat and the first footstep is the first one on the
  ramp);
* a step of ``step_height_m`` (positive: up) at ``step_x_m`` (default: the
  heel of the fourth footstep, ``4 step_length - 0.065`` m; with 0.25 m
  steps the previous foot's toe ends exactly there, so there is no margin
  for a foot placed long).

:meth:`Terrain.mj_model` builds the MuJoCo scene (``models/scene.xml`` with
the floor plane moved 0.5 m below the lowest ground and one box per linear
segment of the profile, floor friction) with ``mujoco.MjSpec``.

**Plan.** :meth:`Terrain.adapt_feet` maps the flat-ground foot poses of the
gait plan onto the ground: every pose is moved by the rigid transform of
the ground at the foot's support point ``c`` (the sole site of the
footstep it stands on; blended min-jerk between lift-off and landing in
swing): rotation by the local slope about ``c`` and a lift by ``h(c)``.  So
the heel and toe rockers stay on the ground plane exactly, the pelvis
height plan (leg reach from the ankles) follows, and the IK solves the
raised targets.  The swing foot gets ``|dh|`` extra clearance (same
bump as the swing height) when the ground changes between lift-off and
landing.  ``foot_pitch`` stays ground-relative (heel rise, toe joint).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

FOOT_HEEL_X = 0.065   # m, heel end of the foot's contact spheres behind the sole site
BOX_HALF_THICK = 0.1  # m
BOX_HALF_WIDTH = 3.0  # m
X_MIN, X_MAX = -5.0, 15.0


@dataclass(frozen=True)
class Terrain:
    slope_deg: float = 0.0
    step_height_m: float = 0.0
    ramp_x_m: float = 0.185
    step_x_m: float = 0.935

    @classmethod
    def for_walk(cls, slope_deg: float = 0.0, step_height_m: float = 0.0,
                 step_length: float = 0.25) -> "Terrain":
        """The default placement for a walk of ``step_length`` steps."""
        return cls(slope_deg, step_height_m, step_length - FOOT_HEEL_X,
                   4 * step_length - FOOT_HEEL_X)

    @property
    def flat(self) -> bool:
        return self.slope_deg == 0.0 and self.step_height_m == 0.0

    def height(self, x):
        """Ground height (m) at x (array or float)."""
        x = np.asarray(x, float)
        tan = math.tan(math.radians(self.slope_deg))
        return np.maximum(x - self.ramp_x_m, 0.0) * tan \
            + np.where(x >= self.step_x_m, self.step_height_m, 0.0)

    def slope(self, x):
        """Ground slope angle (rad) at x."""
        x = np.asarray(x, float)
        return np.where(x >= self.ramp_x_m, math.radians(self.slope_deg), 0.0)

    # ---------------------------------------------------------- MuJoCo scene
    def segments(self) -> list[tuple[float, float]]:
        """[(x_a, x_b)] linear pieces of the profile."""
        cuts = sorted({X_MIN, X_MAX} | {x for x in (self.ramp_x_m, self.step_x_m)
                                        if X_MIN < x < X_MAX})
        return list(zip(cuts[:-1], cuts[1:]))

    def mj_model(self, scene_path=None) -> mujoco.MjModel:
        """The scene with this ground (see the module docstring)."""
        from hydrobiped.robot.model import SCENE_PATH
        spec = mujoco.MjSpec.from_file(str(scene_path or SCENE_PATH))
        floor = spec.geom("floor")
        lows = [float(self.height(x)) for ab in self.segments() for x in ab]
        floor.pos = [0.0, 0.0, min(lows + [0.0]) - 0.5]
        for i, (a, b) in enumerate(self.segments()):
            ha = float(self.height(a if a != self.step_x_m else a + 1e-9))
            hb = float(self.height(b - 1e-9))
            ang = math.atan2(hb - ha, b - a)
            half = 0.5 * math.hypot(b - a, hb - ha)
            n = np.array([-math.sin(ang), 0.0, math.cos(ang)])       # surface normal
            centre = np.array([0.5 * (a + b), 0.0, 0.5 * (ha + hb)]) - BOX_HALF_THICK * n
            g = spec.worldbody.add_geom()
            g.name = f"ground_{i}"
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = [half, BOX_HALF_WIDTH, BOX_HALF_THICK]
            g.pos = centre.tolist()
            g.quat = [math.cos(-ang / 2), 0.0, math.sin(-ang / 2), 0.0]
            g.friction = list(floor.friction)
            g.material = "floor"
        return spec.compile()

    def robot(self):
        """robot.load_robot() with this scene's MuJoCo model."""
        from hydrobiped.robot import model as rb
        r = rb.load_robot()
        return r if self.flat else dataclasses.replace(r, mj_model=self.mj_model())

    # ---------------------------------------------------------- gait plan
    def support_x(self, t: np.ndarray, steps, side: str, x0: float):
        """(support x (n,), swing blend weight 0..1 per sample or NaN in
        stance, bump (n,) 16 s^2 (1-s)^2 in swing else 0) of one foot."""
        from hydrobiped.robot.gait import min_jerk
        c = np.full(t.shape, float(x0))
        bump = np.zeros(t.shape)
        for st in (s for s in steps if s.side == side):
            m = (t >= st.t_lift) & (t < st.t_land)
            s = (t[m] - st.t_lift) / (st.t_land - st.t_lift)
            c[m] = st.x_from + (st.x_to - st.x_from) * min_jerk(s)
            bump[m] = 16 * s ** 2 * (1 - s) ** 2
            c[t >= st.t_land] = st.x_to
        return c, bump

    def adapt_feet(self, t: np.ndarray, steps, foot_pos: dict, foot_pitch: dict):
        """(foot_pos, foot_rot) of the plan on this ground (module docstring)."""
        from hydrobiped.robot.gait import _rot_y_batch
        pos_out, rot_out = {}, {}
        for side in foot_pos:
            mine = [s for s in steps if s.side == side]
            c, bump = self.support_x(t, steps, side, mine[0].x_from if mine else 0.0)
            h, a = self._blend(t, steps, side, c)
            dh = np.zeros(t.shape)
            for st in mine:
                m = (t >= st.t_lift) & (t < st.t_land)
                dh[m] = abs(float(self.height(st.x_to) - self.height(st.x_from)))
            p = np.asarray(foot_pos[side], float)
            rel = np.stack([p[:, 0] - c, p[:, 1], p[:, 2]], 1)
            R = _rot_y_batch(-a)
            q = np.einsum("nij,nj->ni", R, rel)
            pos_out[side] = np.stack([q[:, 0] + c, q[:, 1], q[:, 2] + h + dh * bump], 1)
            rot_out[side] = _rot_y_batch(np.asarray(foot_pitch[side]) - a)
        return pos_out, rot_out

    def _blend(self, t, steps, side, c):
        """Ground height and slope under the foot: of its footstep in
        stance, min-jerk blended from lift-off to landing in swing."""
        from hydrobiped.robot.gait import min_jerk
        h = self.height(c).astype(float)
        a = self.slope(c).astype(float)
        for st in (s for s in steps if s.side == side):
            m = (t >= st.t_lift) & (t < st.t_land)
            w = min_jerk((t[m] - st.t_lift) / (st.t_land - st.t_lift))
            h0, h1 = float(self.height(st.x_from)), float(self.height(st.x_to))
            a0, a1 = float(self.slope(st.x_from)), float(self.slope(st.x_to))
            h[m] = h0 + (h1 - h0) * w
            a[m] = a0 + (a1 - a0) * w
        return h, a
