"""The Ray executor runs the same cells as the local one, and survives a lost node (slow: starts
Ray nodes on this machine)."""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from test_runner import harness, metrics, suite_file, wait_for_checkpoints

from harness import store

pytestmark = pytest.mark.slow

SUITE = """\
name: r
base:
  algorithm: td3
  dataset: null
  task: {name: Pendulum-v1, horizon: 50}
  learner: {hidden: [32, 32]}
  budget: {env_steps: 150}
  eval_every: 1
  eval_episodes: 1
  record: false
matrix:
  algorithm: [td3, btd3]
  seed: [0, 1]
"""


def test_ray_executor_gives_the_local_executors_results(tmp_path):
    pytest.importorskip("ray", reason="the ray extra: make test-slow installs it")
    suite = tmp_path / "r.yaml"
    suite.write_text(SUITE)
    bindir = Path(sys.executable).parent
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's socket paths must stay short
    env = {**os.environ, "RAY_AUTH_MODE": "disabled"}
    subprocess.run(
        [
            str(bindir / "ray"),
            "start",
            "--head",
            "--num-cpus",
            "2",
            "--temp-dir",
            temp,
            "--include-dashboard",
            "false",
            "--disable-usage-stats",
        ],
        env=env,
        check=True,
        capture_output=True,
        timeout=180,
    )
    try:
        ray_run = subprocess.run(
            [
                sys.executable,
                "-m",
                "harness.cli",
                "run",
                str(suite),
                "--executor",
                "ray",
                "--address",
                "auto",
                "--runs-dir",
                str(tmp_path / "ray"),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert ray_run.returncode == 0, ray_run.stdout + ray_run.stderr
    finally:
        subprocess.run(
            [str(bindir / "ray"), "stop", "--force"], env=env, capture_output=True, timeout=120
        )
        shutil.rmtree(temp, ignore_errors=True)
    local = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "run",
            str(suite),
            "--runs-dir",
            str(tmp_path / "local"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert local.returncode == 0, local.stdout + local.stderr
    cells = sorted(p.name for p in (tmp_path / "local" / "r").iterdir() if p.is_dir())
    assert len(cells) == 4
    for cell in cells:
        a, b = (tmp_path / x / "r" / cell for x in ("ray", "local"))
        assert store.read_status(a)["status"] == store.read_status(b)["status"] == "done"
        strip = lambda p: [  # noqa: E731
            ln
            for ln in (p / store.METRICS).read_text().splitlines()
            if ",env_steps_per_s," not in ln
        ]
        assert strip(a) == strip(b), cell


def _kill(pids):
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def _parent(pid):
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


@pytest.mark.parametrize("loss", ["node_down", "cell_killed"])
def test_cells_of_a_lost_node_resume_on_a_surviving_one_to_the_uninterrupted_metrics(
    tmp_path, monkeypatch, loss
):
    """Two cells run on worker node A; node B joins. node_down: A dies hard, as a machine that
    goes down (the Ray workers running the cells, the cells and then the node's own processes
    SIGKILLed: no checkpoint at the episode's end). cell_killed: only the cells' processes are
    SIGKILLed (an OOM killer), their tasks return. Either way the runner records both as
    interrupted, resubmits them, they resume from their last checkpoints, and the metrics equal
    an uninterrupted local run's."""
    pytest.importorskip("ray", reason="the ray extra: make test-slow installs it")
    from ray.cluster_utils import Cluster

    monkeypatch.setenv("RAY_AUTH_MODE", "disabled")
    suite = suite_file(tmp_path, seeds="[0, 1]", env_steps=4000)
    straight, lost = tmp_path / "straight", tmp_path / "lost"
    code, out = harness("run", str(suite), "--runs-dir", str(straight), "--workers", "2")
    assert code == 0, out

    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's socket paths must stay short
    monkeypatch.setenv("RAY_TMPDIR", temp)
    fast_health = {
        "health_check_initial_delay_ms": 0,
        "health_check_period_ms": 1000,
        "health_check_failure_threshold": 3,
    }
    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 0, "include_dashboard": False, "_system_config": fast_health},
    )
    try:
        node_a = cluster.add_node(num_cpus=2)
        cluster.wait_for_nodes()
        proc = harness(
            "run",
            str(suite),
            "--executor",
            "ray",
            "--address",
            cluster.address,
            "--runs-dir",
            str(lost),
            wait=False,
        )
        cells = [lost / "p" / "seed0", lost / "p" / "seed1"]
        wait_for_checkpoints(cells, timeout=300)
        cluster.add_node(num_cpus=2)
        cluster.wait_for_nodes()
        statuses = [store.read_status(c) for c in cells]
        assert all(st["status"] == "running" for st in statuses), (
            "the cells ended before the loss; give them more env_steps"
        )
        pids = [st["pid"] for st in statuses]
        if loss == "node_down":
            _kill([_parent(pid) for pid in pids])  # the tasks can no longer return
        _kill(pids)
        if loss == "node_down":
            cluster.remove_node(node_a, allow_graceful=False)
        out = proc.communicate(timeout=600)[0].decode()
        assert proc.returncode == 0, out
    finally:
        cluster.shutdown()
        shutil.rmtree(temp, ignore_errors=True)
    how = "lost its node (" if loss == "node_down" else "was killed by SIGKILL;"
    for c in cells:
        line = next((ln for ln in out.splitlines() if ln.startswith(f"harness: {c.name} ")), "")
        assert how in line and line.endswith(
            "resuming it from its checkpoint on a node with room (1/2)"
        ), out
        st = store.read_status(c)
        assert st["status"] == "done" and st["resumed"], st
        assert st["pid"] not in pids
        assert metrics(c) == metrics(straight / "p" / c.name), c.name
