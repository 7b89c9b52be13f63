"""The matrix runner: isolation of failures, budgets from outside, resume, locking."""

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness import store
from harness.data.catalogue import generator_version
from harness.errors import HarnessError

FAULTS = str(Path(__file__).parent / "faults")

PENDULUM = """\
name: {name}
base:
  algorithm: td3
  dataset: null
  task: {{name: Pendulum-v1, horizon: 50}}
  learner: {{hidden: [32, 32]}}
  budget: {{env_steps: {env_steps}}}
  eval_every: 2
  eval_episodes: 1
  checkpoint_every: 1
  log_every: 25
  record: false
matrix:
  seed: {seeds}
budget: {{wall_seconds: {wall}, memory_mb: {memory}}}
executor: {{grace_seconds: 5}}
"""


def suite_file(tmp_path, name="p", seeds="[0]", env_steps=200, wall=120, memory=2500):
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        PENDULUM.format(name=name, seeds=seeds, env_steps=env_steps, wall=wall, memory=memory)
    )
    return path


def harness(*args, env=None, wait=True, timeout=600):
    e = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", *args],
        env=e,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    if not wait:
        return proc
    out = proc.communicate(timeout=timeout)[0].decode()
    return proc.returncode, out


def wait_for_checkpoints(cells, timeout=120):
    """Until every cell has written its first checkpoint (a runner is then worth stopping)."""
    t0 = time.time()
    while not all((c / store.CHECKPOINT).exists() for c in cells):
        assert time.time() - t0 < timeout
        time.sleep(0.05)


def kill_after_a_checkpoint(cell, episodes=3, timeout=120):
    """SIGKILL a running cell once it has checkpointed and run `episodes` episodes."""
    t0 = time.time()
    while not (
        (cell / store.CHECKPOINT).exists() and store.read_status(cell).get("episode", 0) >= episodes
    ):
        assert time.time() - t0 < timeout
        time.sleep(0.05)
    os.kill(store.read_status(cell)["pid"], signal.SIGKILL)


def metrics(cell):
    return [
        ln
        for ln in (cell / store.METRICS).read_text().splitlines()
        if ",env_steps_per_s," not in ln
    ]


def test_failures_hangs_and_memory_hogs_are_recorded_while_the_rest_completes(tmp_path):
    # wall: the hang is cut at it; the healthy cell needs its start-up within it on a loaded host
    suite = suite_file(tmp_path, seeds="[0, 101, 102, 103]", wall=40, memory=1200)
    env = {
        "PYTHONPATH": FAULTS + os.pathsep + os.environ.get("PYTHONPATH", ""),
        "HARNESS_FAULTS": "1",
    }
    code, out = harness(
        "run", str(suite), "--runs-dir", str(tmp_path / "runs"), "--workers", "2", env=env
    )
    assert code == 1, out  # not every cell finished
    d = tmp_path / "runs" / "p"
    st = {c: store.read_status(d / c) for c in ("seed0", "seed101", "seed102", "seed103")}
    assert st["seed0"]["status"] == "done"
    assert st["seed101"]["status"] == "failed" and "injected failure" in st["seed101"]["error"]
    assert (
        st["seed102"]["status"] == "budget_exceeded"
        and st["seed102"]["stop_reason"] == "wall_seconds"
    )
    assert (
        st["seed103"]["status"] == "budget_exceeded" and st["seed103"]["stop_reason"] == "memory_mb"
    )
    # the traceback is in the log
    assert "injected failure" in (d / "seed101" / store.LOG).read_text()
    # the runner's own line for the failed cell carries the reason's one line
    assert "seed101: failed (RuntimeError: injected failure)" in out, out
    # `harness status` shows all of it.
    code, out = harness("status", str(d))
    assert (
        code == 0 and "budget_exceeded (wall_seconds)" in out and "failed" in out and "done" in out
    )


