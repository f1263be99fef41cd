"""Headless Rerun recording of a run (``.rrd``), readable without side files.

Two ways in:

* :func:`record_run` writes a finished :class:`~hydrobiped.runlog.RunLog` in
  one go (columnar ``send_columns``, no per-sample ``rr.log``).
* :class:`Recorder` records while the run goes (``add`` one sample at a time,
  buffered in numpy, sent every ``flush_every_s`` of simulated time).  Used as
  a context manager: on any exit, including ``KeyboardInterrupt``, it sends
  what it has, marks the recording ``complete`` or ``interrupted``, closes the
  file (footer written) and renames it onto the final name.

Files are written under a temporary name and renamed when closed, so the
final name never holds a half-written recording: :func:`record_run` writes to
``.NAME.XXXX.tmp`` (removed on error), :class:`Recorder` to ``NAME.partial``
(renamed onto ``NAME`` on close, including after an interrupt; if the process
is killed hard, ``NAME.partial`` stays behind and holds what was flushed).

Timeline ``sim_time`` (duration, ns) = simulation time.  Entity paths are the
module constants below (documented in the README); they are part of the file
format (``FORMAT``) and must not change without bumping it.  Scalars are
float64 so numbers survive the round trip; units are those in ``SIGNALS``.
3D poses are logged at ``pose_rate_hz`` (default 50 Hz), hydraulic signals at
the full log rate.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from hydrobiped.errors import UserError, atomic_path
from hydrobiped.runlog import COLUMNS, MODE_PRESSURE, JointLog, RunLog, error_stats

__all__ = ["record_run", "summarize_log", "Recorder", "make_blueprint", "SIGNALS",
           "FORMAT", "TIMELINE", "joint_entity", "SUMMARY_KEYS"]

# ---------------------------------------------------------------- format
FORMAT = "hydrobiped-recording/1"
APP_ID = "hydrobiped"
TIMELINE = "sim_time"

E_WORLD = "world"                        # 3D root (Z up)
E_BODIES = "world/bodies"                # world/bodies/<body>: Transform3D (world pose)
#                                          world/bodies/<body>/<geom>: static shape + local pose
E_CONTACTS = "world/contacts"            # Points3D, contact points
E_CONTACT_FORCES = "world/contact_forces"  # Arrows3D, force * CONTACT_FORCE_SCALE
E_ZMP = "world/zmp"                      # Points3D
E_SUPPORT = "world/support_polygon"      # LineStrips3D (closed)
E_BENCH_LINKAGE = "world/bench/linkage"  # LineStrips3D: input crank, coupler, output crank
E_BENCH_CYLINDER = "world/bench/cylinder"  # LineStrips3D: base pivot G -> rod end P
E_BENCH_PIVOTS = "world/bench/pivots"    # Points3D: O, Q, G, P, T
E_JOINTS = "joints"                      # joints/<joint>/<signal group> (SIGNALS)
E_TIME = "run/t_s"                       # exact float64 sample time (s), for scoring
E_META = "meta"
E_META_FORMAT = "meta/format"            # TextDocument FORMAT
E_META_RUN = "meta/run"                  # TextDocument JSON: kind, window, joints, entity names
E_META_INFO = "meta/info"                # TextDocument JSON: RunLog.meta (all of it)
E_META_SUMMARY = "meta/summary"          # TextDocument JSON: RunLog.summary (run's own)
E_META_STATUS = "meta/status"            # TextDocument: recording / complete / interrupted ...
E_META_OVERVIEW = "meta/overview"        # TextDocument markdown: status, short meta, summary
E_META_TEXT = "meta/text"                # meta/text/<key>: TextDocument per multi-line meta value

CONTACT_FORCE_SCALE = 1e-3               # m of arrow per N
FLOOR_RGBA = (0.42, 0.46, 0.5, 1.0)      # colour of planes (floors) in the 3D view
_DEG = 180.0 / math.pi
_NAN = float("nan")


@dataclass(frozen=True)
class Signal:
    """One time-series entity per joint: ``joints/<joint>/<path>``, one row
    per sample holding ``len(fields)`` float64 values = SI value * scale."""
    path: str
    fields: tuple[str, ...]
    scale: float
    unit: str
    names: tuple[str, ...]


# "error" is derived: theta_demand - theta.
SIGNALS: tuple[Signal, ...] = (
    Signal("pressure", ("p_a", "p_b", "p_cap", "p_rod"), 1e-6, "MPa",
           ("p_A", "p_B", "p_cap", "p_rod")),
    Signal("poppet", ("poppet_y", "poppet_y_pred"), 1e3, "mm",
           ("y plant", "y predicted")),
    Signal("mode", ("mode",), 1.0, "0 = flow, 1 = pressure", ("mode",)),
    Signal("valves", ("valve_1a", "valve_1b"), 1.0, "opening 0..1", ("valve 1a", "valve 1b")),
    Signal("pump", ("pump_speed_cmd", "pump_speed"), 1.0, "rpm", ("command", "actual")),
    Signal("cylinder/x", ("x",), 1e3, "mm", ("x",)),
    Signal("cylinder/force", ("force",), 1.0, "N", ("force",)),
    Signal("angle", ("theta_demand", "theta"), _DEG, "deg", ("demand", "actual")),
    Signal("error", ("error",), _DEG, "deg", ("demand - actual",)),
)
JOINT_FIELDS = tuple(JointLog.__dataclass_fields__)   # SI fields of a JointLog

# Every joint of a walk (RunLog.robot["joint_series"]): angle (demand, actual)
# and torque.  Hydraulic joints take only the torque from here (their angle is
# in SIGNALS); the others are logged at ``joint_rate_hz``.
JOINT_SERIES: tuple[Signal, ...] = (
    Signal("angle", ("theta_demand", "theta"), _DEG, "deg", ("demand (deg)", "actual (deg)")),
    Signal("torque", ("tau",), 1.0, "N m", ("torque (N m)",)),
)
# fixed colours, so the compact panel needs no legends
JOINT_SERIES_COLORS = {"angle": [(150, 150, 150), (40, 110, 200)], "torque": [(220, 120, 30)]}

_SAFE = re.compile(r"[^A-Za-z0-9_\-.]")


def entity_name(name: str) -> str:
    """Entity-path part for a joint / body / geom name (unsafe chars -> _)."""
    s = _SAFE.sub("_", str(name))
    return s or "_"


def joint_entity(joint: str, signal: str | None = None) -> str:
    base = f"{E_JOINTS}/{entity_name(joint)}"
    return base if signal is None else f"{base}/{signal}"


# ---------------------------------------------------------------- summary
# One place for the summary keys: summarize_log (in memory) and
# review.summarize_recording (from the file) both go through _summary().
K_MAX_ERR = "max_err_deg"
K_RMS_ERR = "rms_err_deg"
K_PRESSURE_TIME = "pressure_mode_time_s"
K_SWITCHES = "mode_switches"
K_PEAK = "peak_pressure_mpa"
K_PEAK_FIELDS = ("p_a", "p_b", "p_cap", "p_rod")
K_WALK_MAX = "hip_pitch_max_err_deg"
K_WALK_RMS = "hip_pitch_rms_err_deg"
K_FELL = "fell"
K_STEPS = "steps_completed"
SUMMARY_KEYS = {
    "run": ("kind", "duration_s", "samples", "window_s", "joints"),
    "joint": (K_MAX_ERR, K_RMS_ERR, K_PRESSURE_TIME, K_SWITCHES, K_PEAK),
    "walk": (K_WALK_MAX, K_WALK_RMS, K_FELL, K_STEPS),
}


def _side(joint: str) -> str:
    """Walk joints "left"/"left_hip_pitch"/... -> "left" (else the name)."""
    for s in ("left", "right"):
        if joint == s or joint.startswith(s + "_") or joint.startswith(s):
            return s
    return joint


def _nanmax(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=np.float64)
    ok = np.isfinite(a)
    return float(a[ok].max()) if ok.any() else float("nan")


def joint_summary(t: np.ndarray, j: JointLog, window) -> dict:
    mx, rms = error_stats(t, j.error, window)
    mode = np.asarray(j.mode)
    dt = np.diff(t)
    press = (mode[:-1] == MODE_PRESSURE) if mode.size > 1 else np.zeros(0, bool)
    return {
        K_MAX_ERR: mx,
        K_RMS_ERR: rms,
        K_PRESSURE_TIME: float(dt[press].sum()) if dt.size else 0.0,   # sample-and-hold
        K_SWITCHES: int(np.count_nonzero(np.diff(mode.astype(np.int64)))) if mode.size else 0,
        K_PEAK: {k: _nanmax(getattr(j, k)) / 1e6 for k in K_PEAK_FIELDS},
    }


def summarize_log(log: RunLog) -> dict:
    """Summary numbers of a run, from its in-memory :class:`RunLog`.

    Keys: ``kind``, ``duration_s``, ``samples``, ``window_s``, ``joints``
    ({joint: {max_err_deg, rms_err_deg (over the window), pressure_mode_time_s,
    mode_switches, peak_pressure_mpa {p_a, p_b, p_cap, p_rod}} (whole run)}).
    Bench runs with one joint also carry that joint's keys at top level.
    Walks add ``hip_pitch_max_err_deg`` / ``hip_pitch_rms_err_deg``
    ({"left": .., "right": ..}) and ``fell``, ``steps_completed`` (from the
    run's own ``summary``; None if it did not say).
    """
    t = np.asarray(log.t, dtype=np.float64)
    joints = {name: joint_summary(t, j, log.window) for name, j in log.joints.items()}
    out: dict[str, Any] = {
        "kind": log.kind,
        "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
        "samples": int(t.size),
        "window_s": [float(log.window[0]), float(log.window[1])],
        "joints": joints,
    }
    if log.kind == "walk":
        out[K_WALK_MAX] = {_side(n): s[K_MAX_ERR] for n, s in joints.items()}
        out[K_WALK_RMS] = {_side(n): s[K_RMS_ERR] for n, s in joints.items()}
        out[K_FELL] = log.summary.get(K_FELL)
        out[K_STEPS] = log.summary.get(K_STEPS)
    elif len(joints) == 1:
        out.update(next(iter(joints.values())))
    return out


# ---------------------------------------------------------------- helpers
def _json(obj: Any) -> str:
    def default(o):
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, (Path, os.PathLike)):
            return str(o)
        return repr(o)
    return json.dumps(obj, default=default, indent=1, sort_keys=False)


def _ns(t: np.ndarray) -> np.ndarray:
    """Seconds -> timedelta64[ns], rounded (rerun truncates floats)."""
    ns = np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    return ns.astype("timedelta64[ns]")


def _downsample(t: np.ndarray, rate_hz: float | None) -> np.ndarray:
    """Indices of the first sample in each 1/rate bin (and the last sample)."""
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if not rate_hz or rate_hz <= 0:
        return np.arange(n)
    b = np.floor((np.asarray(t) - t[0]) * rate_hz + 1e-9).astype(np.int64)
    idx = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
    if idx[-1] != n - 1:
        idx = np.r_[idx, n - 1]
    return idx


# Default eye of a walk's 3D view, world coordinates at the start (the
# walk starts with the pelvis above the origin, 0.89 m up): 2.6 m ahead and
# to the right of the robot, a little above it, looking at its hips.  The
# viewer then moves the eye with the tracked entity (the pelvis).
WALK_EYE = (2.0, -1.6, 1.1)
WALK_LOOK = (0.0, 0.0, 0.75)


def _hydraulic_tab(j: str):
    e = joint_entity(j)
    return _rrb().Vertical(
        _ts(f"{e}/angle", f"{j}: joint angle (deg)"),
        _ts(f"{e}/error", f"{j}: joint error (deg)"),
        _ts(f"{e}/torque", f"{j}: joint torque (N m)"),
        _ts(f"{e}/cylinder/force", f"{j}: cylinder force (N)"),
        _ts(f"{e}/pressure", f"{j}: pressures (MPa)"),
        _ts(f"{e}/poppet", f"{j}: poppet y (mm)"),
        _ts(e, f"{j}: mode (1 = pressure), valves", [f"{e}/mode", f"{e}/valves"]),
        _ts(f"{e}/pump", f"{j}: pump speed (rpm)"),
        _ts(f"{e}/cylinder/x", f"{j}: cylinder x (mm)"),
        name=str(j))


_SHORT = (("left_", "L "), ("right_", "R "), ("_yaw", " Y"), ("_roll", " R"),
          ("_pitch", " P"), ("_", " "))


def _short(joint: str) -> str:
    """Plot title of a joint, short enough for a small plot:
    "left_ankle_pitch" -> "L ankle P" (Y, R, P: yaw, roll, pitch)."""
    for a, b in _SHORT:
        joint = joint.replace(a, b)
    return joint


def _other_joints_tab(names):
    """Compact panel: one small plot per joint, angles (demand grey, actual
    blue) above, torques (orange) below; no legends (fixed colours)."""
    rrb = _rrb()
    cols = 4
    angles = rrb.Grid(*[_ts(joint_entity(j, "angle"), f"{_short(j)} °", legend=False)
                        for j in names], grid_columns=cols, name="angles (deg)")
    torques = rrb.Grid(*[_ts(joint_entity(j, "torque"), f"{_short(j)} Nm", legend=False)
                         for j in names], grid_columns=cols, name="torques (N m)")
    return rrb.Vertical(angles, torques, name="other joints")


def _rrb():
    import rerun.blueprint as rrb
    return rrb


def _ts(origin: str, name: str, contents=None, legend: bool = True):
    rrb = _rrb()
    kw = {} if legend else {"plot_legend": rrb.PlotLegend(visible=False)}
    if contents is None:
        return rrb.TimeSeriesView(origin=origin, name=name, **kw)
    return rrb.TimeSeriesView(origin=origin, contents=contents, name=name, **kw)


def _view3d(kind: str, track: str | None):
    rrb = _rrb()
    if kind != "walk" or not track:
        return rrb.Spatial3DView(origin=E_WORLD, name="robot" if kind == "walk" else "bench")
    eye = rrb.EyeControls3D(kind=rrb.components.Eye3DKind.Orbital, position=WALK_EYE,
                            look_target=WALK_LOOK, eye_up=(0.0, 0.0, 1.0),
                            tracking_entity=track)
    return rrb.Spatial3DView(origin=E_WORLD, name="robot (follows the pelvis)",
                             eye_controls=eye)


def make_blueprint(kind: str, joint_names: Iterable[str], other_joints: Iterable[str] = (),
                   track: str | None = None):
    """Default layout: 3D view (walks: the eye frames the robot and follows
    ``track``, the pelvis entity) + run page left; right one tab per
    hydraulic joint (angle, error, torque, cylinder force, pressures, poppet,
    mode & valves, pump, cylinder x) and one compact tab for the other
    joints (angle and torque of each)."""
    rrb = _rrb()
    tabs = [_hydraulic_tab(j) for j in joint_names]
    other = list(other_joints)
    if other:
        tabs.append(_other_joints_tab(other))
    left = rrb.Vertical(_view3d(kind, track),
                        rrb.TextDocumentView(origin=E_META_OVERVIEW, name="run"),
                        row_shares=[3, 1])
    right = rrb.Tabs(*tabs) if tabs else rrb.TextDocumentView(origin=E_META_INFO)
    panels = [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]
    if kind == "walk":      # a walk plays on open, in a loop, the eye following it
        panels.append(rrb.TimePanel(state="collapsed", timeline=TIMELINE,
                                    play_state="playing", loop_mode="all"))
    else:
        panels.append(rrb.TimePanel(state="collapsed"))
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[1, 1]), *panels)


# ---------------------------------------------------------------- imports
_PANDAS_FREE = False


def pandas_free_arrow() -> None:
    """Let the recording's first pyarrow conversion skip importing pandas.

    pyarrow imports pandas (about 0.2 s, a quarter of a walk's recording
    cost) the first time it converts any array, only to ask whether the
    input is a pandas object; a recording passes numpy arrays only.  After
    this call, the writer makes that one probe see no pandas (an import hook
    that refuses ``pandas`` during one tiny conversion), so pyarrow goes on
    as if pandas were not installed.  (With pyarrow 26 a later explicit
    ``import pandas`` still gives working ``Table.to_pandas``.)  To be safe,
    only a command-line process that records and then exits calls it
    (``cli``, commands ``walk`` and ``bench``); library users and the test
    suite keep pyarrow's default.  Without effect if pandas is already
    imported."""
    global _PANDAS_FREE
    _PANDAS_FREE = True


class _NoPandas:
    """Import hook: ``import pandas`` raises ImportError while installed."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("pandas is not imported by a hydrobiped recording")
        return None


def _import_rerun():
    import rerun as rr
    if _PANDAS_FREE and "pandas" not in sys.modules:
        import pyarrow as pa
        sys.meta_path.insert(0, _NoPandas)
        try:
            pa.array(np.zeros(1, dtype=bool))   # pyarrow's one pandas probe
        finally:
            sys.meta_path.remove(_NoPandas)
    return rr


_MODELS: dict = {}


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


# ---------------------------------------------------------------- writer
class _Writer:
    """Low-level: one open RecordingStream writing to a file."""

    def __init__(self, path: Path, kind: str, joint_names: list[str], meta: dict,
                 window, mjcf=None, series_joints=()):
        rr = _import_rerun()
        self.rr = rr
        self.kind = kind
        self.meta = dict(meta or {})
        self.joint_names = list(joint_names)
        self.series_joints = list(series_joints)      # every joint with angle / torque
        self.other_joints = [j for j in self.series_joints if j not in self.joint_names]
        self.scene = MjScene(mjcf) if mjcf else None
        self.fourbar = _bench_fourbar(self.meta) if kind == "bench" else None
        self.rec = rr.RecordingStream(APP_ID, send_properties=False)
        bp = make_blueprint(kind, self.joint_names, self.other_joints, track=self._root_entity())
        self.rec.save(str(path), default_blueprint=bp)
        self.window = window
        self._static(window)

    def _root_entity(self) -> str | None:
        """Entity of the model's first moving body (the pelvis), for the eye."""
        if self.scene is None or not self.scene.moving:
            return None
        return f"{E_BODIES}/{self.scene.body_names[self.scene.moving[0]]}"

    # -- static part
    def _static(self, window) -> None:
        rr, rec = self.rr, self.rec
        rec.log(E_META_FORMAT, rr.TextDocument(FORMAT), static=True)
        rec.log(E_META_STATUS, rr.TextDocument("recording"), static=True)
        self.log_overview("recording", None)
        rec.log(E_META_INFO, rr.TextDocument(_json(self.meta)), static=True)
        for k, v in self.meta.items():
            if isinstance(v, str) and ("\n" in v or len(v) > 80):
                media = "text/markdown" if k.endswith(".md") else "text/plain"
                rec.log(f"{E_META_TEXT}/{entity_name(k)}", rr.TextDocument(v, media_type=media),
                        static=True)
        self.log_run_info(window)
        rec.log(E_WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        skipped = []
        if self.scene is not None:
            skipped = self.scene.log_static(rec)
        if skipped:
            rec.log(f"{E_META_TEXT}/skipped_geoms", rr.TextDocument("\n".join(skipped)),
                    static=True)
        for j in self.joint_names:
            for s in SIGNALS:
                rec.log(joint_entity(j, s.path), rr.SeriesLines(names=list(s.names)),
                        static=True)
        for j in self.series_joints:
            for s in JOINT_SERIES:
                if j in self.joint_names and s.path == "angle":
                    continue                         # SIGNALS' angle: already named
                rec.log(joint_entity(j, s.path),
                        rr.SeriesLines(names=list(s.names), colors=JOINT_SERIES_COLORS[s.path]),
                        static=True)
        rec.log(E_TIME, rr.SeriesLines(names=["t (s)"], visible_series=[False]), static=True)

    def log_run_info(self, window, extra: dict | None = None) -> None:
        info = {"format": FORMAT, "kind": self.kind,
                "window_s": [float(window[0]), float(window[1])] if window else None,
                "timeline": TIMELINE,
                "joints": {j: joint_entity(j) for j in self.joint_names},
                "signals": {s.path: {"fields": list(s.fields), "unit": s.unit,
                                     "scale_from_si": s.scale} for s in SIGNALS},
                "other_joints": {j: joint_entity(j) for j in self.other_joints},
                "joint_series": {s.path: {"fields": list(s.fields), "unit": s.unit,
                                          "scale_from_si": s.scale} for s in JOINT_SERIES},
                **(extra or {})}
        self.rec.log(E_META_RUN, self.rr.TextDocument(_json(info)), static=True)

    def log_overview(self, status: str, numbers: dict | None) -> None:
        """Human-readable page for the viewer (not read back by review)."""
        lines = [f"# hydrobiped {self.kind} run", "", f"**status:** {status}", ""]
        for k, v in self.meta.items():
            if not (isinstance(v, str) and ("\n" in v or len(v) > 80)):
                lines.append(f"- **{k}:** `{v}`")
        if numbers:
            lines += ["", "## summary (from the logged signals)", "", "```json",
                      _json(numbers), "```"]
        self.rec.log(E_META_OVERVIEW, self.rr.TextDocument("\n".join(lines),
                                                           media_type="text/markdown"),
                     static=True)

    def log_summary(self, summary: dict) -> None:
        self.rec.log(E_META_SUMMARY, self.rr.TextDocument(_json(summary)), static=True)

    # -- time series
    def _scalar_column(self, flat: np.ndarray, k: int):
        """Scalars column, k float64 values per row (rr.ComponentColumn
        directly: 5x cheaper than Scalars.columns().partition())."""
        rr = self.rr
        return rr.ComponentColumn(rr.Scalars.descriptor_scalars(),
                                  rr.components.ScalarBatch(flat),
                                  lengths=np.full(len(flat) // k, k))

    def joint_columns(self, t: np.ndarray, joints: dict[str, np.ndarray]) -> None:
        """``joints[name]`` is an (n, len(JOINT_FIELDS)) SI array."""
        rr, rec = self.rr, self.rec
        if len(t) == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=_ns(t))]
        rec.send_columns(E_TIME, indexes=idx,
                         columns=[self._scalar_column(np.asarray(t, np.float64), 1)])
        col = {f: i for i, f in enumerate(JOINT_FIELDS)}
        for name, arr in joints.items():
            for s in SIGNALS:
                if s.fields == ("error",):
                    v = (arr[:, col["theta_demand"]] - arr[:, col["theta"]])[:, None]
                else:
                    v = arr[:, [col[f] for f in s.fields]]
                v = np.ascontiguousarray(v * s.scale, dtype=np.float64)
                rec.send_columns(joint_entity(name, s.path), indexes=idx,
                                 columns=[self._scalar_column(v.ravel(), len(s.fields))])

    def joint_series_columns(self, t: np.ndarray, series: dict, rate_hz: float) -> None:
        """Angle / torque of every joint in ``series`` (names, theta,
        theta_demand, tau: (n, nj) SI arrays on ``t``): hydraulic joints
        their torque at the full rate, the others both at ``rate_hz``."""
        rr, rec = self.rr, self.rec
        t = np.asarray(t, dtype=np.float64)
        if len(t) == 0:
            return
        full = [rr.TimeColumn(TIMELINE, duration=_ns(t))]
        sel = _downsample(t, rate_hz)
        slow = [rr.TimeColumn(TIMELINE, duration=_ns(t[sel]))]
        for i, name in enumerate(series["names"]):
            hyd = name in self.joint_names
            rows, idx = (slice(None), full) if hyd else (sel, slow)
            for s in JOINT_SERIES:
                if hyd and s.path == "angle":
                    continue
                v = np.stack([np.asarray(series[f], np.float64)[rows, i] for f in s.fields], 1)
                v = np.ascontiguousarray(v * s.scale)
                rec.send_columns(joint_entity(name, s.path), indexes=idx,
                                 columns=[self._scalar_column(v.ravel(), len(s.fields))])

    # -- 3D
    def robot_frames(self, t: np.ndarray, qpos=None, contacts=None, zmp=None,
                     support=None) -> None:
        rr, rec = self.rr, self.rec
        if len(t) == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=_ns(t))]
        if qpos is not None and self.scene is not None:
            pos, quat = self.scene.poses(qpos)
            for i, b in enumerate(self.scene.moving):
                cols = [rr.ComponentColumn(rr.Transform3D.descriptor_translation(),
                                           rr.components.Translation3DBatch(pos[:, i])),
                        rr.ComponentColumn(rr.Transform3D.descriptor_quaternion(),
                                           rr.components.RotationQuatBatch(quat[:, i]))]
                rec.send_columns(f"{E_BODIES}/{self.scene.body_names[b]}", indexes=idx,
                                 columns=cols)
        if contacts is not None:
            ps, fs, ln = [], [], []
            for fr in contacts:
                if fr is None or len(fr) == 0:
                    ln.append(0)
                    continue
                p, f = (np.asarray(a, np.float64).reshape(-1, 3) for a in fr)
                ps.append(p)
                fs.append(f)
                ln.append(len(p))
            P = np.concatenate(ps) if ps else np.zeros((0, 3))
            F = np.concatenate(fs) if fs else np.zeros((0, 3))
            rec.send_columns(E_CONTACTS, indexes=idx,
                             columns=rr.Points3D.columns(positions=P).partition(ln))
            rec.send_columns(E_CONTACT_FORCES, indexes=idx,
                             columns=rr.Arrows3D.columns(origins=P,
                                                         vectors=F * CONTACT_FORCE_SCALE
                                                         ).partition(ln))
        if zmp is not None:
            z = np.asarray(zmp, np.float64)
            if z.ndim == 2 and z.shape[1] == 2:
                z = np.c_[z, np.zeros(len(z))]
            ok = np.isfinite(z).all(axis=1)
            rec.send_columns(E_ZMP, indexes=idx,
                             columns=rr.Points3D.columns(positions=z[ok]).partition(ok.astype(int)))
        if support is not None:
            strips, ln = [], []
            for poly in support:
                p = np.asarray(poly if poly is not None else np.zeros((0, 3)), np.float64)
                if p.ndim == 2 and p.shape[1] == 2:
                    p = np.c_[p, np.zeros(len(p))]
                if len(p) >= 2:
                    strips.append(np.concatenate((p, p[:1])))     # closed
                    ln.append(1)
                else:
                    ln.append(0)
            rec.send_columns(E_SUPPORT, indexes=idx, columns=[_strips_column(rr, strips, ln)])

    def bench_frames(self, t: np.ndarray, theta: np.ndarray) -> None:
        rr, rec = self.rr, self.rec
        keep, link, cyl, piv = _bench_columns(self.fourbar, t, theta)
        if keep.size == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=_ns(np.asarray(t)[keep]))]
        n = keep.size
        rec.send_columns(E_BENCH_LINKAGE, indexes=idx,
                         columns=rr.LineStrips3D.columns(strips=link).partition(np.full(n, 3)))
        rec.send_columns(E_BENCH_CYLINDER, indexes=idx,
                         columns=rr.LineStrips3D.columns(strips=cyl).partition(np.ones(n, int)))
        rec.send_columns(E_BENCH_PIVOTS, indexes=idx,
                         columns=rr.Points3D.columns(positions=piv).partition(np.full(n, 5)))

    def close(self, status: str) -> None:
        rr, rec = self.rr, self.rec
        rec.flush()
        rec.log(E_META_STATUS, rr.TextDocument(status), static=True)
        rec.flush()
        rec.disconnect()


