"""The plan cache (hydrobiped.robot.plancache): a cached gait solution is the
solved one bit for bit, a change of any input is a different key, and the
cache can be switched off or damaged without changing results."""
import dataclasses

import numpy as np
import pytest

from hydrobiped.robot import gait
from hydrobiped.robot import ik
from hydrobiped.robot import plancache
from hydrobiped.robot import model as rb


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(plancache, "CACHE_DIR", tmp_path / "plans")
    monkeypatch.delenv(plancache.ENV, raising=False)
    return tmp_path / "plans"


def _counting():
    calls = []

    def compute():
        calls.append(1)
        return {"a": np.arange(5.0) * len(calls)}
    return calls, compute


def test_second_call_loads_and_other_keys_compute(cache_dir):
    calls, compute = _counting()
    a = plancache.cached("t", ["x", b"1"], compute)
    b = plancache.cached("t", ["x", b"1"], compute)
    assert len(calls) == 1 and np.array_equal(a["a"], b["a"]) and a is not b
    plancache.cached("t", ["x", b"2"], compute)        # other inputs
    plancache.cached("t", ["x1", b""], compute)        # parts are length-prefixed
    plancache.cached("u", ["x", b"1"], compute)        # other name
    assert len(calls) == 4
    assert len(list(cache_dir.glob("*.pkl"))) == 4
    assert not list(cache_dir.glob("*.tmp"))


def test_off_and_damaged(cache_dir, monkeypatch):
    calls, compute = _counting()
    plancache.cached("t", ["k"], compute)
    (f,) = cache_dir.glob("*.pkl")
    f.write_bytes(b"not a pickle")
    v = plancache.cached("t", ["k"], compute)           # damaged: recomputed, replaced
    assert len(calls) == 2 and np.array_equal(v["a"], np.arange(5.0) * 2)
    assert np.array_equal(plancache.cached("t", ["k"], compute)["a"], v["a"])
    assert len(calls) == 2
    monkeypatch.setenv(plancache.ENV, "off")
    plancache.cached("t", ["k"], compute)
    assert len(calls) == 3


def test_unwritable_directory_still_computes(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setattr(plancache, "CACHE_DIR", blocker / "plans")   # cannot be created
    calls, compute = _counting()
    plancache.cached("t", ["k"], compute)
    plancache.cached("t", ["k"], compute)
    assert len(calls) == 2


def _same(a, b, where="result"):
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b), where
    else:
        assert a == b, where


def test_cached_gait_is_the_solved_one(cache_dir):
    r = rb.load_robot()
    p = gait.GaitParams(steps=2)
    truth = ik.solve_gait_uncached(r, p)
    first = ik.solve_gait(r, p)          # solved and stored
    assert len(list(cache_dir.glob("gait-*.pkl"))) == 1
    second = ik.solve_gait(r, p)         # loaded
    _same(first, truth)
    _same(second, truth)
    # other parameters: another entry
    ik.solve_gait(r, dataclasses.replace(p, step_length=0.2))
    assert len(list(cache_dir.glob("gait-*.pkl"))) == 2


def test_robot_key_sees_the_model():
    r = rb.load_robot()
    k0 = ik.robot_key(r)
    assert ik.robot_key(rb.load_robot()) == k0          # deterministic
    inertia = r.pin_model.inertias[3]
    inertia.mass = inertia.mass * 1.01
    r.pin_model.inertias[3] = inertia
    assert ik.robot_key(r) != k0


def test_plans_live_where_the_source_stamp_clears_them():
    """hydrobiped/__init__ drops the plans with the numba cache, in the package
    root's __pycache__ (the subpackage layout must not move them elsewhere)."""
    from pathlib import Path

    import hydrobiped
    from hydrobiped.robot import plancache
    assert plancache.CACHE_DIR == Path(hydrobiped.__file__).resolve().parent / "__pycache__" / "plans"