def test_rerun_skips_finished_resumes_killed_and_retries_failed_only_on_request(tmp_path):
    suite = suite_file(tmp_path, seeds="[0, 1]", env_steps=400)
    runs = tmp_path / "runs"
    straight_suite = suite_file(tmp_path, name="straight", seeds="[1]", env_steps=400)
    assert harness("run", str(straight_suite), "--runs-dir", str(runs), "--workers", "1")[0] == 0

    proc = harness("run", str(suite), "--runs-dir", str(runs), "--workers", "2", wait=False)
    cell = runs / "p" / "seed1"
    kill_after_a_checkpoint(cell)  # a cell killed at some point
    out = proc.communicate(timeout=300)[0].decode()
    assert store.read_status(cell)["status"] == "interrupted", out
    assert "killed by SIGKILL" in store.read_status(cell)["stop_reason"]

    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 0, out
    assert "1 cell already finished" in out
    assert store.read_status(cell)["status"] == "done" and store.read_status(cell)["resumed"]
    # same final metrics as uninterrupted
    assert metrics(cell) == metrics(runs / "straight" / "seed1")

    store.write_status(runs / "p" / "seed0", status="failed")
    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert (
        "2 cells already finished or failed" in out
        and store.read_status(runs / "p" / "seed0")["status"] == "failed"
    )
    code, out = harness("run", str(suite), "--runs-dir", str(runs), "--retry-failed")
    assert code == 0 and store.read_status(runs / "p" / "seed0")["status"] == "done"

    manifest = json.loads((runs / "p" / "manifest.json").read_text())
    assert (
        manifest["cell_order"] == ["seed0", "seed1"]
        and "torch" in manifest["versions"]
        and manifest["suite_text"].startswith("name: p")
    )


def test_a_cell_over_budget_continues_from_its_checkpoint_only_on_request(tmp_path):
    """As the peers' Cal-QL cell cut by the heap's creep under memory_mb, fixed since: a rerun
    leaves it be; --retry-exceeded continues it and it ends as a straight run does."""
    runs = tmp_path / "runs"
    straight = suite_file(tmp_path, name="straight", seeds="[1]", env_steps=400)
    assert harness("run", str(straight), "--runs-dir", str(runs))[0] == 0
    suite = suite_file(tmp_path, seeds="[1]", env_steps=400)
    proc = harness("run", str(suite), "--runs-dir", str(runs), wait=False)
    cell = runs / "p" / "seed1"
    kill_after_a_checkpoint(cell)
    proc.communicate(timeout=300)
    store.write_status(cell, status="budget_exceeded", stop_reason="memory_mb")  # the cut

    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 0 and "--retry-exceeded continues those over budget" in out, out
    assert store.read_status(cell)["status"] == "budget_exceeded"
    code, out = harness("run", str(suite), "--runs-dir", str(runs), "--retry-exceeded")
    status = store.read_status(cell)
    assert code == 0 and status["status"] == "done" and status["resumed"], out
    assert metrics(cell) == metrics(runs / "straight" / "seed1")


def test_cells_runs_a_share_of_the_matrix_and_leaves_the_rest_planned(tmp_path):
    """--cells: a share of the suite now, the rest later."""
    suite = suite_file(tmp_path, seeds="[0, 1, 2]", env_steps=100)
    runs = tmp_path / "runs"
    code, out = harness("run", str(suite), "--runs-dir", str(runs), "--cells", "*1, seed2")
    assert code == 0, out
    d = runs / "p"
    assert [store.read_status(d / c)["status"] for c in ("seed0", "seed1", "seed2")] == [
        "pending",
        "done",
        "done",
    ]
    assert (d / "seed0" / store.CONFIG).exists()  # planned all the same
    code, out = harness("run", str(suite), "--runs-dir", str(runs), "--cells", "seed0", "--dry-run")
    assert code == 0 and "1 of 3 cells" in out and "seed0:" in out and "seed1:" not in out, out

    code, out = harness("run", str(suite), "--runs-dir", str(runs), "--cells", "ibrl__*")
    lines = out.strip().splitlines()
    assert code != 0 and len(lines) == 1, out
    assert "'ibrl__*' matches no cell of" in lines[0] and "seed0, seed1, seed2" in lines[0]

    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 0 and "2 cells already finished" in out, out
    assert store.read_status(d / "seed0")["status"] == "done"


def test_a_changed_suite_is_refused_unless_force_new(tmp_path):
    runs = tmp_path / "runs"
    suite = suite_file(tmp_path, env_steps=50)
    assert harness("run", str(suite), "--runs-dir", str(runs))[0] == 0
    # shorter (a longer budget alone continues the cells: the longer-budget test)
    suite.write_text(suite.read_text().replace("env_steps: 50", "env_steps: 40"))
    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 2 and "the suite changed" in out and "--force-new" in out
    code, out = harness("run", str(suite), "--runs-dir", str(runs), "--force-new")
    assert code == 0 and list(runs.glob("p.old-*"))


