"""User-facing errors: the CLI prints their message on one line, exit code 2."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["UserError", "atomic_output", "atomic_path", "defer_sigint"]


class UserError(Exception):
    """Bad input from the user (file, option, data); message says what and where."""


def _write_error(target: Path, exc: OSError) -> UserError:
    return UserError(f"{target}: cannot write ({exc.strerror or exc})")


def _output_directory(target: Path) -> Path:
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise UserError(f"{target}: output directory {directory} does not exist")
    if target.is_dir():
        raise UserError(f"{target}: is a directory, not an output file")
    return directory


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary file name next to ``path``; rename it onto ``path``
    only when the block finishes without an exception (no half-written
    outputs), remove it otherwise.

    A missing or unwritable directory, a full disk or any other OS error while
    the block writes becomes a :class:`UserError` naming ``path``.  An existing
    target that is not a regular file (``/dev/null``, ``/dev/full``, a FIFO) is
    written in place: renaming onto it would replace the device itself.
    """
    target = Path(path)
    directory = _output_directory(target)
    if target.exists() and not target.is_file():
        try:
            yield target
        except OSError as exc:
            raise _write_error(target, exc) from None
        return
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
        os.close(fd)
    except OSError as exc:
        raise _write_error(target, exc) from None
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _write_error(target, exc) from None
        raise


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, mode: str = "w"):
    """:func:`atomic_path` with the temporary file opened (text: UTF-8)."""
    with atomic_path(path) as tmp:
        with open(tmp, mode, **({} if "b" in mode else {"encoding": "utf-8",
                                                        "newline": ""})) as fh:
            yield fh


@contextlib.contextmanager
def defer_sigint():
    """Hold Ctrl-C (SIGINT) while the block runs (e.g. writing a recording of a
    run that was just interrupted), then raise KeyboardInterrupt if one came."""
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    hits = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: hits.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
    if hits:
        raise KeyboardInterrupt
