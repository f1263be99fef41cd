"""Read a hydrobiped ``.rrd`` recording back (Rerun's own reader only, no
side files) and compute the run's summary from it.

:func:`read_recording` rebuilds a :class:`~hydrobiped.runlog.RunLog` (SI
units) from the per-joint time series, the exact sample times (``run/t_s``)
and the static ``meta/*`` documents; :func:`summarize_recording` then applies
the same :func:`hydrobiped.record.recording.summarize_log` as the run itself.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np

from hydrobiped.record import recording as R
from hydrobiped.errors import UserError
from hydrobiped.runlog import JointLog, RunLog

__all__ = ["read_recording", "summarize_recording", "RecordingError", "read_chunks"]


class RecordingError(UserError):
    """The file is missing, not a recording, truncated or corrupt."""


def _reader_error(path: Path, exc: BaseException) -> RecordingError:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    msg = msg.replace(f"Failed to read RRD file at {path}: ", "")
    if "too small" in msg or "magic" in msg.lower() or "not an rrd" in msg.lower():
        why = "not a Rerun recording"
    elif "exceeds file size" in msg or "unexpected end" in msg.lower() or "eof" in msg.lower():
        why = "truncated Rerun recording"
    else:
        why = "corrupt or unreadable Rerun recording"
    return RecordingError(f"{path}: {why} ({msg})")


def read_chunks(path) -> tuple[dict[str, str], dict[str, list]]:
    """(static text documents by entity, temporal scalar chunks by entity).

    Temporal entries are lists of (time_ns int64 array, values (n, k) float64).
    """
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"{p}: no such file")
    import pyarrow as pa
    import pyarrow.compute as pc
    from rerun.chunk import RrdReader
    texts: dict[str, str] = {}
    series: dict[str, list] = {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # "no footer" on recordings cut short
            reader = RrdReader(p)
            if not reader.recordings():
                raise RecordingError(f"{p}: Rerun file without a recording")
            for ch in reader.stream():
                ent = ch.entity_path.lstrip("/")
                if not (ent.startswith(R.E_META) or ent.startswith(R.E_JOINTS)
                        or ent == R.E_TIME):
                    continue
                rb = ch.to_record_batch()
                names = rb.schema.names
                if ch.is_static:
                    if "TextDocument:text" in names:
                        col = rb.column("TextDocument:text")
                        for row in col.to_pylist():       # last one wins (static)
                            if row:
                                texts[ent] = row[-1]
                    continue
                if "Scalars:scalars" not in names or R.TIMELINE not in names:
                    continue
                tcol = rb.column(R.TIMELINE)
                tns = pc.cast(tcol, pa.int64()).to_numpy(zero_copy_only=False)
                col = rb.column("Scalars:scalars")
                lens = pc.list_value_length(col).to_numpy(zero_copy_only=False)
                vals = pc.list_flatten(col).to_numpy(zero_copy_only=False).astype(np.float64)
                if lens.size == 0:
                    continue
                k = int(lens[0])
                if k == 0 or np.any(lens != k) or vals.size != k * lens.size:
                    raise RecordingError(f"{p}: {ent}: rows of unequal length (corrupt)")
                series.setdefault(ent, []).append((tns, vals.reshape(-1, k)))
    except RecordingError:
        raise
    except (RuntimeError, ValueError, OSError, pa.ArrowException) as exc:
        raise _reader_error(p, exc) from None
    return texts, series


def _column(series: dict, ent: str, path: Path):
    parts = series.get(ent)
    if not parts:
        return None, None
    t = np.concatenate([a for a, _ in parts])
    v = np.concatenate([b for _, b in parts])
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def _loads(texts: dict, ent: str, path: Path, default=None):
    if ent not in texts:
        return default
    try:
        return json.loads(texts[ent])
    except json.JSONDecodeError:
        raise RecordingError(f"{path}: {ent} is not valid JSON (corrupt recording)") from None


def _check_format(p: Path, texts: dict, allow_incomplete: bool) -> tuple[str, str]:
    """(format, status) of a recording; a RecordingError if it is not ours,
    another format, or never closed (unless ``allow_incomplete``)."""
    fmt = texts.get(R.E_META_FORMAT)
    if fmt is None:
        raise RecordingError(f"{p}: Rerun recording, but not a hydrobiped run recording "
                             f"(no {R.E_META_FORMAT})")
    if fmt != R.FORMAT:
        raise RecordingError(f"{p}: recording format {fmt!r} not supported (expected {R.FORMAT})")
    status = texts.get(R.E_META_STATUS, "")
    if status == "recording":
        if not allow_incomplete:
            raise RecordingError(f"{p}: recording is incomplete (the writer never closed it: "
                                 "killed, cut short or still running; review --partial "
                                 "reads what it holds)")
        status = "incomplete (writer never closed it)"
    return fmt, status


def _signal_columns(p: Path, series, run: dict, status: str) -> dict:
    """{entity: (times, values)} of the time and every joint signal, cut to
    the samples every signal has when an interrupt stopped a flush."""
    cols = {R.E_TIME: _column(series, R.E_TIME, p)}
    for name, ent in (run.get("joints") or {}).items():
        for sig in R.SIGNALS:
            cols[f"{ent}/{sig.path}"] = _column(series, f"{ent}/{sig.path}", p)
    present = {e: c for e, c in cols.items() if c[0] is not None}
    if not present:
        return cols
    ref = next(iter(present.values()))[0]
    if all(len(c[0]) == len(ref) and np.array_equal(c[0], ref) for c in present.values()):
        return cols
    if not status.startswith(("interrupted", "incomplete")):
        raise RecordingError(f"{p}: signals have different sample times (corrupt recording)")
    common = ref
    for c in present.values():
        common = np.intersect1d(common, c[0])
    for e, (ts, v) in present.items():
        keep = np.isin(ts, common)
        cols[e] = (ts[keep], v[keep])
    return cols


def _joint_logs(p: Path, run: dict, cols: dict):
    """({joint: JointLog}, sample times in ns or None) from the columns."""
    tns, _ = cols[R.E_TIME]
    joints: dict[str, JointLog] = {}
    n = None if tns is None else len(tns)
    for name, ent in (run.get("joints") or {}).items():
        arrays: dict[str, np.ndarray] = {}
        for sig in R.SIGNALS:
            ts, v = cols[f"{ent}/{sig.path}"]
            if ts is None:
                v = np.full((n or 0, len(sig.fields)), np.nan)
            elif v.shape[1] != len(sig.fields):
                raise RecordingError(f"{p}: {ent}/{sig.path}: {v.shape[1]} values per row, "
                                     f"expected {len(sig.fields)}")
            if n is None:
                n, tns = len(ts), ts
            for k, f in enumerate(sig.fields):
                arrays[f] = v[:, k] / sig.scale
        mode = arrays.pop("mode")
        arrays.pop("error", None)
        joints[name] = JointLog(mode=np.rint(np.nan_to_num(mode)).astype(np.int8), **arrays)
    return joints, tns


def read_recording(path, *, allow_incomplete: bool = False) -> RunLog:
    """Rebuild the :class:`RunLog` of a recording (SI units, ``robot=None``).

    ``meta`` holds the run's metadata plus ``recording_status`` ("complete"
    or "interrupted at t = ... s (...)") and ``recording_format``.
    Raises :class:`RecordingError` (a :class:`UserError`) for files that are
    missing, not hydrobiped recordings, truncated or corrupt, and for
    recordings whose writer never closed them (a ``NAME.partial`` left by a
    killed run) unless ``allow_incomplete``: then whatever whole chunks the
    file holds are read (status "incomplete").
    """
    p = Path(path)
    texts, series = read_chunks(p)
    fmt, status = _check_format(p, texts, allow_incomplete)
    run = _loads(texts, R.E_META_RUN, p)
    if not isinstance(run, dict):
        raise RecordingError(f"{p}: {R.E_META_RUN} missing (corrupt recording)")
    meta = dict(_loads(texts, R.E_META_INFO, p, {}) or {})
    summary = _loads(texts, R.E_META_SUMMARY, p, {}) or {}
    win = run.get("window_s") or [-math.inf, math.inf]
    cols = _signal_columns(p, series, run, status)
    joints, tns = _joint_logs(p, run, cols)
    tv = cols[R.E_TIME][1]
    if tv is not None:
        t = tv[:, 0].astype(np.float64)
    elif tns is not None:
        t = tns.astype(np.float64) / 1e9
    else:
        t = np.zeros(0)
    meta["recording_status"] = status
    meta["recording_format"] = fmt
    return RunLog(kind=run.get("kind", "?"), t=t, joints=joints,
                  window=(float(win[0]), float(win[1])), meta=meta, summary=summary,
                  robot=None)


def summarize_recording(path, *, allow_incomplete: bool = False) -> dict:
    """:func:`hydrobiped.record.recording.summarize_log` of the recorded run, plus
    ``recording_status``."""
    log = read_recording(path, allow_incomplete=allow_incomplete)
    if log.t.size == 0:
        raise RecordingError(f"{path}: recording holds no samples")
    out = R.summarize_log(log)
    out["recording_status"] = log.meta["recording_status"]
    return out