def test_the_manifest_keeps_every_commit_the_store_ran_at(tmp_path):
    from harness.version import git_commit
    from reports.report import _code_line

    runs = tmp_path / "runs"
    suite = suite_file(tmp_path, env_steps=50)
    assert harness("run", str(suite), "--runs-dir", str(runs))[0] == 0
    path = runs / "p" / store.MANIFEST
    manifest = json.loads(path.read_text())
    assert [h["commit"] for h in manifest["git_history"]] == [git_commit()]
    assert _code_line(manifest) == f"git {git_commit()}"
    # as if the first run had been at another commit
    manifest["git_history"] = [{"commit": "a" * 40, "since": "2026-01-01T00:00:00+00:00"}]
    path.write_text(json.dumps(manifest))
    assert harness("run", str(suite), "--runs-dir", str(runs))[0] == 0
    manifest = json.loads(path.read_text())
    assert [h["commit"] for h in manifest["git_history"]] == ["a" * 40, git_commit()]
    line = _code_line(manifest)
    assert line.startswith("git aaaaaaaaaa from 2026-01-01") and git_commit()[:10] in line


def test_a_cell_never_started_takes_the_changed_suite(tmp_path):
    """Only cells with results make a changed suite refused; one planned but never started
    (its config and a pending status alone) takes the new config."""
    import shutil

    import yaml

    runs = tmp_path / "runs"
    suite = suite_file(tmp_path, seeds="[0, 1]", env_steps=50)
    assert harness("run", str(suite), "--runs-dir", str(runs))[0] == 0

    def as_never_started(cell: str) -> None:
        d = runs / "p" / cell
        for f in d.iterdir():
            if f.name != store.CONFIG:
                shutil.rmtree(f) if f.is_dir() else f.unlink()
        store.write_status(d, status="pending")

    as_never_started("seed1")
    suite.write_text(suite.read_text().replace("env_steps: 50", "env_steps: 40"))
    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 2 and "cell seed0 has a different stored config" in out, out
    env_steps = lambda c: yaml.safe_load((runs / "p" / c / store.CONFIG).read_text())["budget"][  # noqa: E731
        "env_steps"
    ]
    assert env_steps("seed0") == 50  # a refused run changes nothing
    as_never_started("seed0")
    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 0 and "taking the suite's changed config, not started yet: 2 cells" in out, out
    assert env_steps("seed0") == env_steps("seed1") == 40
    assert store.read_status(runs / "p" / "seed1")["env_step"] == 40


def test_a_setting_added_since_a_run_does_not_make_its_suite_changed(tmp_path):
    """A key added to TrainConfig later (eval_every_steps here) is absent from older cells'
    config.yaml; it takes the value that reproduces them, so the rerun skips them as finished."""
    import yaml

    runs = tmp_path / "runs"
    suite = suite_file(tmp_path, env_steps=50)
    assert harness("run", str(suite), "--runs-dir", str(runs))[0] == 0
    cfg = runs / "p" / "seed0" / store.CONFIG
    raw = yaml.safe_load(cfg.read_text())
    del raw["eval_every_steps"]
    cfg.write_text(yaml.safe_dump(raw))
    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 0 and "1 cell already finished" in out, out


def test_second_runner_on_the_same_folder_refuses_and_dead_holders_leave_no_lock(tmp_path):
    from harness.run.runner import suite_lock

    d = tmp_path / "runs" / "p"
    with (
        suite_lock(d),
        pytest.raises(HarnessError, match="in use by another `harness run`"),
        suite_lock(d),
    ):
        pass
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from harness.run.runner import suite_lock\nimport time\n"
            f"with suite_lock(__import__('pathlib').Path('{d}')):\n"
            "    print('held', flush=True); time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
    )
    assert holder.stdout.readline().strip() == b"held"
    with pytest.raises(HarnessError), suite_lock(d):
        pass
    holder.kill()
    holder.wait()
    with suite_lock(d):  # the kernel released it with the dead process
        pass


