"""Mutation check of the circuit's test oracles.

Perturbs one constant of the circuit at a time, in the *kernel only* (the
plant model that ``circuit.pack`` / ``linkage.geometry_array`` hand to the
compiled integrator), while the tests and the independent reference keep
the nominal value, and runs the circuit's fast tests.  A constant whose
perturbation no test notices is reported as not caught.

    python scripts/mutation_check.py [--percent 4] [--only NAME[,NAME...]] [--jobs 1] [--json]

Constants are the fields of the model-file sections the circuit reads
(pump, reliefs, cylinder, volumes, oil, valves, pfcv, linkage, load,
effects).  Each is scaled by (1 + percent/100); a linkage coordinate whose
nominal value is 0 is shifted by +1 mm instead.  The effect parameters are
0 in the nominal model: scaling them acts in the tests that switch the
effect on.

How: the tests run in a subprocess with this file loaded as a pytest plugin
(``-p mutation_check``); the plugin wraps ``pack`` and ``geometry_array`` in
``hydrobiped.hydraulics.circuit`` and ``hydrobiped.hydraulics.openloop``.  The reference runs are the
same for every mutation, so they are memoised in a temporary folder
(``HYDROBIPED_REFERENCE_CACHE``) by a first, unperturbed run, which must
pass.  Exit code 0 when every used constant is caught, 1 otherwise, 2 on bad
arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TESTS = ["tests/test_circuit.py", "tests/test_reference_effects.py",
         "tests/test_reference_motion.py"]
ENV_FIELD, ENV_FACTOR, ENV_DELTA = ("HYDROBIPED_MUTATE", "HYDROBIPED_MUTATE_FACTOR",
                                    "HYDROBIPED_MUTATE_DELTA")
CIRCUIT_SECTIONS = ("pump", "pump_relief", "variable_relief", "cylinder", "volumes", "oil",
                    "valves", "pfcv", "linkage", "load", "effects")
# read by no law of the circuit (kept for extensions or for other modules)
UNUSED = {"oil.temperature": "no law uses it", "oil.viscosity_40c": "no law uses it",
          "oil.viscosity_100c": "no law uses it",
          "linkage.theta_min": "working range, not read by the kernel",
          "linkage.theta_max": "working range, not read by the kernel"}
ZERO_SHIFT = 1e-3     # m, for linkage coordinates whose nominal value is 0


# ------------------------------------------------------------ pytest plugin
def _perturb(obj, name: str, factor: float, delta: float):
    return dataclasses.replace(obj, **{name: getattr(obj, name) * factor + delta})


def pytest_configure(config):
    """Loaded with ``-p mutation_check``: perturb the kernel's constant."""
    target = os.environ.get(ENV_FIELD)
    if not target:
        return
    import hydrobiped.hydraulics.openloop as bench
    import hydrobiped.hydraulics.circuit as circuit
    sec, name = target.split(".")
    factor = float(os.environ.get(ENV_FACTOR, "1"))
    delta = float(os.environ.get(ENV_DELTA, "0"))
    if sec == "linkage":
        orig_g = circuit.geometry_array

        def geometry(lk):
            return orig_g(_perturb(lk, name, factor, delta))
        circuit.geometry_array = bench.geometry_array = geometry
    else:
        orig_pack = circuit.pack

        def pack(model):
            return orig_pack(model.replace(**{sec: _perturb(getattr(model, sec), name,
                                                            factor, delta)}))
        circuit.pack = bench.pack = pack


# ------------------------------------------------------------------ driver
def constants(only: str | None):
    """(dotted name, nominal SI value, file unit, unit scale) of every field of
    the circuit's sections (``only``: comma-separated sections or fields)."""
    from hydrobiped.params import Model
    m = Model()
    wanted = set(only.split(",")) if only else None
    out = []
    for sec in CIRCUIT_SECTIONS:
        obj = getattr(m, sec)
        for f in dataclasses.fields(obj):
            key = f"{sec}.{f.name}"
            if wanted and not (key in wanted or sec in wanted):
                continue
            out.append((key, getattr(obj, f.name), f.metadata["unit"], f.metadata["scale"]))
    return out


