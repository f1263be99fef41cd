"""Importing rerun for a recording (and pyarrow without its pandas probe)."""

from __future__ import annotations

import sys

import numpy as np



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