def test_ctrl_c_stops_cleanly_and_a_later_run_continues(tmp_path):
    suite = suite_file(tmp_path, seeds="[0, 1]", env_steps=2000)
    runs = tmp_path / "runs"
    proc = harness("run", str(suite), "--runs-dir", str(runs), "--workers", "2", wait=False)
    cells = [runs / "p" / "seed0", runs / "p" / "seed1"]
    wait_for_checkpoints(cells)
    proc.send_signal(signal.SIGINT)
    out = proc.communicate(timeout=120)[0].decode()
    assert proc.returncode == 130, out
    for c in cells:
        st = store.read_status(c)
        assert st["status"] == "interrupted" and st["env_step"] < 2000, st
    code, out = harness("run", str(suite), "--runs-dir", str(runs))
    assert code == 0, out
    assert all(
        store.read_status(c)["status"] == "done" and store.read_status(c)["resumed"] for c in cells
    )


def test_generated_datasets_are_made_once_before_the_cells_start(tmp_path):
    suite = tmp_path / "d.yaml"
    suite.write_text(
        "name: d\nbase:\n  dataset_demos: 1\n  dataset_seed: 7\n  task: {horizon: 20}\n"
        "  learner: {hidden: [16]}\n"
        "  budget: {pretrain_steps: 20, env_steps: 20}\n  eval_episodes: 1\n  record: false\n"
        "matrix:\n  algorithm: [td3]\n  dataset: [lift-ph]\n  task.obs_keys: [robomimic, thesis]\n"
    )
    code, out = harness("run", str(suite), "--runs-dir", str(tmp_path / "runs"), "--workers", "2")
    assert code == 0, out
    assert (
        "harness: generating before the cells start: dataset lift-ph (1)" in out
        and "harness: dataset lift-ph (1) ready" in out
    )
    # then the thesis cell's obs, recomputed from the file's states, also once and before the cells
    assert (
        "harness: recomputing before the cells start: obs of "
        f"lift-ph-v{generator_version('lift-ph')}-n1-s7.hdf5 from its states" in out
    ), out
    assert "recomputing every obs" not in "".join(
        p.read_text() for p in (tmp_path / "runs" / "d").glob("*/train.log")
    )
    assert (tmp_path / "runs" / "d" / "datasets.log").stat().st_size > 0
    code, out = harness("run", str(suite), "--runs-dir", str(tmp_path / "runs"))
    assert "generating" not in out and "recomputing" not in out


def _job(lines: list[str], code: int = 0, pause: float = 0.15) -> list[str]:
    """A stand-in dataset job: prints `lines` `pause` s apart, then exits `code`."""
    body = (
        f"import sys, time\nfor ln in {lines!r}:\n    print(ln, flush=True); time.sleep({pause})\n"
    )
    return [sys.executable, "-c", body + f"sys.exit({code})"]


def test_a_dataset_job_shows_its_progress_and_the_time_left(tmp_path, monkeypatch, capsys):
    from harness.run import runner

    monkeypatch.setattr(runner, "PROGRESS_SECONDS", 0.05)
    log = tmp_path / "datasets.log"
    demos = [f"  {k}/8 demos, {150 * k} steps, 250 steps/s" for k in range(1, 9)]
    runner._run_before_cells(
        [("dataset a", _job(demos)), ("dataset b", _job(["b: one line"]))], 2, log, "generating"
    )
    err = capsys.readouterr().err
    shown = [ln for ln in err.splitlines() if ln.startswith("harness: dataset a: ")]
    assert len(shown) >= 3, err  # lines as they come, not one at the end
    assert any(ln.endswith(" left") and "/8 demos" in ln for ln in shown), err
    assert "harness: dataset a ready" in err and "harness: dataset b ready" in err
    text = log.read_text()  # both jobs' whole output, line by line
    assert all(ln in text for ln in demos) and "b: one line" in text


def test_a_failed_dataset_job_is_named_by_its_own_last_line(tmp_path):
    from harness.run import runner

    busy = _job([f"  {k}/40 demos" for k in range(1, 41)], pause=0.05)  # still writing
    failing = _job(["harness: error: can-mg: the controller refused"], code=1)
    with pytest.raises(HarnessError) as err:
        runner._run_before_cells(
            [("dataset a", busy), ("dataset b", failing)], 2, tmp_path / "d.log", "generating"
        )
    assert str(err.value).startswith(
        "generating dataset b failed: can-mg: the controller refused (log: "
    ), err.value