def _strips_column(rr, strips: list, lengths: list):
    """The ``LineStrips3D`` strips column of ``strips`` ((k_i, 3) arrays of
    any lengths), ``lengths[f]`` strips in frame f: the Arrow list array
    rerun builds, made in one go (``LineStrips3D.columns`` converts a list
    of strips one by one: about 50 us each, 900 per walk)."""
    import pyarrow as pa
    typ = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    pts = np.concatenate(strips) if strips else np.zeros((0, 3))
    offsets = np.zeros(len(strips) + 1, dtype=np.int32)
    np.cumsum([len(s) for s in strips], out=offsets[1:])
    flat = pa.array(np.ascontiguousarray(pts, dtype=np.float32).ravel(), type=pa.float32())
    inner = pa.FixedSizeListArray.from_arrays(flat, type=typ.value_type)
    arr = pa.ListArray.from_arrays(pa.array(offsets), inner, type=typ)
    return rr.ComponentColumn(rr.LineStrips3D.descriptor_strips(),
                              rr.components.LineStrip3DBatch(arr), lengths=np.asarray(lengths))


def _joint_matrix(j: JointLog, n: int) -> np.ndarray:
    a = np.empty((n, len(JOINT_FIELDS)))
    for i, f in enumerate(JOINT_FIELDS):
        v = np.asarray(getattr(j, f), dtype=np.float64)
        if v.shape != (n,):
            raise UserError(f"recording: joint signal {f!r} has shape {v.shape}, expected ({n},)")
        a[:, i] = v
    return a


