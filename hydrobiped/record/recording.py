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

The module is the writer; the rest of the recording lives beside it:
:mod:`~hydrobiped.record.format` (entity paths, signal table: part of the
file format ``FORMAT``, not to change without bumping it; docs/recording.md),
:mod:`~hydrobiped.record.summary`, :mod:`~hydrobiped.record.blueprint`,
:mod:`~hydrobiped.record.scene` (3D shapes) and
:mod:`~hydrobiped.record.diagnosis`; their names used by readers are
re-exported here.  Timeline ``sim_time`` (duration, ns) = simulation time.  Scalars are
float64 so numbers survive the round trip; units are those in ``SIGNALS``.
3D poses are logged at ``pose_rate_hz`` (default 50 Hz), hydraulic signals at
the full log rate.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from hydrobiped.errors import UserError, atomic_path
from hydrobiped.runlog import JointLog, RunLog
from hydrobiped.record.format import (  # noqa: F401 (re-exported)
    APP_ID, CONTACT_FORCE_SCALE, E_BENCH_CYLINDER, E_BENCH_LINKAGE, E_BENCH_PIVOTS,
    E_BODIES, E_CONTACTS, E_CONTACT_FORCES, E_JOINTS, E_META, E_META_FORMAT, E_META_INFO,
    E_META_OVERVIEW, E_META_RUN, E_META_STATUS, E_META_SUMMARY, E_META_TEXT, E_SUPPORT,
    E_TIME, E_WORLD, E_ZMP, FLOOR_RGBA, FORMAT, JOINT_FIELDS, JOINT_SERIES,
    JOINT_SERIES_COLORS, SIGNALS, Signal, TIMELINE, _DEG, _NAN, _SAFE, entity_name,
    joint_entity)
from hydrobiped.record.summary import (  # noqa: F401 (re-exported)
    K_FELL, K_MAX_ERR, K_PEAK, K_PEAK_FIELDS, K_PRESSURE_TIME, K_RMS_ERR, K_STEPS,
    K_SWITCHES, K_WALK_MAX, K_WALK_RMS, SUMMARY_KEYS, joint_summary, summarize_log)
from hydrobiped.record.blueprint import make_blueprint  # noqa: F401 (re-exported)
from hydrobiped.record.rerun_import import (  # noqa: F401 (re-exported)
    _import_rerun, pandas_free_arrow)
from hydrobiped.record.scene import (  # noqa: F401 (re-exported)
    MjScene, _bench_columns, _bench_fourbar, scene_model)

__all__ = ["record_run", "summarize_log", "Recorder", "make_blueprint", "SIGNALS",
           "FORMAT", "TIMELINE", "joint_entity", "SUMMARY_KEYS"]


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
# ---------------------------------------------------------------- writer
class _Writer:
    """Low-level: one open RecordingStream writing to a file."""

    def __init__(self, path: Path, kind: str, joint_names: list[str], meta: dict,
                 window, mjcf=None, series_joints=()):
        self._open(path, kind, joint_names, mjcf, series_joints)
        self.start(meta, window)

    @classmethod
    def prepare(cls, path: Path, kind: str, joint_names: list[str], mjcf=None,
                series_joints=()) -> "_Writer":
        """The part of a recording that does not depend on the run (stream,
        blueprint, scene, series names), written ahead; :meth:`start` then
        logs the run's metadata (record/background.py)."""
        w = cls.__new__(cls)
        w._open(path, kind, joint_names, mjcf, series_joints)
        return w

    def _open(self, path, kind, joint_names, mjcf, series_joints) -> None:
        rr = _import_rerun()
        self.rr = rr
        self.kind = kind
        self.mjcf = None if mjcf is None else str(mjcf)
        self.joint_names = list(joint_names)
        self.series_joints = list(series_joints)      # every joint with angle / torque
        self.other_joints = [j for j in self.series_joints if j not in self.joint_names]
        self.scene = MjScene(mjcf) if mjcf else None
        self.rec = rr.RecordingStream(APP_ID, send_properties=False)
        bp = make_blueprint(kind, self.joint_names, self.other_joints, track=self._root_entity())
        self.rec.save(str(path), default_blueprint=bp)
        self._static_scene()

    def matches(self, kind, joint_names, mjcf, series_joints) -> bool:
        """Whether this (prepared) writer was opened for such a run."""
        return (kind, list(joint_names), None if mjcf is None else str(mjcf),
                list(series_joints)) == (self.kind, self.joint_names, self.mjcf,
                                         self.series_joints)

    def start(self, meta: dict, window) -> None:
        """The run's metadata: info, long texts, run page, scoring window."""
        self.meta = dict(meta or {})
        self.fourbar = _bench_fourbar(self.meta) if self.kind == "bench" else None
        self.window = window
        rr, rec = self.rr, self.rec
        self.log_overview("recording", None)
        rec.log(E_META_INFO, rr.TextDocument(_json(self.meta)), static=True)
        for k, v in self.meta.items():
            if isinstance(v, str) and ("\n" in v or len(v) > 80):
                media = "text/markdown" if k.endswith(".md") else "text/plain"
                rec.log(f"{E_META_TEXT}/{entity_name(k)}", rr.TextDocument(v, media_type=media),
                        static=True)
        self.log_run_info(window)

    def _root_entity(self) -> str | None:
        """Entity of the model's first moving body (the pelvis), for the eye."""
        if self.scene is None or not self.scene.moving:
            return None
        return f"{E_BODIES}/{self.scene.body_names[self.scene.moving[0]]}"

    # -- static part
    def _static_scene(self) -> None:
        rr, rec = self.rr, self.rec
        rec.log(E_META_FORMAT, rr.TextDocument(FORMAT), static=True)
        rec.log(E_META_STATUS, rr.TextDocument("recording"), static=True)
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
    with atomic_path(path) as tmp:
        series = (log.robot or {}).get("joint_series")
        w = _Writer(tmp, log.kind, list(log.joints), log.meta, log.window,
                    mjcf=(log.robot or {}).get("mjcf"),
                    series_joints=series["names"] if series else ())
        write_log(w, log, pose_rate_hz=pose_rate_hz, joint_rate_hz=joint_rate_hz)
        _chmod_default(tmp)
    p = Path(path)
    return {"path": str(p), "bytes": p.stat().st_size}


def write_log(w: _Writer, log: RunLog, *, pose_rate_hz: float = 50.0,
              joint_rate_hz: float = 200.0) -> None:
    """Everything of ``log`` after the writer's static part (record_run's
    body; a prepared writer gets its :meth:`_Writer.start` first); closes
    the stream (the caller renames the file)."""
    t = np.asarray(log.t, dtype=np.float64)
    n = t.size
    mats = {name: _joint_matrix(j, n) for name, j in log.joints.items()}
    robot = log.robot or {}
    series = robot.get("joint_series")
    try:
        w.log_summary(log.summary)
        w.joint_columns(t, mats)
        if series:
            w.joint_series_columns(t, series, joint_rate_hz)
        if robot:
            _robot_log(w, robot, t, pose_rate_hz)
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


def _robot_log(w: _Writer, robot: dict, t: np.ndarray, pose_rate_hz: float) -> None:
    """A walk's 3D frames, contacts, ZMP, support polygon and push arrow."""
    n = t.size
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
        robot = {k: v for k, v in robot.items() if k not in ("contacts", "support_polygon")}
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