def test_progress_names_the_phase_a_cell_is_in(tmp_path):
    """A cell without demos never pretrains: its progress is env steps from the start."""
    from harness.run.status import cell_progress

    cell = tmp_path / "c"
    cell.mkdir()
    budget = {"pretrain_steps": 100, "env_steps": 400}
    (cell / store.CONFIG).write_text(json.dumps({"dataset": None, "budget": budget}))
    store.write_status(cell, status="running", grad_step=0, env_step=0)
    assert cell_progress(cell) == ("env 0/400", 0.0)
    (cell / store.CONFIG).write_text(json.dumps({"dataset": "lift-mg", "budget": budget}))
    assert cell_progress(cell) == ("pretrain 0/100", 0.0)
    store.write_status(cell, status="running", grad_step=100, env_step=200)
    assert cell_progress(cell) == ("env 200/400", 0.75)


def test_a_running_cell_shows_when_its_phase_ends_at_the_rate_it_runs(tmp_path):
    """The rate is steps over the cell's own wall clock (status wall_seconds) since the view
    first saw it in its phase: a resume's earlier steps and a queue wait do not count."""
    from harness.run.runner import ProgressView
    from harness.run.status import cell_phase, duration_text

    cell = tmp_path / "c"
    cell.mkdir()
    budget = {"pretrain_steps": 100, "env_steps": 400}
    (cell / store.CONFIG).write_text(json.dumps({"dataset": "lift-mg", "budget": budget}))
    view = ProgressView(tmp_path, ["c"], 1, 0)
    status = lambda **kw: store.write_status(cell, status="running", **kw)  # noqa: E731

    def eta() -> str:
        phase = cell_phase(cell)
        return view._phase_text(phase, view._phase_left("c", phase))

    status(grad_step=40, env_step=0, wall_seconds=500.0)
    assert eta() == ""  # no rate yet (a resumed cell's 40 steps do not count)
    status(grad_step=70, env_step=0, wall_seconds=560.0)
    assert eta() == ", pretraining done in ~1.0 min"  # 30 steps a minute
    status(grad_step=100, env_step=100, wall_seconds=700.0)
    assert eta() == ""  # a new phase: its rate starts again
    status(grad_step=100, env_step=130, wall_seconds=730.0)
    assert eta() == ", env steps done in ~4.5 min"  # 1 a second, 270 left
    status(grad_step=100, env_step=110, wall_seconds=710.0)  # back to a checkpoint (a lost node)
    assert eta() == ""
    status(grad_step=100, env_step=210, wall_seconds=760.0)
    assert eta() == ", env steps done in ~1.6 min"  # 2 a second since 110
    view.running["c"] = 0.0
    assert "env steps done in" in _ticked(view)
    (cell / store.STATUS).write_text("[]")  # damaged from outside: the view goes on
    assert eta() == "" and "status unreadable" in _ticked(view)
    assert (duration_text(5399), duration_text(3.5 * 3600)) == ("90.0 min", "3.5 h")


def _ticked(view) -> str:
    err = io.StringIO()
    view._last = float("-inf")
    with contextlib.redirect_stderr(err):
        view.tick(workers=1)
    return err.getvalue()


def test_the_suite_eta_counts_a_resumed_cells_whole_wall_time(tmp_path):
    from harness.run.runner import ProgressView
    from harness.run.status import cell_phase, duration_text

    for c in ("a", "b", "c", "d"):
        (tmp_path / c).mkdir()
        (tmp_path / c / store.CONFIG).write_text(json.dumps({"budget": {"env_steps": 10}}))
    store.write_status(tmp_path / "a", status="done", wall_seconds=7200.0)  # 2 h over 3 resumes
    store.write_status(tmp_path / "b", status="failed", wall_seconds=9e9)  # an old run's wall
    (tmp_path / "c" / store.STATUS).write_text("[]")  # damaged: this process' share
    store.write_status(tmp_path / "d", status="diverged", wall_seconds=716.0)  # ended early
    view = ProgressView(tmp_path, ["a", "b", "c", "d"], 5, 0)
    for c, how in (("a", "done"), ("b", "failed"), ("c", "done"), ("d", "diverged")):
        view.start(c)
        view.done(c, how)  # each ended seconds after this process started it
    # a: its whole 2 h; c: this process' share; b and d ended early and say nothing of a cell's cost
    assert len(view.durations) == 2 and view.durations[0] == 7200.0 and view.durations[1] < 60
    assert view._eta(1, {}) == duration_text(sum(view.durations) / 2)  # the one cell left
    mean = sum(view.durations) / 2
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / store.CONFIG).write_text(json.dumps({"budget": {"env_steps": 10}}))
    store.write_status(tmp_path / "e", status="running", env_step=8, wall_seconds=5.0)
    view.start("e")  # the last cell, 8 of its 10 env steps done: a fifth of a cell left
    assert view._eta(1, {"e": cell_phase(tmp_path / "e")}) == duration_text(mean * 0.2)