def _frames_of(robot: dict, t: np.ndarray):
    """3D frame time base: robot["t3d"] if given, else the log times."""
    t3d = robot.get("t3d")
    return np.asarray(t3d if t3d is not None else t, dtype=np.float64)


def _pick(seq, idx, n_expected):
    """Subsample a per-frame sequence (array or list) if its length fits."""
    if seq is None or len(seq) != n_expected:
        return None
    if isinstance(seq, np.ndarray):
        return seq[idx]
    return [seq[i] for i in idx]


def _chmod_default(path) -> None:
    """mkstemp files are 0600; give the recording the usual umask permissions."""
    mask = os.umask(0)
    os.umask(mask)
    try:
        os.chmod(path, 0o666 & ~mask)
    except OSError:
        pass


def record_run(log: RunLog, path, *, pose_rate_hz: float = 50.0,
               joint_rate_hz: float = 200.0) -> dict:
    """Write ``log`` as a Rerun recording at ``path`` (atomically: temp file,
    then rename).  3D poses at ``pose_rate_hz`` (<= 0: every frame); the
    angle and torque of the non-hydraulic joints (``log.robot["joint_series"]``:
    ``names`` and (n, nj) arrays ``theta``, ``theta_demand``, ``tau`` in rad
    and N m on ``log.t``, NaN where a joint has none) at ``joint_rate_hz``.
    A log whose ``meta["interrupted"]`` is true is marked interrupted.
    Returns ``{"path": str, "bytes": int}``."""
    t = np.asarray(log.t, dtype=np.float64)
    n = t.size
    mats = {name: _joint_matrix(j, n) for name, j in log.joints.items()}
    robot = log.robot or {}
    mjcf = robot.get("mjcf")
    series = robot.get("joint_series")
    with atomic_path(path) as tmp:
        w = _Writer(tmp, log.kind, list(log.joints), log.meta, log.window, mjcf=mjcf,
                    series_joints=series["names"] if series else ())
        try:
            w.log_summary(log.summary)
            w.joint_columns(t, mats)
            if series:
                w.joint_series_columns(t, series, joint_rate_hz)
            if robot:
                tf = _frames_of(robot, t)
                sel = _downsample(tf, pose_rate_hz)
                qpos = robot.get("qpos")
                qsel = np.asarray(qpos)[sel] if qpos is not None and len(qpos) == len(tf) else None
                tc = robot.get("t_contacts")
                if tc is not None:
                    # contacts / support polygon sampled on their own time base
                    tc = np.asarray(tc, dtype=np.float64)
                    sc = _downsample(tc, pose_rate_hz)
                    w.robot_frames(tc[sc], contacts=_pick(robot.get("contacts"), sc, len(tc)),
                                   support=_pick(robot.get("support_polygon"), sc, len(tc)))
                    robot = {k: v for k, v in robot.items()
                             if k not in ("contacts", "support_polygon")}
                w.robot_frames(tf[sel], qpos=qsel,
                               contacts=_pick(robot.get("contacts"), sel, len(tf)),
                               zmp=_pick(None if robot.get("zmp") is None
                                         else np.asarray(robot["zmp"]), sel, len(tf)),
                               support=_pick(robot.get("support_polygon"), sel, len(tf)))
                # per-sample ZMP/support given at the log rate while qpos is slower
                if len(tf) != n:
                    s2 = _downsample(t, pose_rate_hz)
                    z = robot.get("zmp")
                    w.robot_frames(t[s2], zmp=_pick(None if z is None else np.asarray(z), s2, n),
                                   support=_pick(robot.get("support_polygon"), s2, n),
                                   contacts=_pick(robot.get("contacts"), s2, n))
                from hydrobiped.record.push import send_push   # issue 15: push arrow
                send_push(w.rec, robot.get("push"))
            elif log.kind == "bench" and log.joints:
                j0 = next(iter(log.joints.values()))
                sel = _downsample(t, pose_rate_hz)
                w.bench_frames(t[sel], np.asarray(j0.theta, np.float64)[sel])
        except BaseException:
            try:
                w.rec.disconnect()
            finally:
                raise
        status = "complete"
        if log.meta.get("interrupted"):
            status = f"interrupted at t = {t[-1]:.3f} s (KeyboardInterrupt)" if n else \
                "interrupted"
        w.log_overview(status, summarize_log(log))
        w.close(status)
        _chmod_default(tmp)
    p = Path(path)
    return {"path": str(p), "bytes": p.stat().st_size}


