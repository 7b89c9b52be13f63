"""The Ray executor runs the same cells as the local one (slow: starts a local Ray head)."""

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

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
    subprocess.run([str(bindir / "ray"), "start", "--head", "--num-cpus", "2", "--temp-dir", temp, "--include-dashboard", "false", "--disable-usage-stats"],
                   env=env, check=True, capture_output=True, timeout=180)
    try:
        ray_run = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(suite), "--executor", "ray", "--address", "auto", "--runs-dir", str(tmp_path / "ray")],
                                 env=env, capture_output=True, text=True, timeout=600)
        assert ray_run.returncode == 0, ray_run.stdout + ray_run.stderr
    finally:
        subprocess.run([str(bindir / "ray"), "stop", "--force"], env=env, capture_output=True, timeout=120)
        shutil.rmtree(temp, ignore_errors=True)
    local = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(suite), "--runs-dir", str(tmp_path / "local")], capture_output=True, text=True, timeout=600)
    assert local.returncode == 0, local.stdout + local.stderr
    cells = sorted(p.name for p in (tmp_path / "local" / "r").iterdir() if p.is_dir())
    assert len(cells) == 4
    for cell in cells:
        a, b = (tmp_path / x / "r" / cell for x in ("ray", "local"))
        assert store.read_status(a)["status"] == store.read_status(b)["status"] == "done"
        strip = lambda p: [ln for ln in (p / store.METRICS).read_text().splitlines() if ",env_steps_per_s," not in ln]  # noqa: E731
        assert strip(a) == strip(b), cell