def test_before_any_cell_finishes_the_suite_eta_is_guessed_from_the_running_cells(tmp_path):
    """A long suite's first hours: a cell's wall time is what a running cell in its last phase
    has run plus what its rate says is left; one still pretraining says nothing of that."""
    from harness.run.runner import ProgressView
    from harness.run.status import duration_text

    for c in ("a", "b"):
        (tmp_path / c).mkdir()
        budget = {"pretrain_steps": 10, "env_steps": 100}
        (tmp_path / c / store.CONFIG).write_text(json.dumps({"dataset": "x", "budget": budget}))
    view = ProgressView(tmp_path, ["a", "b", "c"], 3, 0)
    view.start("a")
    view.start("b")
    store.write_status(tmp_path / "b", status="running", grad_step=5, wall_seconds=50.0)
    store.write_status(
        tmp_path / "a", status="running", grad_step=10, env_step=20, wall_seconds=600.0
    )
    assert "ETA ?" in _ticked(view)  # no rate yet
    store.write_status(
        tmp_path / "a", status="running", grad_step=10, env_step=60, wall_seconds=1000.0
    )
    out = _ticked(view)  # 40 env steps in 400 s: 400 s left, a cell is ~1,400 s
    # owed: c (1) + a's 40% + b (1, pretraining) = 2.4 cells, on the one worker _ticked gives
    want = duration_text(1400.0 * 2.4) + " (no cell finished yet: from the running cells' rates)"
    assert f"ETA {want}" in out, out
    assert "env steps done in ~6.7 min" in out


def test_how_a_cell_ended_from_outside_is_recorded(tmp_path):
    """A resubmitted cell still held by its old process stays resumable (not failed); a kill by
    a signal without a name (a real-time one) is still a resumable interruption."""
    from harness.run.executors import CellResult, settle_status

    cell = tmp_path / "c"
    cell.mkdir()
    store.write_status(cell, status="running")
    st = settle_status(CellResult(str(cell), None, "held", 1.0), None)
    assert (st["status"], st["stop_reason"]) == (
        "interrupted",
        "its previous process still held it",
    )
    store.write_status(cell, status="running")
    st = settle_status(CellResult(str(cell), -40, None, 1.0), None)
    assert (st["status"], st["stop_reason"]) == ("interrupted", "killed by signal 40")


def test_time_left_is_each_unfinished_cells_variant_mean_less_what_it_has_run():
    from harness.run.status import time_left

    rows = [
        ("algorithm=a", "done", 3600.0),
        ("algorithm=a", "done", 5400.0),  # a: 4500 s a cell
        ("algorithm=b", "done", 1800.0),  # b: 1800 s; every done cell: 3600 s
        ("algorithm=a", "running", 1500.0),  # 4500 - 1500
        ("algorithm=b", "interrupted", 2000.0),  # past its variant's mean: 0, never negative
        ("algorithm=c", "pending", None),  # no done cell of c: the mean of all, 3600
        ("algorithm=a", "failed", 100.0),  # not rerun by itself: nothing
        ("algorithm=b", "diverged", 10.0),  # finished
    ]
    assert time_left(rows) == 3000.0 + 0.0 + 3600.0
    assert time_left([("a", "running", 10.0), ("a", "pending", None)]) is None  # none done yet
    assert time_left([("a", "done", 10.0), ("a", "failed", 5.0)]) is None  # none left to run


