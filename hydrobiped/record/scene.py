"""3D drawing: a MuJoCo model's geoms as Rerun shapes, and the bench's four-bar."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hydrobiped.errors import UserError
from hydrobiped.record.format import E_BODIES, FLOOR_RGBA, entity_name


_MODELS: dict = {}


def hinge_joint_names(m) -> list[str]:
    """Names of ``m``'s hinge joints in model order: the joints a walk's
    recording plots (angle, torque)."""
    import mujoco
    return [m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]


def scene_model(mjcf):
    """``mujoco.MjModel`` of the MJCF file ``mjcf``, compiled once per process
    (about 90 ms for the robot's scene) and shared by read-only users (the
    recording's scene, the walk's joint series).  Keyed by the resolved path
    and the size and mtime of every MJCF file beside it (includes), so an
    edited file is compiled again."""
    import mujoco
    p = Path(mjcf).resolve()
    key = (str(p),) + tuple((f.name, f.stat().st_mtime_ns, f.stat().st_size)
                            for f in sorted(p.parent.glob("*.xml")))
    m = _MODELS.get(key)
    if m is None:
        m = mujoco.MjModel.from_xml_path(str(p))
        _MODELS.clear()
        _MODELS[key] = m
    return m


# ---------------------------------------------------------------- 3D: MuJoCo
class MjScene:
    """Geoms of an MJCF model as Rerun shapes; body poses from qpos."""

    def __init__(self, mjcf: str | os.PathLike):
        import mujoco
        self.mujoco = mujoco
        try:
            self.m = scene_model(mjcf)
        except Exception as exc:  # noqa: BLE001 - mujoco raises ValueError / others
            raise UserError(f"{mjcf}: cannot load MJCF for the recording ({exc})") from None
        self.d = mujoco.MjData(self.m)
        m = self.m
        names, used = [], set()
        for b in range(m.nbody):
            base = entity_name(m.body(b).name or f"body{b}")
            nm, k = base, 1
            while nm in used:
                k += 1
                nm = f"{base}_{k}"
            used.add(nm)
            names.append(nm)
        self.body_names = names
        # bodies that move: every body but the world (0) carrying a drawn geom
        has_geom = np.zeros(m.nbody, bool)
        has_geom[m.geom_bodyid[m.geom_group <= 2]] = True
        self.moving = [b for b in range(1, m.nbody) if has_geom[b]]

    def log_static(self, rec) -> list[str]:
        """Log every drawn geom once (static) under its body; returns skipped
        notes.  Drawn: geom groups 0-2, what MuJoCo's viewer shows by default
        (collision-only geoms sit in group 3 by the Menagerie convention)."""
        import rerun as rr
        mj = self.mujoco
        m = self.m
        skipped = []
        solid = rr.components.FillMode.Solid
        used: dict[int, set] = {}
        for g in range(m.ngeom):
            if m.geom_group[g] > 2:
                continue
            gtype = int(m.geom_type[g])
            size = m.geom_size[g].astype(np.float64)
            matid = int(m.geom_matid[g])
            rgba = m.mat_rgba[matid] if matid >= 0 else m.geom_rgba[g]
            if gtype == mj.mjtGeom.mjGEOM_PLANE:
                rgba = FLOOR_RGBA          # MuJoCo floors are textured; Rerun draws a plain slab
            if rgba[3] <= 0:
                continue
            color = [int(round(float(c) * 255)) for c in rgba]
            b = int(m.geom_bodyid[g])
            gname = entity_name(m.geom(g).name or f"geom{g}")
            seen = used.setdefault(b, set())
            while gname in seen:
                gname += "_"
            seen.add(gname)
            path = f"{E_BODIES}/{self.body_names[b]}/{gname}"
            if gtype == mj.mjtGeom.mjGEOM_PLANE:
                hx = size[0] if size[0] > 0 else 10.0
                hy = size[1] if size[1] > 0 else 10.0
                shape = rr.Boxes3D(half_sizes=[[hx, hy, 0.0005]], centers=[[0, 0, -0.0005]],
                                   colors=[color], fill_mode=solid)
            elif gtype == mj.mjtGeom.mjGEOM_SPHERE:
                shape = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode=solid)
            elif gtype == mj.mjtGeom.mjGEOM_ELLIPSOID:
                shape = rr.Ellipsoids3D(half_sizes=[size[:3]], colors=[color], fill_mode=solid)
            elif gtype == mj.mjtGeom.mjGEOM_CAPSULE:
                shape = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                                      translations=[[0, 0, -size[1]]], colors=[color],
                                      fill_mode=solid)
            elif gtype == mj.mjtGeom.mjGEOM_CYLINDER:
                shape = rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color],
                                       fill_mode=solid)
            elif gtype == mj.mjtGeom.mjGEOM_BOX:
                shape = rr.Boxes3D(half_sizes=[size[:3]], colors=[color], fill_mode=solid)
            elif gtype == mj.mjtGeom.mjGEOM_MESH and m.geom_dataid[g] >= 0:
                mid = int(m.geom_dataid[g])
                va, vn = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
                fa, fn = int(m.mesh_faceadr[mid]), int(m.mesh_facenum[mid])
                shape = rr.Mesh3D(vertex_positions=m.mesh_vert[va:va + vn],
                                  triangle_indices=m.mesh_face[fa:fa + fn],
                                  albedo_factor=color)
            else:
                skipped.append(f"{path}: geom type {gtype} not drawn")
                continue
            q = m.geom_quat[g]
            rec.log(path, rr.Transform3D(translation=m.geom_pos[g],
                                         quaternion=[q[1], q[2], q[3], q[0]]), shape,
                    static=True)
        return skipped

    def poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(nf, nmoving, 3) positions and (nf, nmoving, 4) xyzw quaternions."""
        mj, m, d = self.mujoco, self.m, self.d
        qpos = np.asarray(qpos, dtype=np.float64)
        if qpos.ndim != 2 or qpos.shape[1] != m.nq:
            raise UserError(f"recording: qpos has shape {qpos.shape}, model nq = {m.nq}")
        nf, ids = len(qpos), self.moving
        pos = np.empty((nf, len(ids), 3))
        quat = np.empty((nf, len(ids), 4))
        for k in range(nf):
            d.qpos[:] = qpos[k]
            mj.mj_kinematics(m, d)
            pos[k] = d.xpos[ids]
            quat[k] = d.xquat[ids]
        return pos, quat[:, :, [1, 2, 3, 0]]


