"""The dataset jobs `harness run` runs before the cells stop as the cells do: SIGTERM or SIGHUP
is one line, no job outlives the runner, the cells waiting on a job end "interrupted", and a
rerun goes on from there."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_runner import FAULTS, harness

from harness import store

SUITE = (
    "name: prep\nbase:\n  dataset_demos: 1\n  dataset_seed: SEED\n  task: {horizon: 20}\n"
    "  learner: {hidden: [16]}\n"
    "  budget: {pretrain_steps: 20, env_steps: 20}\n  eval_episodes: 1\n  record: false\n"
    "matrix:\n  algorithm: [td3, btd3]\n  dataset: [lift-ph]\n"
)


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as fh:
        return [int(p) for p in fh.read().split()]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_while_datasets_are_made_stops_like_the_cell_phase(tmp_path, sig):
    suite = tmp_path / "prep.yaml"
    suite.write_text(
        SUITE.replace("SEED", str(100 + sig))
    )  # a dataset of its own, made by no other test
    runs, gate = tmp_path / "runs", tmp_path / "gate"
    env = {
        "PYTHONPATH": FAULTS + os.pathsep + os.environ.get("PYTHONPATH", ""),
        "HARNESS_DEMOS_GATE": str(gate),
    }
    proc = harness("run", str(suite), "--runs-dir", str(runs), env=env, wait=False)
    log = runs / "prep" / "datasets.log"
    t0 = time.time()
    try:
        while not (log.exists() and "waiting at the test's gate" in log.read_text()):
            assert time.time() - t0 < 120 and proc.poll() is None
            time.sleep(0.05)
        jobs = _children(proc.pid)
        assert jobs  # the dataset job, held at the gate
        proc.send_signal(sig)
        out = proc.communicate(timeout=120)[0].decode()
    finally:  # a failed check leaves no runner (nor cells waiting at the gate) behind
        gate.touch()
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=60)
    gate.unlink()
    assert proc.returncode == 130, out
    assert "Traceback" not in out and out.count("harness: stopping") == 1, out
    assert not any(store.process_alive(pid) for pid in jobs), out  # none outlives the runner
    cells = sorted(p for p in (runs / "prep").iterdir() if p.is_dir())
    assert len(cells) == 2
    for cell in cells:
        st = store.read_status(cell)
        assert st["status"] == "interrupted", st
        assert st["stop_reason"] == "runner stopped while preparing its dataset", st
    assert store.read_manifest(runs / "prep")["last_ended"] is not None
    if sig != signal.SIGTERM:
        return
    gate.touch()
    code, out = harness("run", str(suite), "--runs-dir", str(runs), env=env)
    assert code == 0, out
    assert [store.read_status(c)["status"] for c in cells] == ["done", "done"]


def test_a_stop_before_the_jobs_returns_the_jobs_under_way_and_ends_them(tmp_path):
    """The unit under the signal: `stop` set mid-job terminates the running jobs, starts no
    queued one, and names the ones under way."""
    import sys
    import threading

    from harness.run.runner import _run_before_cells

    stop = threading.Event()
    sleeper = [sys.executable, "-c", "import time; print('up', flush=True); time.sleep(60)"]
    threading.Timer(1.0, stop.set).start()
    t0 = time.time()
    started = _run_before_cells(
        [("a", sleeper), ("b", sleeper), ("c", sleeper)], 2, tmp_path / "d.log", "generating", stop
    )
    assert started == ["a", "b"] and time.time() - t0 < 30


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_dataset_job_does_not_outlive_a_killed_runner(tmp_path):
    """A runner SIGKILLed while a dataset job runs (no signal handler runs): the job gets
    SIGTERM from the kernel, as a cell does, instead of generating on unwatched."""
    pid_file = tmp_path / "job.pid"
    job = f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); time.sleep(60)"
    runner = (
        "import sys\n"
        "from pathlib import Path\n"
        "from harness.run.runner import _run_before_cells\n"
        f"_run_before_cells([('a', [sys.executable, '-c', {job!r}])], 1, "
        f"Path({str(tmp_path / 'd.log')!r}), 'generating')\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", runner])
    deadline = time.time() + 30
    while not pid_file.exists() or not pid_file.read_text():
        assert time.time() < deadline and proc.poll() is None, "the job never started"
        time.sleep(0.1)
    pid = int(pid_file.read_text())
    proc.kill()
    proc.wait()
    while time.time() < deadline:
        if _gone(pid):
            return
        time.sleep(0.1)
    os.kill(pid, signal.SIGKILL)
    raise AssertionError("the dataset job outlived its runner")


def _gone(pid: int) -> bool:
    """Ended: no such process, or a zombie its new parent has not reaped yet."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True