def test_status_ends_with_the_counts_and_the_cell_time_left(tmp_path, capsys):
    from harness.run.status import status_cli

    cells = {"a__seed0": "done", "a__seed1": "running", "b__seed0": "pending"}
    walls = {"a__seed0": 7200.0, "a__seed1": 1800.0}
    store.write_json(
        tmp_path / store.MANIFEST,
        {
            "cells": {c: {"keys": {"algorithm": c[0], "seed": int(c[-1])}} for c in cells},
            "cell_order": list(cells),
        },
    )
    for c, st in cells.items():
        (tmp_path / c).mkdir()
        (tmp_path / c / store.CONFIG).write_text(json.dumps({"budget": {"env_steps": 10}}))
        extra = {"wall_seconds": walls[c]} if c in walls else {}
        store.write_status(tmp_path / c, status=st, env_step=5, **extra)
    assert status_cli(type("Args", (), {"suite_dir": str(tmp_path)})()) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    # a__seed1: 2 h - 0.5 h; b__seed0: no done b cell, the mean of the done ones, 2 h
    assert last == (
        "3 cells: 1 done, 1 running, 1 pending; about 3.5 h of cell time left at the done "
        "cells' wall times (per variant; divide by the workers)"
    ), last
    for c in cells:
        store.write_status(tmp_path / c, status="done", env_step=10, wall_seconds=60.0)
    assert status_cli(type("Args", (), {"suite_dir": str(tmp_path)})()) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "3 cells: 3 done"  # none left


def test_status_columns_line_up_past_a_long_stop_reason(tmp_path, capsys):
    """A diverged cell's reason is wider than the status column: the columns after it move
    out for every row, so progress and wall still read as columns."""
    from harness.run.status import status_cli

    reasons = {"a__seed0": "q1_max = 105.9, beyond q_bound 100", "a__seed1": None}
    store.write_json(tmp_path / store.MANIFEST, {"cells": {c: {} for c in reasons}})
    for c, reason in reasons.items():
        (tmp_path / c).mkdir()
        (tmp_path / c / store.CONFIG).write_text(json.dumps({"budget": {"env_steps": 10}}))
        extra = {"stop_reason": reason} if reason else {}
        status = "diverged" if reason else "done"
        store.write_status(tmp_path / c, status=status, env_step=5, wall_seconds=60.0, **extra)
    assert status_cli(type("Args", (), {"suite_dir": str(tmp_path)})()) == 0
    header, *rows = capsys.readouterr().out.splitlines()[:3]
    assert "diverged (q1_max = 105.9, beyond q_bound 100)" in rows[0], rows
    starts = {line.index("env 5/10") for line in rows}
    assert starts == {header.index("progress")}, (header, rows)


def test_status_tells_a_running_cell_whose_process_died_unannounced(tmp_path, capsys):
    """A reboot or a SIGKILL of runner and cell together leaves status "running": `harness
    status` says the recorded process is gone (a rerun resumes it), and a restart by the runner
    drops the last run's reason and pid before the cell writes its own."""
    import socket
    import threading

    from harness.run.executors import Job
    from harness.run.runner import _execute
    from harness.run.status import status_cli

    dead = subprocess.Popen(["true"])
    dead.wait()
    here = socket.gethostname()
    cases = {
        "dead": {"pid": dead.pid, "host": here},
        "alive": {"pid": os.getpid(), "host": here},
        "elsewhere": {"pid": dead.pid, "host": here + "-other"},  # another node's: unknown
        "old": {"pid": dead.pid},  # a status file from before `host`
    }
    store.write_json(tmp_path / store.MANIFEST, {"cells": {c: {} for c in cases}})
    for c, extra in cases.items():
        (tmp_path / c).mkdir()
        (tmp_path / c / store.CONFIG).write_text(json.dumps({"budget": {"env_steps": 10}}))
        store.write_status(tmp_path / c, status="running", stop_reason="SIGTERM", **extra)
    assert status_cli(type("Args", (), {"suite_dir": str(tmp_path)})()) == 0
    out = capsys.readouterr().out
    assert f"stopped (pid {dead.pid} gone)" in out, out
    assert sum(f"pid {dead.pid} gone" in ln for ln in out.splitlines()) == 1, out
    assert "4 cells: 3 running, 1 stopped" in out.splitlines()[-1], out

    class Starts:
        stop = threading.Event()

        def map(self, jobs, on_start, on_done, tick):
            for job in jobs:
                on_start(job)

    view = type("View", (), {"start": lambda self, name: None})()
    _execute(Starts(), [Job(str(tmp_path / "dead"), None, None)], view, 1)
    st = store.read_status(tmp_path / "dead")
    assert (st["status"], st["stop_reason"], st["pid"]) == ("running", None, None)
    assert status_cli(type("Args", (), {"suite_dir": str(tmp_path)})()) == 0
    assert "gone" not in capsys.readouterr().out


