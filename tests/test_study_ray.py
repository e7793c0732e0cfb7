"""The Ray backend: the same runs as Ray tasks, batched as the local backend batches them, give
bit-identical Q tables, curves, traces and summaries; on a local Ray started by the runner, on
one already initialised, and on a two-node cluster started here with ``ray start`` and reached
with ``--address``. Skipped when Ray is not installed, unless ``$CI`` is set (then a missing Ray
is a failure). Slow: each test starts Ray."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import textwrap
import time
from pathlib import Path

import pytest

from frozenlab.cli import main
from frozenlab.study.config import parse_study, run_id
from frozenlab.study.runner import run_study
from frozenlab.study.store import load_run, run_config
from helpers import assert_same_runs, skip_or_fail, write_study

pytestmark = [pytest.mark.ray, pytest.mark.slow]

STUDY = textwrap.dedent("""
    name = "ray"
    seeds = [0, 7]
    algorithms = ["mc", "sarsa", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 200
    [environments]
    original = {}
    slippery = { slip = 0.3, actions = "valid" }
    [hyperparameters.mc]
    alpha = "visit_count"
""")


@pytest.fixture(scope="module")
def ray():
    try:
        import ray
    except ModuleNotFoundError:
        skip_or_fail("ray is not installed")
    return ray


def _names(out: Path) -> set[str]:
    return {p.name for p in (out / "runs").glob("batch-*.parquet")}


def test_ray_backend_is_bit_identical_to_local(ray, tmp_path, capsys):
    path = write_study(tmp_path, STUDY, "ray.toml")
    study = parse_study(STUDY)
    local = run_study(study, tmp_path / "local", workers=2, notice=lambda line: None,
                      traces="full")
    # through the command line: starts a local Ray with 2 CPUs and stops it afterwards
    code = main(["run", str(path), "--out", str(tmp_path / "ray"), "--backend", "ray",
                 "--workers", "2", "--traces", "full", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out.strip().splitlines()[-1])
    assert result["backend"] == "ray" and result["computed"] == local.computed == 12
    assert result["batches"] == local.batches > 1
    assert _names(tmp_path / "ray") == _names(tmp_path / "local")  # the same batches
    assert not ray.is_initialized()  # the Ray it started is shut down
    assert_same_runs(tmp_path / "ray", tmp_path / "local", [run_id(c) for c in study.runs])
    for config in study.runs:
        assert load_run(tmp_path / "ray", run_id(config))["config"] == run_config(config)
    # resuming with Ray skips everything, without needing to start it
    again = run_study(study, tmp_path / "ray", backend="ray", workers=2,
                      notice=lambda line: None)
    assert again.computed == 0 and again.skipped == 12


def test_ray_already_initialized_is_used_and_left_running(ray, tmp_path):
    study = parse_study(STUDY.replace("seeds = [0, 7]", "seeds = [7]"))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        report = run_study(study, tmp_path / "out", backend="ray", notice=lambda line: None)
        assert report.computed == 6
        assert ray.is_initialized()  # not ours to stop
    finally:
        ray.shutdown()
    local = run_study(study, tmp_path / "local", workers=1, notice=lambda line: None)
    assert local.computed == 6
    assert_same_runs(tmp_path / "out", tmp_path / "local", [run_id(c) for c in study.runs])


# --------------------------------------------------------------------------- a real cluster
def _free_ports(n: int) -> list[int]:
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _ours(marker: str) -> list[int]:
    """Pids of the processes whose command line names ``marker`` (this cluster's temp dir)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode("utf-8",
                                                                                  "replace")
        except OSError:
            continue
        if marker in cmdline:
            pids.append(int(entry.name))
    return pids


@pytest.fixture
def ray_cluster(ray):
    """A head and a second node on this machine, on free loopback ports, in a temp dir of their
    own; stopped afterwards by signalling only the processes of this cluster (``ray stop``
    would stop every Ray on the machine)."""
    exe = shutil.which("ray")
    if exe is None or not Path("/proc").is_dir():
        skip_or_fail("needs the ray command and /proc")
    temp = tempfile.mkdtemp(prefix="flray-", dir="/tmp")  # short: Ray's socket paths
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    (gcs, head_nm, head_om, head_agent, head_grpc, head_rt, head_metrics,
     node_nm, node_om, node_agent, node_grpc, node_rt, node_metrics) = _free_ports(13)
    base = [exe, "start", "--node-ip-address", "127.0.0.1", "--num-cpus", "1",
            "--disable-usage-stats"]
    head = base + ["--head", "--port", str(gcs), "--include-dashboard", "false",
                   "--temp-dir", temp,
                   "--node-manager-port", str(head_nm), "--object-manager-port", str(head_om),
                   "--dashboard-agent-listen-port", str(head_agent),
                   "--dashboard-agent-grpc-port", str(head_grpc),
                   "--runtime-env-agent-port", str(head_rt),
                   "--metrics-export-port", str(head_metrics),
                   "--min-worker-port", "0", "--max-worker-port", "0"]
    node = base + ["--address", f"127.0.0.1:{gcs}",
                   "--node-manager-port", str(node_nm), "--object-manager-port", str(node_om),
                   "--dashboard-agent-listen-port", str(node_agent),
                   "--dashboard-agent-grpc-port", str(node_grpc),
                   "--runtime-env-agent-port", str(node_rt),
                   "--metrics-export-port", str(node_metrics),
                   "--min-worker-port", "0", "--max-worker-port", "0"]
    try:
        for cmd in (head, node):
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=180)
            if proc.returncode != 0:
                pytest.fail(f"{' '.join(cmd[:3])} failed: {proc.stderr[-2000:]}")
        yield f"127.0.0.1:{gcs}"
    finally:
        for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            for pid in _ours(temp):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, sig)
            deadline = time.monotonic() + wait
            while _ours(temp) and time.monotonic() < deadline:
                time.sleep(0.1)
        shutil.rmtree(temp, ignore_errors=True)


def test_address_of_a_two_node_cluster(ray, ray_cluster, tmp_path, capsys):
    ray.init(address=ray_cluster, include_dashboard=False, log_to_driver=False)
    try:
        assert sum(n["Alive"] for n in ray.nodes()) == 2
        assert ray.cluster_resources()["CPU"] == 2
    finally:
        ray.shutdown()
    path = write_study(tmp_path, STUDY, "ray.toml")
    study = parse_study(STUDY)
    local = run_study(study, tmp_path / "local", workers=2, notice=lambda line: None)
    code = main(["run", str(path), "--out", str(tmp_path / "ray"), "--backend", "ray",
                 "--address", ray_cluster, "--workers", "2", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out.strip().splitlines()[-1])
    assert result["computed"] == 12 and result["batches"] == local.batches
    assert not ray.is_initialized()  # the driver disconnected; the cluster is the fixture's
    assert _names(tmp_path / "ray") == _names(tmp_path / "local")
    assert_same_runs(tmp_path / "ray", tmp_path / "local", [run_id(c) for c in study.runs])
    # without --workers, batches for the cluster's CPUs (2 here): the same batches again
    again = run_study(study, tmp_path / "ray2", backend="ray", address=ray_cluster,
                      notice=lambda line: None)
    assert again.workers == 2 and _names(tmp_path / "ray2") == _names(tmp_path / "local")
    assert_same_runs(tmp_path / "ray2", tmp_path / "local", [run_id(c) for c in study.runs])
