"""A Ray cluster simulated on this machine: a head and a second worker node
(`ray start --head`, `ray start --address`), token authentication on; a small
study through `hydrobiped sweep --address` runs on both nodes."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

RAY = str(Path(sys.executable).with_name("ray"))
STUDY = """
name = "cluster"
[run]
what = "bench"
case = "sine-0.5"
controller = ["baseline", "proposed"]
periods = 1
batch = 1
[random]
samples = 4
seed = 3
[random.draw]
"pfcv.mass_kg" = {uniform = [0.7, 1.3], relative = true}
"""


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def _start(args: list[str], env: dict, log: Path) -> subprocess.Popen:
    """`ray start ... --block` in its own process group (stopped by that group's id)."""
    return subprocess.Popen([RAY, "start", *args, "--block", "--disable-usage-stats"],
                            env=env, stdout=open(log, "w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _wait_for(log: Path, proc: subprocess.Popen, text: str, timeout: float = 90.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if text in log.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.5)
    raise RuntimeError(f"ray node did not start: {log.read_text(errors='replace')[-2000:]}")


def _stop(proc: subprocess.Popen) -> None:
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    try:
        os.killpg(proc.pid, signal.SIGKILL)    # children left in the group
    except ProcessLookupError:
        pass


@pytest.fixture
def cluster(tmp_path):
    temp = tempfile.mkdtemp(prefix="hbray", dir="/tmp")     # short: socket paths
    token = secrets.token_hex(24)
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=token)
    gcs, *p = _free_ports(9)
    procs = []
    try:
        procs.append(_start(["--head", "--node-ip-address", "127.0.0.1", "--port", str(gcs),
                             "--num-cpus", "1", "--include-dashboard", "false",
                             "--dashboard-agent-listen-port", str(p[0]),
                             "--dashboard-agent-grpc-port", str(p[1]),
                             "--metrics-export-port", str(p[2]),
                             "--runtime-env-agent-port", str(p[3]), "--temp-dir", temp],
                            env, tmp_path / "head.log"))
        _wait_for(tmp_path / "head.log", procs[0], "Ray runtime started")
        procs.append(_start(["--address", f"127.0.0.1:{gcs}", "--node-ip-address", "127.0.0.1",
                             "--num-cpus", "1", "--dashboard-agent-listen-port", str(p[4]),
                             "--dashboard-agent-grpc-port", str(p[5]),
                             "--metrics-export-port", str(p[6]),
                             "--runtime-env-agent-port", str(p[7]), "--temp-dir", temp],
                            env, tmp_path / "worker.log"))
        _wait_for(tmp_path / "worker.log", procs[1], "Ray runtime started")
        time.sleep(1.0)
        yield f"127.0.0.1:{gcs}", env
    finally:
        for proc in reversed(procs):
            _stop(proc)
        shutil.rmtree(temp, ignore_errors=True)


def _sweep(study: Path, out: Path, address: str, env: dict):
    return subprocess.run([sys.executable, "-m", "hydrobiped.cli", "sweep", str(study),
                           "--out", str(out), "--address", address, "--json", "--no-plots"],
                          env=env, capture_output=True, text=True, timeout=300)


def test_study_runs_on_both_nodes_of_a_token_cluster(tmp_path, cluster):
    address, env = cluster
    study = tmp_path / "cluster.toml"
    study.write_text(STUDY)
    res = _sweep(study, tmp_path / "out", address, env)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads(res.stdout)
    assert summary["nodes"] == 2 and summary["ran"] == 8 and summary["failed"] == 0
    import pyarrow.parquet as pq
    nodes = pq.read_table(tmp_path / "out" / "results.parquet").column("node_id").to_pylist()
    assert len(set(nodes)) == 2, nodes
    # a driver without the cluster's token is refused: one line, exit 2
    bad = dict(env, RAY_AUTH_TOKEN=secrets.token_hex(24))
    res = _sweep(study, tmp_path / "out2", address, bad)
    assert res.returncode == 2, res.stderr[-3000:]
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("hydrobiped: error: --address") and "token" in last
