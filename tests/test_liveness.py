"""`harness status` never shows a cell "running" that has no live process: a zombie is dead, and
so is a cell whose runner died before the cell wrote its own pid. A full disk ends the cell
being started "interrupted" (or leaves it "pending" where it never started), never "running"."""

from __future__ import annotations

import errno
import json
import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from test_run_files import _fill, small_disk  # noqa: F401 (a fixture)

from harness import store
from harness.run.executors import CellResult, Job, LocalExecutor, settle_status
from harness.run.status import status_cli

HERE = socket.gethostname()


def _suite(tmp_path: Path, cells: dict[str, dict]) -> Path:
    store.write_json(tmp_path / store.MANIFEST, {"cells": {c: {} for c in cells}})
    for c, fields in cells.items():
        (tmp_path / c).mkdir()
        (tmp_path / c / store.CONFIG).write_text(json.dumps({"budget": {"env_steps": 10}}))
        store.write_status(tmp_path / c, **fields)
    return tmp_path


def _status_lines(suite: Path, capsys) -> dict[str, str]:
    assert status_cli(type("Args", (), {"suite_dir": str(suite)})()) == 0
    lines = capsys.readouterr().out.splitlines()[1:]
    return {ln.split()[0]: ln for ln in lines if ln.split() and (suite / ln.split()[0]).is_dir()}


def test_a_zombie_cell_process_is_dead(tmp_path, capsys):
    """Exited, not reaped by its parent (a runner hung or stopped): signal 0 still finds it."""
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])
    try:
        for _ in range(200):  # until it has exited (its /proc entry says Z)
            with open(f"/proc/{zombie.pid}/stat", "rb") as fh:
                if fh.read().rsplit(b")", 1)[1].split()[0] == b"Z":
                    break
            threading.Event().wait(0.05)
        else:
            pytest.fail("the child never exited")
        assert not store.process_alive(zombie.pid) and store.process_alive(os.getpid())
        suite = _suite(tmp_path, {"z": {"status": "running", "pid": zombie.pid, "host": HERE}})
        assert f"stopped (pid {zombie.pid} gone)" in _status_lines(suite, capsys)["z"]
    finally:
        zombie.wait()


def test_a_cell_whose_runner_died_before_it_wrote_its_pid_is_not_running(tmp_path, capsys):
    dead = subprocess.Popen(["true"])
    dead.wait()
    suite = _suite(
        tmp_path,
        {
            "orphan": {"status": "running", "pid": None, "runner_pid": dead.pid, "host": HERE},
            "starting": {"status": "running", "pid": None, "runner_pid": os.getpid(), "host": HERE},
        },
    )
    lines = _status_lines(suite, capsys)
    assert f"stopped (its runner, pid {dead.pid}, gone before the cell started)" in lines["orphan"]
    assert " running " in lines["starting"] and "gone" not in lines["starting"]


def test_the_runner_records_its_pid_and_starts_no_cell_whose_status_it_cannot_write(
    tmp_path, monkeypatch
):
    from harness.run import executors, runner

    resumed = {"status": "interrupted", "exit_code": 3, "run_seconds": 167.4}  # its last run's
    suite = _suite(tmp_path, {"a": resumed, "b": {"status": "pending"}})
    started: list[str] = []

    def run_cell(cell_dir, *args):
        started.append(Path(cell_dir).name)
        st = store.read_status(cell_dir)
        assert (st["runner_pid"], st["host"], st["pid"]) == (os.getpid(), HERE, None)
        assert st["exit_code"] is None and st["run_seconds"] is None  # not this run's
        store.write_status(cell_dir, status="done")
        return CellResult(cell_dir, 0, None, 0.1)

    real_write = store.write_status

    def full_disk_for_b(cell_dir, **fields):
        if Path(cell_dir).name == "b" and fields.get("status") == "running":
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(cell_dir, **fields)

    monkeypatch.setattr(executors, "run_cell_process", run_cell)
    monkeypatch.setattr(store, "write_status", full_disk_for_b)
    view = runner.ProgressView(suite, ["a", "b"], 2, 0)
    jobs = [Job(str(suite / c), None, None) for c in ("a", "b")]
    assert runner._execute(LocalExecutor(1, 1.0), jobs, view, 1) is True  # the disk filled
    assert started == ["a"]
    assert store.read_status(suite / "b")["status"] == "pending"


def test_a_cell_that_exits_3_without_its_status_ends_interrupted(tmp_path):
    """`harness train` exits 3 on a full disk; where even its last status write failed, the
    runner says interrupted, not failed (a rerun resumes it)."""
    cell = tmp_path / "c"
    cell.mkdir()
    store.write_status(cell, status="running", pid=1, host=HERE)
    (cell / store.LOG).write_text("harness: no space left on device; the cell stops ...\n")
    st = settle_status(CellResult(str(cell), 3, None, 1.0), None)
    assert (st["status"], st["stop_reason"]) == ("interrupted", store.NO_SPACE)


def test_on_a_full_disk_the_cell_being_started_ends_interrupted_and_resumes(
    small_disk,  # noqa: F811
    tmp_path,
):
    cfg = tmp_path / "p.yaml"
    cfg.write_text(
        "algorithm: td3\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
        "learner: {hidden: [16, 16]}\nbudget: {env_steps: 100}\n"
        "eval_every: 1\neval_episodes: 1\nrecord: false\n"
    )
    cell = small_disk / "cell"
    cell.mkdir()
    store.write_status(cell, status="running", pid=None, runner_pid=os.getpid(), host=HERE)
    ballast = _fill(small_disk, leave=0)
    harness = [sys.executable, "-m", "harness.cli", "train", str(cfg), "--out", str(cell)]
    res = subprocess.run(harness, capture_output=True, text=True, timeout=300)
    assert res.returncode == 3 and "no space left on device" in res.stderr, res.stderr
    st = store.read_status(cell)
    assert (st["status"], st["stop_reason"]) == ("interrupted", store.NO_SPACE)
    ballast.unlink()
    res = subprocess.run(harness, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert store.read_status(cell)["status"] == "done"


def test_a_status_write_on_a_full_disk_goes_over_the_old_file(small_disk):  # noqa: F811
    cell = small_disk / "c"
    cell.mkdir()
    store.write_status(cell, status="running", pid=os.getpid(), host=HERE, env_step=10)
    _fill(small_disk, leave=0)
    with pytest.raises(OSError):
        (small_disk / "x").write_text("y" * 10000)  # the disk is full
    store.write_status(cell, status="interrupted", stop_reason=store.NO_SPACE)
    st = store.read_status(cell)
    assert (st["status"], st["stop_reason"], st["env_step"]) == ("interrupted", store.NO_SPACE, 10)
    assert not (cell / (store.STATUS + ".tmp")).exists()