def run_tests(env_extra: dict, cache: str, tests, stop_first: bool) -> tuple[int, str]:
    env = dict(os.environ, HYDROBIPED_REFERENCE_CACHE=cache,
               PYTHONPATH=os.pathsep.join([str(ROOT / "scripts"),
                                           os.environ.get("PYTHONPATH", "")]), **env_extra)
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "mutation_check",
           "-p", "no:cacheprovider", "-rf", *(["-x"] if stop_first else []), *tests]
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def failures(output: str) -> list[str]:
    """Names of the failed tests in pytest's short summary."""
    return [m.split("::", 1)[-1] for m in re.findall(r"^FAILED (\S+)", output, re.M)]


def mutate(item, percent: float, cache: str, tests, stop_first: bool) -> dict:
    key, nominal, unit, scale = item
    row = dict(constant=key, unit=unit, nominal=nominal / scale)
    if key in UNUSED:
        return dict(row, result="unused", detail=UNUSED[key])
    if nominal == 0.0 and key.startswith("linkage."):
        factor, delta, change = 1.0, ZERO_SHIFT, "+1 mm"
    else:       # effects are 0 in the nominal model: scaled where a test sets them
        factor, delta, change = 1.0 + percent / 100.0, 0.0, f"{percent:+g}%"
    t0 = time.perf_counter()
    rc, out = run_tests({ENV_FIELD: key, ENV_FACTOR: repr(factor), ENV_DELTA: repr(delta)},
                        cache, tests, stop_first)
    row.update(change=change, seconds=round(time.perf_counter() - t0, 1))
    if rc == 1:
        failed = failures(out)
        more = f" (+{len(failed) - 1} more)" if len(failed) > 1 else ""
        return dict(row, result="caught", failed=failed, detail=(failed or ["?"])[0] + more)
    if rc == 0:
        return dict(row, result="NOT CAUGHT", detail="every test passed")
    return dict(row, result="error", detail=out.strip().splitlines()[-1] if out.strip() else "")


def _progress(row: dict) -> dict:
    """One plain line per finished constant on stderr (suits a log)."""
    print(f"{row['constant']}: {row['result']} {row['detail']}", file=sys.stderr, flush=True)
    return row


def print_table(rows) -> None:
    print(f"{'constant':34s} {'nominal':>16s} {'change':>7s}  result      caught by / note")
    for r in rows:
        nom = f"{r['nominal']:.6g} {r['unit']}".strip()
        print(f"{r['constant']:34s} {nom:>16s} {r.get('change', ''):>7s}  "
              f"{r['result']:10s}  {r['detail']}")
    used = [r for r in rows if r["result"] != "unused"]
    caught = sum(r["result"] == "caught" for r in used)
    print(f"\n{caught} of {len(used)} perturbed constants caught")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"hydrobiped: error: {message}\n")


def parse_args(argv):
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--percent", type=float, default=4.0, help="perturbation in %% (default 4)")
    ap.add_argument("--only", help="comma-separated sections or section.field names")
    ap.add_argument("--jobs", type=int, default=1, help="parallel test runs (default 1)")
    ap.add_argument("--tests", default=",".join(TESTS),
                    help="comma-separated test files (default: %(default)s)")
    ap.add_argument("--first", action="store_true",
                    help="stop each run at its first failing test (faster; counts only one)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    a = ap.parse_args(argv)
    if not (0.0 < abs(a.percent) <= 50.0):
        ap.exit(2, f"hydrobiped: error: --percent must be in (0, 50], got {a.percent:g}\n")
    if a.jobs < 1:
        ap.exit(2, f"hydrobiped: error: --jobs must be >= 1, got {a.jobs}\n")
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    items = constants(a.only)
    known = {k for k, *_ in constants(None)} | set(CIRCUIT_SECTIONS)
    bad = [w for w in (a.only.split(",") if a.only else []) if w not in known]
    if bad:
        print(f"hydrobiped: error: --only: {bad[0]!r} is not a circuit section or "
              "section.field (e.g. pfcv or pfcv.mass)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="hydrobiped-mutation-") as cache:
        tests = a.tests.split(",")
        rc, out = run_tests({}, cache, tests, True)   # nominal: must pass, fills the cache
        if rc != 0:
            print("hydrobiped: error: the unperturbed tests fail:\n" + out, file=sys.stderr)
            return 1
        with ThreadPoolExecutor(max_workers=a.jobs) as pool:
            rows = list(pool.map(
                lambda it: _progress(mutate(it, a.percent, cache, tests, a.first)), items))
    if a.json:
        print(json.dumps(rows, indent=1))
    else:
        print_table(rows)
    return 0 if all(r["result"] in ("caught", "unused") for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
