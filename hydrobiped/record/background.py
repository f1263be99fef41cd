"""A recording written by a helper process started before the run (issue 16).

``import rerun`` (about 0.3 s of CPU) and the scene's MJCF compile are most
of what a recorded walk costs on top of an unrecorded one, and none of it
depends on the run.  :class:`BackgroundRecorder` starts a helper process as
soon as a recording is asked for; while the caller simulates, the helper
imports rerun (and pyarrow, without its pandas probe when the caller asked
for that), compiles the scene and either prepares the coming file (its
run-independent part: stream, blueprint, scene geometry) or writes a tiny
throw-away recording to warm rerun's code paths, on the other core when
there is one.  :meth:`write` then hands the finished
:class:`~hydrobiped.runlog.RunLog` over a pipe and the helper writes it with
the same writer as in-process (:mod:`~hydrobiped.record.recording`), so the
file's content is the same (temporary name, then rename, as always); the
caller waits for the file to be complete.

It moves work, it removes none, and adds the pickling of the run log: a
gain only with a free core.  :func:`use_helper` is the command line's
choice (``HYDROBIPED_RECORD_HELPER`` = ``auto``, ``on``, ``off``;
docs/recording.md has the measurements).

A thread was tried before and made the walk slower: an import holds the GIL,
and the walk loop is Python around compiled calls.  A process shares
nothing but the pipe.  It is forked where that is safe (Linux, a process
with one thread that has not started rerun's runtime: the command line),
else spawned (a fresh interpreter; it imports more, still off the caller's
critical path).

The helper ignores SIGINT (the caller owns Ctrl-C: an interrupted walk is
still recorded); it exits when the pipe closes, so a caller that dies or
never calls :meth:`write` leaves no process and no file behind.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import sys
import tempfile
from pathlib import Path

from hydrobiped.errors import UserError

__all__ = ["BackgroundRecorder", "use_helper"]


def use_helper(mode: str = "auto") -> bool:
    """Whether to record in a helper process: ``on``, ``off`` or ``auto``
    (the default: when a core is likely free, i.e. the 1-minute load
    average is below the number of cores minus one; the helper moves work
    to another core, it does not remove any, and costs some CPU of its
    own).  Anything else counts as ``auto``."""
    mode = str(mode).strip().lower()
    if mode in ("on", "1", "yes"):
        return True
    if mode in ("off", "0", "no"):
        return False
    import os
    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        return cores > 1
    return cores > 1 and load < cores - 1


def _context():
    """fork where it is safe: Linux, one thread, rerun's runtime (its Rust
    threads and locks) not started in this process; else spawn."""
    import threading
    if (sys.platform.startswith("linux") and "fork" in mp.get_all_start_methods()
            and threading.active_count() == 1 and "rerun_bindings" not in sys.modules):
        return mp.get_context("fork")
    return mp.get_context("spawn")


def _exit_on_sigterm(signum, frame):
    raise SystemExit(0)          # unwinds: the warm-up's temporary directory is removed


def _warm_up(mjcf, record: bool = True) -> None:
    """Import rerun and compile the scene; with ``record``, write a
    one-sample recording to a temporary directory (rerun's first chunk, file
    sink and blueprint encoders are set up once per process; a prepared
    file does that itself)."""
    import numpy as np

    from hydrobiped.record import recording
    from hydrobiped.record.rerun_import import _import_rerun
    from hydrobiped.runlog import JointLog, RunLog
    _import_rerun()
    t = np.array([0.0, 1e-3])
    robot = None
    m = recording.scene_model(str(mjcf)) if mjcf else None
    if not record:
        return
    if mjcf:
        pts = (np.zeros((1, 3)), np.ones((1, 3)))
        robot = {"mjcf": str(mjcf), "qpos": np.tile(m.qpos0, (2, 1)), "t3d": t,
                 "zmp": np.zeros((2, 2)), "contacts": [pts, pts],
                 "support_polygon": [np.eye(3), np.eye(3)],
                 "joint_series": {"names": ["warm"], "theta": np.zeros((2, 1)),
                                  "theta_demand": np.zeros((2, 1)), "tau": np.zeros((2, 1))}}
    log = RunLog(kind="walk", t=t, joints={"hip": JointLog.empty(2)}, window=(0.0, 1e-3),
                 meta={}, summary={}, robot=robot)
    with tempfile.TemporaryDirectory() as td:
        recording.record_run(log, Path(td) / "warm.rrd")


def _prepare(stack, mjcf, prep):
    """Open the recording's temporary file and write its run-independent part
    (record/recording.py, ``_Writer.prepare``); ``(writer, tmp)``."""
    from hydrobiped.errors import atomic_path
    from hydrobiped.record import recording
    from hydrobiped.record.scene import hinge_joint_names
    series = hinge_joint_names(recording.scene_model(mjcf)) \
        if mjcf and prep.get("series_hinges") else ()
    tmp = stack.enter_context(atomic_path(prep["path"]))
    return recording._Writer.prepare(tmp, prep["kind"], prep["joint_names"], mjcf=mjcf,
                                     series_joints=series), tmp


def _write_job(stack, prepared, log, path, kwargs) -> dict:
    """Write the job into the prepared file when it was prepared for such a
    run at this path; else drop it (temporary file removed) and write anew."""
    from hydrobiped.record import recording
    robot = log.robot or {}
    series = robot.get("joint_series")
    if prepared is not None:
        w, tmp, prep_path = prepared
        if str(prep_path) == str(path) and w.matches(
                log.kind, list(log.joints), robot.get("mjcf"),
                series["names"] if series else ()):
            w.start(log.meta, log.window)
            recording.write_log(w, log, **kwargs)
            recording._chmod_default(tmp)
            stack.close()                          # renamed onto path
            p = Path(path)
            return {"path": str(p), "bytes": p.stat().st_size, "prepared": True}
        w.rec.disconnect()
        stack.__exit__(RuntimeError, RuntimeError("not this run"), None)   # removes tmp
    return dict(recording.record_run(log, path, **kwargs), prepared=False)


def _serve(conn, mjcf, pandas_free: bool, prep) -> None:
    """The helper: warm up (and prepare the file), then write the one job
    that comes (or none: the prepared temporary file is removed)."""
    import contextlib
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    warm_error, prepared = None, None
    with contextlib.ExitStack() as stack:
        try:
            if pandas_free:
                from hydrobiped.record.rerun_import import pandas_free_arrow
                pandas_free_arrow()
            _warm_up(mjcf, record=not prep)
            if prep:
                prepared = (*_prepare(stack, mjcf, prep), prep["path"])
        except Exception as exc:  # noqa: BLE001 - reported with the job, if one comes
            warm_error = f"{type(exc).__name__}: {exc}"
        try:
            job = conn.recv()
            while job == "modules":                  # the tests ask what the helper imported
                conn.send(sorted(sys.modules))
                job = conn.recv()
        except (EOFError, OSError):
            job = None
        if job is None:
            raise SystemExit(0)                      # unwinds: a prepared file is removed
        log, path, kwargs = job
        try:
            conn.send(("ok", _write_job(stack, prepared, log, path, kwargs)))
        except UserError as exc:
            conn.send(("user", str(exc)))
        except BaseException as exc:  # noqa: BLE001 - the caller raises it
            why = f"{type(exc).__name__}: {exc}"
            conn.send(("error", why + (f" (warm-up: {warm_error})" if warm_error else "")))


class BackgroundRecorder:
    """``BackgroundRecorder(mjcf=None, prepare=None)``: start the helper now.

    ``prepare`` (optional): ``{"path", "kind", "joint_names",
    "series_hinges"}`` of the coming recording; the helper then opens its
    temporary file and writes the part that does not depend on the run
    (blueprint, scene geometry, series names: every hinge joint of ``mjcf``
    when ``series_hinges``) ahead.  A job for another path or other joints
    is written anew (the prepared file removed), so it is only a head start.

    ``write(log, path, **record_run_options)`` records ``log`` at ``path``
    in the helper and returns what :func:`record_run` returns; a
    :class:`~hydrobiped.errors.UserError` there is raised here, any other
    failure as RuntimeError.  ``close()`` (also on ``with`` exit) stops a
    helper that got no job.  One recording per instance."""

    def __init__(self, mjcf=None, prepare: dict | None = None):
        from hydrobiped.record import rerun_import
        ctx = _context()
        self._conn, child = ctx.Pipe()
        prep = None if prepare is None else dict(prepare, path=str(prepare["path"]))
        self._proc = ctx.Process(target=_serve, name="hydrobiped-recorder", daemon=True,
                                 args=(child, None if mjcf is None else str(mjcf),
                                       rerun_import._PANDAS_FREE, prep))
        old = signal.getsignal(signal.SIGINT)
        # the helper starts with Ctrl-C ignored (a fork inherits it; a
        # spawned interpreter keeps an inherited SIG_IGN)
        main = old is not None and _is_main_thread()
        if main:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            self._proc.start()
        finally:
            if main:
                signal.signal(signal.SIGINT, old)
        child.close()
        self._done = False

    def write(self, log, path, **kwargs) -> dict:
        if self._done:
            raise RuntimeError("BackgroundRecorder: one recording per instance")
        self._done = True
        try:
            self._conn.send((log, str(path), kwargs))
            status, value = self._conn.recv()
        except (EOFError, OSError, BrokenPipeError) as exc:
            raise RuntimeError(f"recording helper process failed ({exc!r}, exit code "
                               f"{self._proc.exitcode})") from None
        finally:
            self._stop()
        if status == "ok":
            return value
        if status == "user":
            raise UserError(value)
        raise RuntimeError(f"recording helper process: {value}")

    def _stop(self, wait: float = 10.0) -> None:
        self._conn.close()
        self._proc.join(timeout=wait)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout=10.0)

    def close(self) -> None:
        """Stop a helper that got no job (at once: it may still be warming up)."""
        if not self._done:
            self._done = True
            self._stop(wait=0.0)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False


def _is_main_thread() -> bool:
    import threading
    return threading.current_thread() is threading.main_thread()