# ---------------------------------------------------------------- streaming
class Recorder:
    """Incremental recording for a run in progress.

    ::

        with Recorder("walk.rrd", kind="walk", meta=meta, window=(1.0, 20.0),
                      mjcf="models/wabian.xml") as rec:
            for k in ...:
                rec.add(t, {"left": {"p_a": .., "theta": .., ...}, "right": {...}},
                        qpos=d.qpos)          # qpos kept at pose_rate_hz only
            rec.set_summary(result.summary())

    ``add`` takes a dict per joint of SI scalars named like the
    :class:`~hydrobiped.runlog.JointLog` fields (missing ones: NaN; mode 0/1).
    Buffered samples are sent every ``flush_every_s`` of simulated time.  The
    file is written as ``PATH.partial`` and renamed onto ``PATH`` by
    :meth:`close` (called by ``__exit__`` on every exit, including
    ``KeyboardInterrupt``: the recording is then complete up to the
    interrupt and ``meta/status`` says ``interrupted at t = ... s``).
    """

    def __init__(self, path, *, kind: str, meta: dict | None = None,
                 window: tuple[float, float] | None = None, joint_names=None,
                 mjcf=None, pose_rate_hz: float = 50.0, flush_every_s: float = 0.5,
                 capacity: int = 4096):
        self.path = Path(path)
        directory = self.path.parent if str(self.path.parent) else Path(".")
        if not directory.is_dir():
            raise UserError(f"{self.path}: output directory {directory} does not exist")
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.kind = kind
        self.meta = dict(meta or {})
        self.window = tuple(window) if window is not None else None
        self.mjcf = mjcf
        self.pose_rate_hz = pose_rate_hz
        self.flush_every_s = flush_every_s
        self.capacity = capacity
        self.summary: dict = {}
        self._joint_names = list(joint_names) if joint_names else None
        self._w: _Writer | None = None
        self._closed = False
        self._t0 = None
        self._reset_buffers()
        self._next_flush = None
        self._next_pose = None
        self._last_t = None
        self._n_total = 0
        if self._joint_names is not None:
            self._open()

    # -- internals
    def _reset_buffers(self):
        self._t = np.empty(self.capacity)
        self._buf = {}
        self._n = 0
        self._pose_t, self._qpos, self._contacts, self._zmp, self._support = [], [], [], [], []
        self._has_contacts = self._has_zmp = self._has_support = False

    def _open(self):
        self._w = _Writer(self.partial, self.kind, self._joint_names, self.meta,
                          self.window or (-math.inf, math.inf), mjcf=self.mjcf)
        for j in self._joint_names:
            self._buf[j] = np.full((self.capacity, len(JOINT_FIELDS)), np.nan)

    def add(self, t: float, joints: dict[str, dict], qpos=None, *, contacts=None,
            zmp=None, support_polygon=None) -> None:
        if self._closed:
            raise RuntimeError("Recorder is closed")
        if self._w is None:
            self._joint_names = list(joints)
            self._open()
        t = float(t)
        if self._t0 is None:
            self._t0 = t
            self._next_flush = t + self.flush_every_s
            self._next_pose = t
        n = self._n
        self._t[n] = t
        buf = self._buf
        for name, sig in joints.items():
            try:
                buf[name][n] = [sig.get(f, _NAN) for f in JOINT_FIELDS]
            except KeyError:
                raise UserError(f"recording: joint {name!r} was not in the first sample") from None
            except (TypeError, ValueError):   # None or non-numbers somewhere
                buf[name][n] = [_NAN if sig.get(f) is None else float(sig[f])
                                for f in JOINT_FIELDS]
        self._n = n + 1
        self._last_t = t
        self._n_total += 1
        want_pose = qpos is not None or contacts is not None or zmp is not None \
            or support_polygon is not None or self.kind == "bench"
        if want_pose and t >= self._next_pose - 1e-12:
            rate = self.pose_rate_hz
            self._next_pose = (self._next_pose + 1.0 / rate) if rate and rate > 0 else t
            while rate and rate > 0 and self._next_pose <= t:
                self._next_pose += 1.0 / rate
            self._pose_t.append(t)
            self._qpos.append(None if qpos is None else np.array(qpos, dtype=np.float64))
            self._contacts.append(contacts)
            self._zmp.append(zmp)
            self._support.append(support_polygon)
            self._has_contacts |= contacts is not None
            self._has_zmp |= zmp is not None
            self._has_support |= support_polygon is not None
        if self._n >= self.capacity or t >= self._next_flush:
            self.flush()

    def flush(self, sync: bool = False) -> None:
        """Send the buffered samples to the file (``sync``: wait until they
        are written; the automatic flushes do not wait).

        The buffers are taken (and cleared) before sending, so an interrupt
        in the middle of a flush never sends a block twice; at worst the
        block being sent is partly in the file (review then keeps only the
        samples present in every signal)."""
        if self._w is None or self._n == 0:
            if sync and self._w is not None:
                self._w.rec.flush()
            return
        n = self._n
        t = self._t[:n].copy()
        cols = {j: b[:n].copy() for j, b in self._buf.items()}
        pose_t, qposs = self._pose_t, self._qpos
        contacts, zmps, supports = self._contacts, self._zmp, self._support
        self._n = 0
        self._pose_t, self._qpos, self._contacts, self._zmp, self._support = [], [], [], [], []
        if self._last_t is not None:
            self._next_flush = self._last_t + self.flush_every_s
        w = self._w
        w.joint_columns(t, cols)
        if pose_t:
            pt = np.asarray(pose_t)
            if self.kind == "bench":
                th = np.interp(pt, t, cols[self._joint_names[0]][:, JOINT_FIELDS.index("theta")])
                w.bench_frames(pt, th)
            else:
                have_q = np.array([x is not None for x in qposs])
                if have_q.any():
                    w.robot_frames(pt[have_q], qpos=np.asarray([x for x in qposs if x is not None]))
                zmp = None
                if self._has_zmp:
                    zmp = np.array([np.full(3, np.nan) if v is None else
                                    np.r_[np.asarray(v, float).ravel(), 0.0, 0.0, 0.0][:3]
                                    for v in zmps])
                w.robot_frames(pt, contacts=contacts if self._has_contacts else None, zmp=zmp,
                               support=supports if self._has_support else None)
        if sync:
            w.rec.flush()

    def set_summary(self, summary: dict) -> None:
        self.summary = dict(summary)

    def set_window(self, window) -> None:
        self.window = tuple(window)

    def close(self, status: str = "complete") -> dict:
        """Flush, mark ``status``, close the file and rename it onto ``path``."""
        if self._closed:
            return {"path": str(self.path), "bytes": self.path.stat().st_size}
        if self._w is None:
            self._joint_names = []
            self._open()
        try:
            self.flush()
            w = self._w
            w.log_summary(self.summary)
            t_end = self._last_t
            window = self.window or ((self._t0, t_end) if self._t0 is not None else (0.0, 0.0))
            w.log_run_info(window, {"samples": self._n_total})
            w.log_overview(status, self.summary or None)
            w.close(status)
        finally:
            self._closed = True
        os.replace(self.partial, self.path)
        return {"path": str(self.path), "bytes": self.path.stat().st_size}

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if self._closed:
            return False
        if exc_type is None:
            self.close("complete")
        else:
            where = f" at t = {self._last_t:.6f} s" if self._last_t is not None else ""
            why = "KeyboardInterrupt" if issubclass(exc_type, KeyboardInterrupt) \
                else f"{exc_type.__name__}: {exc}"
            try:
                self.close(f"interrupted{where} ({why})")
            except Exception:  # noqa: BLE001 - never mask the original exception
                pass
        return False


