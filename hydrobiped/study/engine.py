"""Run a study's samples: in this process (``workers=0``) or on Ray.

Ray: a local instance by default (``num_cpus=workers``, every server bound to
the loopback interface, no dashboard, token authentication on), or an
existing cluster (``address``).  Samples go out in small batches (a Ray task
each; Ray keeps its worker processes warm between tasks, so the imports and
compiled kernels are paid once per worker) and come back as rows, which are
written at once.  A sample that raises is a ``failed`` row with its error;
a batch whose worker died is retried by Ray (3 times), then left out (the
next run does it).  Every sample is a pure function of its inputs, so the
rows do not depend on the number of workers or on which worker ran them.
"""

from __future__ import annotations

import math
import os
import sys
import time
import traceback
from dataclasses import dataclass, field

from hydrobiped.study.samples import Sample, expand, prepare
from hydrobiped.study.spec import Study
from hydrobiped.study.store import RowStore
from hydrobiped.study.version import code_version

__all__ = ["run_study", "StudyRun", "run_one", "make_row"]


@dataclass
class StudyRun:
    study: Study
    samples: list
    rows: list = field(default_factory=list)       # this study's rows (this code version)
    ran: int = 0
    skipped: int = 0
    lost: int = 0
    interrupted: bool = False
    wall_time_s: float = 0.0
    code_version: str = ""
    out: str | None = None
    nodes: int = 1


def make_row(study: Study, s: Sample, metrics: dict | None, error: str | None,
             wall: float, version: str, node: str, cpu: float = float("nan")) -> dict:
    row = {"study": study.name, "sample": s.index, "key": s.key, "code_version": version,
           "status": "ok" if error is None else "failed", "error": error,
           "what": s.inputs["what"], "case": s.inputs["case"],
           "controller": s.inputs["controller"], "file": s.inputs["file"],
           "draw": s.inputs["draw"], "seed": s.inputs["seed"]}
    row.update(s.inputs["fixed"])
    row.update(s.inputs["params"])
    for m in study.metrics:
        v = None if metrics is None else metrics.get(m)
        row[m] = v
    row.update({"wall_time_s": wall, "cpu_time_s": cpu, "node_id": node, "pid": os.getpid(),
                "finished_at": time.time()})
    return row


def run_one(study: Study, s: Sample, node: str = "local") -> dict:
    """One sample as a row; an exception becomes a failed row."""
    from hydrobiped.study.runners import run_sample
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        metrics, err = run_sample(study, s), None
    except Exception as exc:       # recorded, the study goes on
        metrics = None
        tb = traceback.extract_tb(exc.__traceback__)
        at = f" (at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno})" if tb else ""
        err = f"{type(exc).__name__}: {exc}{at}"
    return make_row(study, s, metrics, err, time.perf_counter() - t0, code_version(), node,
                    time.process_time() - c0)


def _batch_task(study: Study, batch: list) -> list:
    import ray
    node = ray.get_runtime_context().get_node_id()
    return [run_one(study, s, node) for s in batch]


def _batches(study: Study, todo: list, workers: int) -> list:
    size = study.batch
    if size is None:
        size = 1 if study.what != "bench" else max(1, min(4, math.ceil(
            len(todo) / (8 * max(1, workers)))))
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _progress(total: int, label: str):
    from tqdm import tqdm
    return tqdm(total=total, desc=label, unit="run", file=sys.stderr,
                disable=not sys.stderr.isatty(), dynamic_ncols=True)


def _collect(run: StudyRun, store: RowStore, rows: list, bar, on_row) -> None:
    store.append(rows)
    run.rows.extend(rows)
    run.ran += len(rows)
    bar.update(len(rows))
    for r in rows:
        if on_row is not None:
            on_row(r)


def _serial(run: StudyRun, todo: list, store, bar, on_row) -> None:
    for s in todo:
        _collect(run, store, [run_one(run.study, s)], bar, on_row)


def _on_ray(run: StudyRun, todo: list, store, bar, on_row, workers, address) -> None:
    from hydrobiped.study.cluster import connect, disconnect
    local = connect(workers, address)
    import ray
    try:
        run.nodes = len([n for n in ray.nodes() if n.get("Alive")])
        cpus = int(ray.cluster_resources().get("CPU", 1))
        ref = ray.put(run.study)
        task = ray.remote(num_cpus=1, max_retries=3)(_batch_task)
        pending = {task.remote(ref, b): b for b in _batches(run.study, todo, cpus)}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for r in ready:
                    batch = pending.pop(r)
                    try:
                        rows = ray.get(r)
                    except ray.exceptions.RayError:
                        run.lost += len(batch)      # left for the next run
                        continue
                    _collect(run, store, rows, bar, on_row)
        finally:
            for r in pending:
                ray.cancel(r, force=True)
    finally:
        disconnect(local)


def run_study(study: Study, out_dir=None, workers: int | None = None, address: str | None = None,
              on_row=None, label: str | None = None) -> StudyRun:
    """Run every sample not already in ``out_dir`` (same inputs, same code
    version); ``workers=0``: in this process, without Ray."""
    t0 = time.perf_counter()
    study = prepare(study)
    samples = expand(study)
    store = RowStore(out_dir)
    store.merge()                       # parts left by a killed run
    run = StudyRun(study, samples, code_version=code_version(),
                   out=None if store.results is None else str(store.results))
    done = store.done_keys(run.code_version)
    todo = [s for s in samples if s.key not in done]
    run.skipped = len(samples) - len(todo)
    bar = _progress(len(todo), label or study.name)
    try:
        if todo and workers == 0:
            _serial(run, todo, store, bar, on_row)
        elif todo:
            _on_ray(run, todo, store, bar, on_row, workers, address)
    except KeyboardInterrupt:
        run.interrupted = True
    finally:
        bar.close()
        store.merge()
        run.wall_time_s = time.perf_counter() - t0
    run.rows = study_rows(store, samples, run.code_version)
    return run


def study_rows(store: RowStore, samples: list, version: str) -> list:
    """This study's rows of this code version, in sample order (one per sample)."""
    tab = store.read()
    if tab is None:
        return []
    want = {s.key: s.index for s in samples}
    best = {}
    for r in tab.to_pylist():
        if r["code_version"] == version and r["key"] in want:
            best[r["key"]] = r
    return sorted(best.values(), key=lambda r: want[r["key"]])