# ---------------------------------------------------------------- 3D: bench
_MODEL_TEXT_KEYS = ("model_text", "model_file_text", "model_toml", "model_contents",
                    "model_file_contents", "model")
_MODEL_PATH_KEYS = ("model_path", "model_file", "model")


def _bench_fourbar(meta: dict):
    """FourBar of the run's model: from the model text in meta, else the
    model path in meta, else the default reference bench."""
    import tomllib

    from hydrobiped.hydraulics.linkage import FourBar
    from hydrobiped.params import Model, load_model, model_from_dict
    model = None
    for k in _MODEL_TEXT_KEYS:
        v = meta.get(k)
        if isinstance(v, str) and "\n" in v:
            try:
                model = model_from_dict(tomllib.loads(v), where="<recorded model>")
                break
            except Exception:  # noqa: BLE001 - drawing only; fall back
                model = None
    if model is None:
        for k in _MODEL_PATH_KEYS:
            v = meta.get(k)
            if isinstance(v, (str, os.PathLike)) and "\n" not in str(v) and Path(v).is_file():
                try:
                    model = load_model(v)
                    break
                except Exception:  # noqa: BLE001
                    model = None
    if model is None:
        try:
            model = load_model()
        except Exception:  # noqa: BLE001
            model = Model()
    return FourBar(model.linkage)


def _bench_columns(fourbar, t: np.ndarray, theta: np.ndarray):
    """Per-frame linkage strips in the bench plane (x, y) -> 3D (x, 0, y)."""
    from hydrobiped.hydraulics.linkage import kinematics
    g = fourbar.g
    p = fourbar.params
    O = (p.output_pivot_x, p.output_pivot_y)
    Q = (p.crank_pivot_x, p.crank_pivot_y)
    G = (p.cylinder_base_x, p.cylinder_base_y)
    link, cyl, piv, keep = [], [], [], []
    for k, th in enumerate(theta):
        if not np.isfinite(th):
            continue
        _, _, px, py, tx, ty, ok = kinematics(g, float(th))
        if not ok:
            continue
        P3 = (px, 0.0, py)
        T3 = (tx, 0.0, ty)
        O3, Q3, G3 = (O[0], 0.0, O[1]), (Q[0], 0.0, Q[1]), (G[0], 0.0, G[1])
        link += [[Q3, P3], [P3, T3], [O3, T3]]
        cyl.append([G3, P3])
        piv += [O3, Q3, G3, P3, T3]
        keep.append(k)
    return np.asarray(keep, dtype=np.int64), link, cyl, np.asarray(piv, dtype=np.float64)
