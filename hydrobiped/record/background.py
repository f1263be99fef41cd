"""A recording written by a helper process started before the run (issue 16).

``import rerun`` (about 0.3 s of CPU) and the scene's MJCF compile are most
of what a recorded walk costs on top of an unrecorded one, and none of it
depends on the run.  :class:`BackgroundRecorder` starts a helper process as
soon as a recording is asked for; while the caller simulates, the helper
imports rerun (and pyarrow, without its pandas probe when the caller asked
for that), compiles the scene and writes a tiny throw-away recording to
warm rerun's code paths, all on the other core.  :meth:`write` then hands
the finished :class:`~hydrobiped.runlog.RunLog` over a pipe and the helper
writes it with :func:`~hydrobiped.record.recording.record_run`, the same
writer as in-process, so the file's content is the same (temporary name,
then rename, as always); the caller waits for the file to be complete.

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

__all__ = ["BackgroundRecorder"]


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


def _warm_up(mjcf) -> None:
    """Import rerun and compile the scene; write a one-sample recording to a
    temporary directory (rerun's first chunk, file sink and blueprint
    encoders are set up once per process)."""
    import numpy as np

    from hydrobiped.record import recording
    from hydrobiped.record.rerun_import import _import_rerun
    from hydrobiped.runlog import JointLog, RunLog
    _import_rerun()
    t = np.array([0.0, 1e-3])
    robot = None
    if mjcf:
        m = recording.scene_model(str(mjcf))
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


def _serve(conn, mjcf, pandas_free: bool) -> None:
    """The helper: warm up, then write the one job that comes (or none)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    warm_error = None
    try:
        if pandas_free:
            from hydrobiped.record.rerun_import import pandas_free_arrow
            pandas_free_arrow()
        _warm_up(mjcf)
    except Exception as exc:  # noqa: BLE001 - reported with the job, if one comes
        warm_error = f"{type(exc).__name__}: {exc}"
    try:
        job = conn.recv()
        while job == "modules":                  # the tests ask what the helper imported
            conn.send(sorted(sys.modules))
            job = conn.recv()
    except (EOFError, OSError):
        return
    if job is None:
        return
    log, path, kwargs = job
    try:
        from hydrobiped.record.recording import record_run
        conn.send(("ok", record_run(log, path, **kwargs)))
    except UserError as exc:
        conn.send(("user", str(exc)))
    except BaseException as exc:  # noqa: BLE001 - the caller raises it
        why = f"{type(exc).__name__}: {exc}"
        conn.send(("error", why + (f" (warm-up: {warm_error})" if warm_error else "")))


class BackgroundRecorder:
    """``BackgroundRecorder(mjcf=None)``: start the helper now.

    ``write(log, path, **record_run_options)`` records ``log`` at ``path``
    in the helper and returns what :func:`record_run` returns; a
    :class:`~hydrobiped.errors.UserError` there is raised here, any other
    failure as RuntimeError.  ``close()`` (also on ``with`` exit) stops a
    helper that got no job.  One recording per instance."""

    def __init__(self, mjcf=None):
        from hydrobiped.record import rerun_import
        ctx = _context()
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, name="hydrobiped-recorder", daemon=True,
                                 args=(child, None if mjcf is None else str(mjcf),
                                       rerun_import._PANDAS_FREE))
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
