"""Command-line hardening (issue 12): argument checks, strict JSON, progress,
data plausibility, output files, determinism of every command but diagnose.

Runs are kept short (bench valves-closed 1 s, one controller on sine-0.25,
walks of two steps) and in-process; only the --version-to-/dev/full check
starts a subprocess.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import math
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydrobiped.hydraulics.openloop import simulate, static_state
from hydrobiped.cli import main
from hydrobiped.cli.args import Progress, json_text
from hydrobiped.ident.dataset import DataError, read_dataset, write_dataset
from hydrobiped.params import Model
from hydrobiped.ident.plausible import limits_of


def _strict(text: str):
    """json.loads that refuses NaN / Infinity."""
    def bad(c):
        raise ValueError(f"non-strict JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def _one_line_error(capsys, words: str) -> str:
    err = capsys.readouterr().err
    assert err.startswith("hydrobiped: error:"), err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert words in err, err
    return err


def _digest(*paths) -> list[str]:
    return [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths]


def _no_leftovers(directory: Path, name: str) -> None:
    assert not (directory / name).exists()
    assert not list(directory.glob(f".{name}.*")), list(directory.iterdir())


# -- 1. arguments ----------------------------------------------------------------

BAD_ARGS = [
    (["bench", "valves-closed", "--duration", "-1"], "--duration: must be in 0.1..600"),
    (["bench", "valves-closed", "--duration", "0"], "--duration: must be in 0.1..600"),
    (["bench", "valves-closed", "--duration", "nan"], "--duration"),
    (["bench", "robustness", "--samples", "0"], "--samples: sample count must be in 1.."),
    (["bench", "robustness", "--samples", "-3"], "--samples"),
    (["bench", "sine-0.25", "--seed", "-1"], "--seed: must be an integer seed in 0.."),
    (["walk", "--seed", "-1"], "--seed"),
    (["make-data", "--scenario", "valves-closed", "--out", "x.csv", "--seed", "-2"], "--seed"),
    (["replay", "d.csv", "--out", "s.csv", "--settle", "-5"], "--settle: must be in 0..60"),
    (["bench", "sine-0.25", "--samples", "3"], "--samples is not used by 'bench sine-0.25'"),
    (["bench", "sine-0.5", "--duration", "3"], "--duration is not used by 'bench sine-0.5'"),
    (["bench", "valves-closed", "--seed", "0"], "--seed is not used by 'bench valves-closed'"),
    (["bench", "valves-closed", "--controller", "proposed"], "--controller is not used"),
    (["bench", "tune-v0k", "--controller-params", "c.toml"], "--controller-params is not used"),
    (["bench", "tune-v0k", "--controller-model", "m.toml"], "--controller-model is not used"),
    (["bench", "tune-v0k", "--seed", "3"], "--seed is not used by 'bench tune-v0k'"),
    (["bench", "tune-v0k", "--controller", "baseline"], "only proposed and improved"),
    (["bench", "robustness", "--controller-params", "c.toml"], "--controller-params is not"),
    (["bench", "robustness", "--controller-model", "m.toml"], "--controller-model is not"),
    (["bench", "all", "--record", "x.rrd"], "--record is not used by 'bench all'"),
    (["bench", "all", "--out", "x.csv"], "--out is not used by 'bench all'"),
    (["bench", "sine-0.25", "--out", "x.json"], "must end in .csv"),
    (["bench", "sine-0.25", "--record", "x.csv"], "must end in .rrd"),
    (["bench", "nosuchcase"], "argument CASE: invalid choice"),
    (["walk", "--hips", "servo", "--controller", "baseline"], "--controller is not used"),
    (["walk", "--steps", "x"], "--steps"),
]


@pytest.mark.parametrize("argv,words", BAD_ARGS, ids=[" ".join(a) for a, _ in BAD_ARGS])
def test_bad_option_is_one_line_exit_2(tmp_path, monkeypatch, capsys, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    _one_line_error(capsys, words)
    assert not list(tmp_path.iterdir())          # nothing written


def test_version(capsys):
    from hydrobiped import __version__
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"hydrobiped {__version__}\n"


def test_bench_help_lists_cases_and_defaults(capsys):
    from hydrobiped.cli.bench import CASE_HELP, CASES
    assert main(["bench", "--help"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert set(CASE_HELP) == set(CASES)
    for case in CASES:
        assert sum(ln.split()[:1] == [case] for ln in lines) == 1, case
    for default in ("default 12", "default 20", "default 0", "default all",
                    "default models/reference_bench.toml", "default bench-CASE.rrd"):
        assert default in " ".join(out.split()), default


class _Captured(Exception):
    pass


def test_seed_zero_reaches_robustness_and_default_stays_the_studys(monkeypatch, capsys):
    """--seed 0 is passed as 0 (it used to become 1); no --seed: the study's
    own default; --controller restricts the controllers."""
    from hydrobiped.control import experiments as ex
    seen = []

    def fake(**kw):
        seen.append(kw)
        names = kw["controllers"]
        row = {f"{k}_{s}": 1.0 for k in names for s in
               ("max_err_deg_median", "max_err_deg_worst", "rms_err_deg_median",
                "rms_err_deg_worst")}
        return {"samples": kw["samples"], "seed": kw.get("seed", 1), "spread": 0.3,
                "pressure_noise_mpa": 0.02, "cases": {"sine-0.25": row}}
    from hydrobiped.study import builtin
    monkeypatch.setattr(builtin, "robustness", fake)
    assert main(["bench", "robustness", "--seed", "0", "--samples", "2", "--json",
                 "--quiet"]) == 0
    assert seen[-1]["seed"] == 0 and seen[-1]["samples"] == 2
    assert tuple(seen[-1]["controllers"]) == ex.CONTROLLER_NAMES
    assert main(["bench", "robustness", "--controller", "improved", "--quiet"]) == 0
    assert "seed" not in seen[-1] and tuple(seen[-1]["controllers"]) == ("improved",)
    assert "improved" in capsys.readouterr().out


def test_tune_passes_the_controller(monkeypatch, capsys):
    from hydrobiped.control import experiments as ex
    seen = []

    def fake(**kw):
        seen.append(kw)
        return {"case": "sine-0.25", "controller": kw["controller"], "curve": [],
                "optimum_v0_over_k_mm3_per_mpa": 86.7, "optimum_max_err_deg": float("nan"),
                "paper_optimum": 86.7}
    from hydrobiped.study import builtin
    monkeypatch.setattr(builtin, "tune_v0k", fake)
    assert main(["bench", "tune-v0k", "--controller", "improved", "--json", "--quiet"]) == 0
    assert seen[-1]["controller"] == "improved"
    assert _strict(capsys.readouterr().out)["optimum_max_err_deg"] is None
    assert main(["bench", "tune-v0k", "--json", "--quiet"]) == 0
    assert seen[-1]["controller"] == "proposed"


def test_json_writer_is_strict():
    text = json_text({"nan": float("nan"), "inf": -math.inf, "f32": np.float32(1.5),
                      "i64": np.int64(3), "b": np.bool_(True), "arr": np.array([1.0, np.inf]),
                      "nested": [{"x": np.nan}], "path": Path("a/b")})
    d = _strict(text)
    assert d == {"nan": None, "inf": None, "f32": 1.5, "i64": 3, "b": True,
                 "arr": [1.0, None], "nested": [{"x": None}], "path": "a/b"}
    assert isinstance(d["i64"], int) and d["b"] is True


# -- 2. progress -------------------------------------------------------------------

class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_in_a_log_is_at_most_one_line_per_10_percent():
    s = io.StringIO()
    p = Progress("walk", 100.0, stream=s)
    for k in range(1001):
        p.update(k / 10.0)
    p.close()
    lines = s.getvalue().splitlines()
    assert 1 <= len(lines) <= 10 and "\r" not in s.getvalue()
    assert lines[-1].startswith("walk 100%")
    pct = [int(ln.split()[1].rstrip("%")) for ln in lines]
    assert pct == sorted(pct) and len(set(p // 10 for p in pct)) == len(pct)


def test_progress_counted_items_quiet_and_tty():
    s = io.StringIO()
    p = Progress("tune-v0k", 12, stream=s)
    for i in range(12):
        p.counted(f"tune-v0k {i + 1}/12: V0/K ...")
    lines = s.getvalue().splitlines()
    assert len(lines) <= 10 and lines[-1].startswith("tune-v0k 100%  tune-v0k 12/12")
    q = io.StringIO()
    pq = Progress("x", 10, quiet=True, stream=q)
    for i in range(10):
        pq.advance()
    assert q.getvalue() == ""
    t = _Tty()
    with Progress("bar", 4, stream=t) as pt:
        for i in range(4):
            pt.advance(f"step {i}")
    assert "\r" in t.getvalue() and "bar" in t.getvalue() and "4/4" in t.getvalue()


# -- 3. data plausibility ------------------------------------------------------------

def _cols(n=400):
    m = Model()
    t = np.arange(n) * 1e-3
    u = np.ones((n, 3))
    u[:, 0] = 800 * np.sin(2 * math.pi * 2.0 * t) * np.minimum(1, t / 0.05)
    u[:, 1:] = 0.7
    tr = simulate(m, t, u, static_state(m, 0.0))
    return {"time_s": t, "pump_speed_cmd_rpm": u[:, 0], "p_a_mpa": tr.p_a / 1e6,
            "p_b_mpa": tr.p_b / 1e6, "valve_1a_cmd": u[:, 1], "valve_1b_cmd": u[:, 2],
            "p_cap_mpa": tr.p_c / 1e6, "p_rod_mpa": tr.p_r / 1e6,
            "joint_deg": np.degrees(tr.theta), "pump_speed_rpm": tr.n}


def test_limits_follow_the_model():
    lim = limits_of(Model())
    q_max = 1.6e-6 * 6000 / 60                       # m^3/s, full pump flow
    g = 8e-3 / 60 / 1e6                              # (m^3/s)/Pa, relief override
    assert lim.p_max == pytest.approx(21.0 + 2 * q_max / g / 1e6 + 1.0)    # 24.4 MPa
    assert lim.p_min == pytest.approx(-0.09 - 1.0)
    assert (lim.theta_min, lim.theta_max) == pytest.approx((-65.0, 50.0))
    assert lim.speed_max == pytest.approx(6600.0)
    hi = limits_of(Model().replace(**{"pump_relief.set_pressure": 40e6}))
    assert hi.p_max == pytest.approx(lim.p_max + 19.0)


IMPLAUSIBLE = [
    ("p_a_mpa", lambda a: a * 10 + 98.0, "looks like bar"),          # 98 "MPa" on 21 MPa
    ("p_b_mpa", lambda a: a * 145.0377 + 1000.0, "looks like psi"),
    ("p_cap_mpa", lambda a: a * 1e3 + 5000.0, "looks like kPa"),
    ("p_rod_mpa", lambda a: a * 1e6 + 5e6, "looks like Pa"),
    ("p_a_mpa", lambda a: a - 3.0, "sign and offset"),
    ("joint_deg", lambda a: a * 180 / math.pi + 1000.0, "converted twice"),
    ("joint_deg", lambda a: a * 1e3 * math.pi / 180 - 400.0, "looks like mrad"),
    ("pump_speed_rpm", lambda a: a * 6.0 + 3000.0, "looks like deg/s"),
    ("pump_speed_cmd_rpm", lambda a: a * 6.0 + 3000.0, "looks like deg/s"),
]


@pytest.mark.parametrize("col,fn,words", IMPLAUSIBLE, ids=[f"{c}-{w}" for c, _, w in
                                                            IMPLAUSIBLE])
def test_implausible_data_is_rejected(tmp_path, col, fn, words):
    cols = _cols()
    cols[col] = fn(cols[col])
    p = tmp_path / "d.csv"
    write_dataset(p, cols, {"rig": "reference-bench"})
    with pytest.raises(DataError) as ei:
        read_dataset(p)
    msg = str(ei.value)
    assert "\n" not in msg and f"column {col!r}" in msg and "line " in msg
    assert words in msg, msg


def test_plausible_data_and_the_models_own_limits(tmp_path, capsys):
    """Nominal data passes; 98 MPa passes only with a model whose relief is
    set higher, and replay takes its limits from --model."""
    cols = _cols()
    p = tmp_path / "d.csv"
    write_dataset(p, cols, {"rig": "reference-bench"})
    read_dataset(p)
    cols["p_a_mpa"] = cols["p_a_mpa"] + 98.0
    write_dataset(p, cols, {"rig": "reference-bench"})
    with pytest.raises(DataError, match="line 2, column 'p_a_mpa': 98"):
        read_dataset(p)
    read_dataset(p, Model().replace(**{"pump_relief.set_pressure": 120e6}))
    out = tmp_path / "s.csv"
    assert main(["replay", str(p), "--out", str(out)]) == 2
    _one_line_error(capsys, "above 24.4 MPa")
    mf = tmp_path / "high.toml"
    mf.write_text("[pump_relief]\nset_pressure_mpa = 120.0\n")
    assert main(["replay", str(p), "--model", str(mf), "--out", str(out)]) == 0
    assert out.exists()


def test_sidecar_joint0_outside_the_linkage(tmp_path):
    p = tmp_path / "d.csv"
    write_dataset(p, _cols(), {"rig": "reference-bench", "joint0_deg": 90.0})
    with pytest.raises(DataError, match="joint0_deg = 90 deg is outside"):
        read_dataset(p)


# -- 4. files ------------------------------------------------------------------------

@pytest.fixture()
def dataset(tmp_path):
    p = tmp_path / "in" / "d.csv"
    p.parent.mkdir()
    write_dataset(p, _cols(), {"rig": "reference-bench", "joint0_deg": 0.0})
    return p


def test_missing_output_directory(tmp_path, monkeypatch, capsys, dataset):
    monkeypatch.chdir(tmp_path)
    assert main(["replay", str(dataset), "--out", "/nonexistent/x.csv"]) == 2
    _one_line_error(capsys, "/nonexistent/x.csv")
    # bench: fails before the run and names the CSV, not its sidecar
    assert main(["bench", "valves-closed", "--out", "/nonexistent/x.csv", "--no-record"]) == 2
    err = _one_line_error(capsys, "/nonexistent/x.csv")
    assert "x.json" not in err


def _read_only_dir(tmp_path) -> Path:
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    try:
        (d / "probe").write_text("")
    except OSError:
        return d
    (d / "probe").unlink()          # root ignores the mode: use a read-only system dir
    return Path("/sys")


def test_read_only_output_directory(tmp_path, capsys, dataset):
    ro = _read_only_dir(tmp_path)
    try:
        assert main(["replay", str(dataset), "--out", str(ro / "x.csv")]) == 2
        _one_line_error(capsys, "writ")    # "is not writable" or "cannot write"
        assert not (ro / "x.csv").exists()
        assert main(["make-data", "--scenario", "valves-closed", "--duration", "0.2",
                     "--out", str(ro / "m.csv")]) == 2
        _one_line_error(capsys, "writ")    # "is not writable" or "cannot write"
        assert not (ro / "m.csv").exists() and not (ro / "m.json").exists()
    finally:
        (tmp_path / "ro").chmod(0o755)
    _no_leftovers(tmp_path / "ro", "x.csv")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_full_disk(tmp_path, capsys, monkeypatch, dataset):
    assert main(["replay", str(dataset), "--out", "/dev/full"]) == 2
    _one_line_error(capsys, "/dev/full: cannot write (No space left on device)")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)      # the device was not replaced
    assert not list(Path("/dev").glob(".full.*"))
    # stdout on a full disk: a real one for --version, a stand-in for a command
    r = subprocess.run([sys.executable, "-m", "hydrobiped.cli", "--version"],
                       stdout=open("/dev/full", "w"), stderr=subprocess.PIPE, text=True,
                       timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "No space left on device" in r.stderr

    class Full(io.StringIO):
        def write(self, s):
            raise OSError(errno.ENOSPC, "No space left on device")
    out = tmp_path / "s.csv"
    monkeypatch.setattr(sys, "stdout", Full())
    rc = main(["replay", str(dataset), "--out", str(out), "--json"])
    monkeypatch.undo()
    assert rc == 2
    _one_line_error(capsys, "No space left on device")


def test_input_is_never_modified(tmp_path, capsys, dataset):
    side = dataset.with_suffix(".json")
    before = _digest(dataset, side)
    mtimes = [dataset.stat().st_mtime_ns, side.stat().st_mtime_ns]
    for out in (dataset, side):
        assert main(["replay", str(dataset), "--out", str(out)]) == 2
        _one_line_error(capsys, "refusing to overwrite it")
    out = tmp_path / "s.csv"
    assert main(["replay", str(dataset), "--out", str(out)]) == 0
    assert _digest(dataset, side) == before
    assert [dataset.stat().st_mtime_ns, side.stat().st_mtime_ns] == mtimes
    m = tmp_path / "m.toml"
    m.write_text("name = 'copy'\n")
    assert main(["bench", "valves-closed", "--model", str(m), "--record", str(m)]) == 2
    _one_line_error(capsys, "must end in .rrd")
    m2 = m.rename(tmp_path / "m.rrd")
    assert main(["bench", "sine-0.25", "--controller-params", str(m2), "--record",
                 str(m2)]) == 2
    _one_line_error(capsys, "is the input --controller-params; refusing to overwrite it")
    assert m2.read_text() == "name = 'copy'\n"


# -- 4 and 6. determinism, with and without --record ----------------------------------

def _run(capsys, argv) -> str:
    assert main(argv) == 0, capsys.readouterr().err
    return capsys.readouterr().out


def test_bench_valves_closed_deterministic_and_record_independent(tmp_path, monkeypatch,
                                                                 capsys):
    monkeypatch.chdir(tmp_path)
    base = ["bench", "valves-closed", "--duration", "1", "--json"]
    a = _run(capsys, base + ["--out", "a.csv", "--no-record"])
    b = _run(capsys, base + ["--out", "b.csv", "--record", "b.rrd"])
    c = _run(capsys, base + ["--out", "c.csv", "--record", "c.rrd"])
    assert a == b == c
    _strict(a)
    assert _digest("a.csv", "a.json") == _digest("b.csv", "b.json") == _digest("c.csv",
                                                                                "c.json")
    assert not Path("bench-valves-closed.rrd").exists()
    # two recordings of the same run: their bytes differ (Rerun's ids), what they hold not
    assert _run(capsys, ["review", "b.rrd", "--json"]) == _run(capsys, ["review", "c.rrd",
                                                                        "--json"])


def test_bench_tracking_and_review_deterministic(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    base = ["bench", "sine-0.25", "--controller", "baseline", "--json", "--quiet"]
    a = _run(capsys, base + ["--out", "a.csv", "--no-record"])
    b = _run(capsys, base + ["--out", "b.csv", "--record", "b.rrd"])
    assert a == b
    assert _strict(a)["cases"]["sine-0.25"]["baseline_max_err_deg"] > 0
    assert _digest("a.csv", "a.json") == _digest("b.csv", "b.json")
    rrd = _digest("b.rrd")
    r1 = _run(capsys, ["review", "b.rrd", "--json"])
    r2 = _run(capsys, ["review", "b.rrd", "--json"])
    assert r1 == r2 and _strict(r1)["kind"] == "bench"
    assert _digest("b.rrd") == rrd                  # review never writes its input


def test_make_data_and_replay_deterministic(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    outs = []
    for name in ("a", "b"):
        j = _run(capsys, ["make-data", "--scenario", "bench-open-loop", "--duration", "0.5",
                          "--seed", "0", "--out", f"{name}.csv", "--json"])
        outs.append(_strict(j))
        r = _run(capsys, ["replay", f"{name}.csv", "--out", f"s{name}.csv", "--json"])
        outs.append(_strict(r))
    assert _digest("a.csv", "a.json", "sa.csv") == _digest("b.csv", "b.json", "sb.csv")
    for d in outs:
        for k in ("out", "sidecar", "data"):
            d.pop(k, None)
    assert outs[0] == outs[2] and outs[1] == outs[3]
    assert outs[0]["seed"] == 0 and outs[1]["samples"] == 501
    # seed 0 is a seed like any other: a different seed gives different noise
    _run(capsys, ["make-data", "--scenario", "bench-open-loop", "--duration", "0.5",
                  "--seed", "1", "--out", "c.csv"])
    assert _digest("c.csv") != _digest("a.csv")


WALL_CLOCK = ("wall_time_s", "realtime_factor")


def test_walk_deterministic_and_record_independent(tmp_path, monkeypatch, capsys):
    """Two walks of two steps, one recorded: the same JSON but for the
    wall-clock fields."""
    monkeypatch.chdir(tmp_path)
    a = _strict(_run(capsys, ["walk", "--steps", "2", "--json", "--quiet", "--no-record"]))
    b = _strict(_run(capsys, ["walk", "--steps", "2", "--json", "--quiet", "--record",
                              "w.rrd"]))
    assert Path("w.rrd").exists() and "recording" not in b
    for k in WALL_CLOCK:
        assert a.pop(k) > 0 and b.pop(k) > 0
    # every step touched down (issue 15: steps_completed now also asks for
    # 5 cm placement; this walk's closing step lands 11.6 cm long: 1 / 2)
    assert a == b and a["steps_touched_down"] == 2
