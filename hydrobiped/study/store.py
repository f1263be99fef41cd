"""Rows of a study on disk, as Parquet (pyarrow).

Finished rows are written at once, each group of rows as its own small
Parquet file under ``OUT/rows/`` (written to a temporary name, then renamed),
so Ctrl-C or a killed process keeps every finished row.  At the end of a run
(or at the start of the next) the parts are merged into ``OUT/results.parquet``
(again temporary file + rename) and removed.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

__all__ = ["RowStore", "row_table"]


def row_table(rows: list[dict]):
    import pyarrow as pa
    return pa.Table.from_pylist(rows)


def _concat(tables):
    import pyarrow as pa
    tables = [t for t in tables if t.num_rows]
    if not tables:
        return None
    return pa.concat_tables(tables, promote_options="permissive")


class RowStore:
    """Rows of one output directory; ``None`` as directory keeps them in memory."""

    def __init__(self, out_dir: str | os.PathLike | None):
        self.dir = Path(out_dir) if out_dir is not None else None
        self.memory: list[dict] = []
        self._n = 0
        if self.dir is not None:
            (self.dir / "rows").mkdir(parents=True, exist_ok=True)

    @property
    def results(self) -> Path | None:
        return None if self.dir is None else self.dir / "results.parquet"

    def _parts(self) -> list[Path]:
        return sorted((self.dir / "rows").glob("part-*.parquet"))

    def append(self, rows: list[dict]) -> None:
        """Write finished rows now (one part file)."""
        if not rows:
            return
        self.memory.extend(rows)
        if self.dir is None:
            return
        import pyarrow.parquet as pq
        self._n += 1
        name = f"part-{time.time_ns():020d}-{os.getpid()}-{self._n:06d}.parquet"
        tmp = self.dir / "rows" / f".{name}.tmp"
        pq.write_table(row_table(rows), tmp)
        os.replace(tmp, self.dir / "rows" / name)

    def read(self):
        """Every row on disk (results file and parts) as a pyarrow Table, or None."""
        if self.dir is None:
            return row_table(self.memory) if self.memory else None
        import pyarrow.parquet as pq
        tabs = []
        if self.results.exists():
            tabs.append(pq.read_table(self.results))
        tabs += [pq.read_table(p) for p in self._parts()]
        return _concat(tabs)

    def merge(self) -> None:
        """Fold the part files into results.parquet (atomic), then drop them."""
        if self.dir is None:
            return
        parts = self._parts()
        if not parts:
            return
        import pyarrow.parquet as pq
        tab = self.read()
        tmp = self.dir / ".results.parquet.tmp"
        pq.write_table(tab, tmp)
        os.replace(tmp, self.results)
        for p in parts:
            with contextlib.suppress(OSError):
                p.unlink()

    def done_keys(self, code_version: str) -> set[str]:
        """Keys of the rows already on disk for this code version (ok or failed)."""
        tab = self.read()
        if tab is None:
            return set()
        keys = tab.column("key").to_pylist()
        vers = tab.column("code_version").to_pylist()
        return {k for k, v in zip(keys, vers) if v == code_version}