# ---------------------------------------------------------------- diagnosis
def _measured_joint(ds, u: np.ndarray) -> JointLog:
    """A dataset's measured signals as a joint log, SI (through the one column
    map, ``runlog.COLUMNS``); what the data do not hold is nan."""
    j = JointLog.empty(ds.t.size)
    for c in COLUMNS:
        if c.log is not None and c.name in ds.columns:
            setattr(j, c.log, ds.columns[c.name] / c.scale)
    j.pump_speed_cmd, j.valve_1a, j.valve_1b = u[:, 0].copy(), u[:, 1].copy(), u[:, 2].copy()
    j.theta_demand = j.theta            # a dataset's demand is what it measured
    j.poppet_y = np.full(ds.t.size, np.nan)   # not a measured signal of the bench
    return j


def record_diagnosis(path, ds, diagnosis, nominal_model, *, pose_rate_hz: float = 50.0) -> dict:
    """Record a diagnosis: the measured channels and the nominal and extended
    models' replays of the same inputs, as three "joints" of one bench log
    (``measured``, ``nominal``, ``extended``).  For ``nominal`` and
    ``extended`` the joint "demand" is the *measured* angle, so their joint
    error is the model's residual and ``review`` reports it.  The diagnosis
    JSON is kept in ``meta/text/diagnosis``."""
    from hydrobiped import __version__
    from hydrobiped.hydraulics.openloop import trace_force
    from hydrobiped.ident.replay import replay

    t = np.asarray(ds.t, dtype=np.float64) - float(ds.t[0])
    n = t.size
    nan = np.full(n, np.nan)

    u = ds.inputs()
    measured = _measured_joint(ds, u)
    joints = {"measured": measured}
    for name, model in (("nominal", nominal_model), ("extended", diagnosis.model)):
        tr = replay(ds, model)
        joints[name] = JointLog(
            p_a=tr.p_a, p_b=tr.p_b, p_cap=tr.p_c, p_rod=tr.p_r, poppet_y=tr.y,
            poppet_y_pred=nan.copy(), mode=np.zeros(n, dtype=np.int8),
            pump_speed_cmd=u[:, 0].copy(), pump_speed=tr.n, valve_1a=u[:, 1].copy(),
            valve_1b=u[:, 2].copy(), x=tr.x, force=trace_force(model, tr),
            theta_demand=measured.theta if ds.has("joint_deg") else tr.theta.copy(),
            theta=tr.theta)
    report = diagnosis.as_json()
    meta = {"command": "diagnose", "dataset": str(ds.path), "cause": report.get("cause"),
            "package_version": __version__, "model": nominal_model.source,
            "diagnosis": json.dumps(report, indent=2, default=float)}
    split = float(getattr(diagnosis, "split_time", 0.0) or 0.0)
    log = RunLog(kind="bench", t=t, joints=joints, window=(split, float(t[-1])),
                 meta=meta, summary={"cause": report.get("cause"),
                                     "gain": report.get("gain")})
    return record_run(log, path, pose_rate_hz=pose_rate_hz)