def test_a_cell_records_its_pid_and_host(tmp_path):
    import socket

    suite = suite_file(tmp_path, env_steps=100)
    code, out = harness("run", str(suite), "--runs-dir", str(tmp_path / "runs"))
    assert code == 0, out
    st = store.read_status(tmp_path / "runs" / "p" / "seed0")
    assert st["host"] == socket.gethostname() and isinstance(st["pid"], int), st
    assert not store.process_gone(st)  # done: never "gone", whatever its pid


def test_a_stalled_cell_is_stopped_left_interrupted_and_a_rerun_resumes_it_exactly(tmp_path):
    """A cell whose process uses no CPU time and writes no status (here SIGSTOPped, as the cell
    that hung in a futex after a full disk) is stopped after executor.stall_seconds; the next
    cell runs, and a rerun resumes the stalled one to the metrics of an uninterrupted run."""
    text = suite_file(tmp_path, seeds="[0, 1]", env_steps=600).read_text()
    stall = "executor: {grace_seconds: 2, stall_seconds: 4}"
    (tmp_path / "p.yaml").write_text(text.replace("executor: {grace_seconds: 5}", stall))
    suite = str(tmp_path / "p.yaml")
    straight = tmp_path / "straight"
    assert harness("run", suite, "--runs-dir", str(straight), "--cells", "seed0")[0] == 0
    runs = tmp_path / "runs"
    proc = harness("run", suite, "--runs-dir", str(runs), "--workers", "1", wait=False)
    cell = runs / "p" / "seed0"
    t0 = time.time()
    while not (
        (cell / store.CHECKPOINT).exists() and store.read_status(cell).get("episode", 0) >= 3
    ):
        assert time.time() - t0 < 120 and proc.poll() is None
        time.sleep(0.05)
    os.kill(store.read_status(cell)["pid"], signal.SIGSTOP)
    out = proc.communicate(timeout=300)[0].decode()
    st = store.read_status(cell)
    assert st["status"] == "interrupted" and st["stop_reason"].startswith("stalled"), (st, out)
    assert "seed0: interrupted" in out and "Traceback" not in out, out
    assert store.read_status(runs / "p" / "seed1")["status"] == "done", out  # the queue went on
    code, out = harness("run", suite, "--runs-dir", str(runs))
    assert code == 0 and store.read_status(cell)["status"] == "done", out
    assert metrics(cell) == metrics(straight / "p" / "seed0")


def test_a_longer_budget_continues_finished_cells_to_an_uninterrupted_runs_metrics(tmp_path):
    """Only the planned length grew (310 -> 600 env steps, the first stop mid-episode): the done
    cell goes on from its last episode-boundary checkpoint, to exactly the metrics of a cell run
    to 600 at once; any other change is still 'the suite changed'."""
    straight = tmp_path / "straight"
    long_suite = suite_file(tmp_path, name="p", env_steps=600)
    assert harness("run", str(long_suite), "--runs-dir", str(straight))[0] == 0
    runs = tmp_path / "runs"
    (tmp_path / "short").mkdir()
    short = suite_file(tmp_path / "short", env_steps=310)
    assert harness("run", str(short), "--runs-dir", str(runs))[0] == 0
    cell = runs / "p" / "seed0"
    assert store.read_status(cell)["env_step"] == 310
    code, out = harness("run", str(long_suite), "--runs-dir", str(runs))
    assert code == 0 and "going on to the suite's longer budget: 1 cell" in out, out
    st = store.read_status(cell)
    assert st["status"] == "done" and st["env_step"] == 600, st
    assert metrics(cell) == metrics(straight / "p" / "seed0")
    shorter = suite_file(tmp_path / "short", env_steps=300)  # shorter: not a continuation
    code, out = harness("run", str(shorter), "--runs-dir", str(runs))
    assert code == 2 and "the suite changed" in out, out
