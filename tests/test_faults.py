"""The hostile-user fault sweep: every bad input is one line (file, key, fix), a non-zero exit, no
traceback, and nothing that existed before is changed or lost."""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_runner import harness, metrics, suite_file, wait_for_checkpoints

from harness import store
from harness.cli import main
from harness.data.demos import resolve_dataset
from harness.run.suites import load_suite

BASE = """\
name: f
base:
  algorithm: td3
  dataset: null
  task: {name: Pendulum-v1, horizon: 50}
  learner: {hidden: [32, 32]}
  budget: {env_steps: 100}
  record: false
matrix:
  seed: [0]
"""


def snapshot(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def one_line_error(code: int, out: str, *needles: str) -> None:
    lines = [ln for ln in out.strip().splitlines() if ln.strip()]
    assert code == 2 and "Traceback" not in out, out
    assert len(lines) == 1 and lines[0].startswith("harness: error: "), out
    for n in needles:
        assert n in lines[0], (n, out)


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        ("executor: {workers: -4}", "workers must be >= 1"),
        ("budget: {memory_mb: 1.0e+15}", "memory_mb must be <="),
        ("budget: {wall_seconds: .nan}", "finite number"),
        ("budget: {wall_seconds: .inf}", "finite number"),
        ("base: {q_bound: .nan}", "finite number"),
        ("matrix: {seed: [-1]}", "seed must be in [0, 4293967293)"),
        ("matrix: {seed: [1099511627776]}", "seed must be in [0, 4293967293)"),
        # found by a fault sweep: passed, then failed at the first evaluation (seed + its offset)
        ("matrix: {seed: [4294967295]}", "seed must be in [0, 4293967293)"),
        ("budget: {wall_seconds: " + "9" * 400 + "}", "finite number"),  # was an OverflowError
        ("base: {learner: {pi_lr: -0.001}}", "pi_lr and q_lr must be > 0"),
        ("base: {learner: {q_lr: .nan}}", "finite number"),
        ("base: {learner: {hidden: [0]}}", "hidden must list layer widths in [1, 65,536]"),
        ("base: {learner: {hidden: []}}", "hidden must list layer widths in [1, 65,536]"),
        # found by a fault sweep: each passed, then was a torch or numpy traceback mid-run
        ("base: {learner: {hidden: [1e30]}}", "hidden must list layer widths in [1, 65,536]"),
        ("base: {learner: {batch_size: 1e30}}", "batch_size must be <= 16,777,216"),
        ("base: {learner: {n_random: 1e24}}", "n_random must be <= 16,777,216"),
        ("base: {learner: {diag_pairs: 1e24}}", "diag_pairs must be <= 16,777,216"),
        ("base: {learner: {n_critics: 1e9}}", "n_critics must be <= 1,024"),
        ("base: {algorithm: sac, learner: {n_critics: 1e30}}", "n_critics must be <= 1,024"),
        ("base: {threads: 1e30}", "threads must be <= 4096"),
        ("base: {device: tpu}", "device must be cpu, cuda or cuda:N"),
        ("name: '..'", "must start with a letter or digit"),
        ("name: .hidden", "must start with a letter or digit"),
    ],
)
def test_values_that_would_break_later_are_refused_up_front(tmp_path, capsys, edit, needle):
    key, value = edit.split(": ", 1)
    text = BASE
    if key == "base":
        import yaml

        extra = yaml.safe_load(value)
        doc = yaml.safe_load(BASE)
        for k, v in extra.items():
            doc["base"][k] = {**doc["base"].get(k, {}), **v} if isinstance(v, dict) else v
        text = yaml.safe_dump(doc)
    elif key == "name":
        text = BASE.replace("name: f", edit)
    elif key == "matrix":
        text = BASE.replace("matrix:\n  seed: [0]\n", edit + "\n")
    else:
        text = BASE + edit + "\n"
    (tmp_path / "s.yaml").write_text(text)
    code = main(
        ["run", str(tmp_path / "s.yaml"), "--runs-dir", str(tmp_path / "runs"), "--dry-run"]
    )
    one_line_error(code, capsys.readouterr().err, needle, str(tmp_path / "s.yaml"))


@pytest.mark.parametrize("algorithm", ["bc", "ibrl", "sac"])
def test_every_learner_shares_the_size_ceilings(tmp_path, capsys, algorithm):
    import yaml

    doc = yaml.safe_load(BASE)
    doc["base"].update(algorithm=algorithm, learner={"batch_size": 2**24 + 1})
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(doc))
    code = main(["run", str(tmp_path / "s.yaml"), "--runs-dir", str(tmp_path / "r"), "--dry-run"])
    one_line_error(code, capsys.readouterr().err, "batch_size must be <= 16,777,216")


def test_a_replay_buffer_too_large_to_allocate_is_one_line_naming_its_key(
    tmp_path, capsys, tiny_config
):
    config = tiny_config(extra="replay_capacity: 100000000000000000000")  # 1e20 rows
    code = main(["train", str(config), "--out", str(tmp_path / "cell")])
    one_line_error(code, capsys.readouterr().err, "replay_capacity", "lower replay_capacity")


@pytest.mark.parametrize(
    ("env_kwargs", "needle"),
    [
        ("{control_freq: -1}", "Control frequency -1 is invalid"),
        ("{controller_configs: {type: NOPE}}", "NOPE"),
    ],
)
def test_env_kwargs_robosuite_refuses_are_one_line(
    tmp_path, capsys, tiny_config, env_kwargs, needle
):
    config = tiny_config(extra=f"task: {{horizon: 40, env_kwargs: {env_kwargs}}}")
    code = main(["train", str(config), "--out", str(tmp_path / "cell")])
    one_line_error(code, capsys.readouterr().err, "task.env_kwargs", needle)


def test_a_negative_dataset_seed_on_the_command_line(tmp_path):
    code, out = harness(
        "demos",
        "make",
        "lift-ph",
        "--demos",
        "1",
        "--seed",
        "-1",
        "--out",
        str(tmp_path / "d.hdf5"),
    )
    assert code == 2 and "--seed" in out and "[0, 2^32)" in out and "Traceback" not in out, out
    assert not (tmp_path / "d.hdf5").exists()


@pytest.mark.parametrize("workers", ["0", "-1", "two"])
def test_bad_worker_counts_on_the_command_line(tmp_path, workers):
    (tmp_path / "s.yaml").write_text(BASE)
    code, out = harness(
        "run", str(tmp_path / "s.yaml"), "--runs-dir", str(tmp_path / "runs"), "--workers", workers
    )
    assert code == 2 and "--workers" in out and "Traceback" not in out, out
    assert not (tmp_path / "runs").exists()


def test_a_yaml_alias_bomb_is_refused_at_once(tmp_path, capsys):
    bomb = 'name: f\nbase: {}\na: &a ["x","x","x","x","x","x","x","x","x"]\n'
    for i in range(1, 10):
        refs = ",".join([f"*{chr(96 + i)}"] * 9)  # nine aliases of the previous list
        bomb += f"{chr(97 + i)}: &{chr(97 + i)} [{refs}]\n"
    (tmp_path / "bomb.yaml").write_text(bomb)
    assert len(bomb) < 600
    t0 = time.monotonic()
    code = main(["run", str(tmp_path / "bomb.yaml"), "--dry-run"])
    one_line_error(code, capsys.readouterr().err, "aliases", "bomb.yaml")
    # a correctness bound (billions of nodes otherwise), not a speed target
    assert time.monotonic() - t0 < 5


def test_a_suite_of_include_rules_only_runs_just_those(tmp_path):
    (tmp_path / "s.yaml").write_text(
        BASE.replace("matrix:\n  seed: [0]\n", "include:\n  - {seed: 3}\n  - {seed: 4}\n")
    )
    assert [c.config.seed for c in load_suite(tmp_path / "s.yaml").cells] == [3, 4]


def test_dot_names_never_become_folders_outside_the_store(tmp_path, capsys):
    data = tmp_path / "...hdf5"
    shutil.copy(resolve_dataset("lift-ph", 2), data)
    text = BASE.replace("dataset: null", f"dataset: '{data}'").replace(
        "task: {name: Pendulum-v1, horizon: 50}", "task: {horizon: 20}"
    )
    text = text.replace(
        "matrix:\n  seed: [0]", f"matrix:\n  seed: [0]\n  dataset: ['{data}', lift-ph]"
    )
    (tmp_path / "s.yaml").write_text(text)
    ids = [c.id for c in load_suite(tmp_path / "s.yaml").cells]
    assert all(not i.startswith(".") for i in ids) and len(set(ids)) == 2, ids
    # the name defaults to the stem '.'
    (tmp_path / "..yaml").write_text(BASE.replace("name: f\n", ""))
    code = main(["run", str(tmp_path / "..yaml"), "--dry-run"])
    one_line_error(code, capsys.readouterr().err, "must start with a letter or digit")


def test_ray_missing_leaves_the_store_untouched(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError, as without the extra
    (tmp_path / "s.yaml").write_text(BASE)
    code = main(
        ["run", str(tmp_path / "s.yaml"), "--runs-dir", str(tmp_path / "runs"), "--executor", "ray"]
    )
    one_line_error(code, capsys.readouterr().err, "needs Ray")
    assert not (tmp_path / "runs").exists()


def test_an_unwritable_runs_dir_is_one_line(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(BASE)
    # root ignores permission bits: a file in the path fails for everyone
    (tmp_path / "afile").write_text("not a folder")
    code = main(["run", str(tmp_path / "s.yaml"), "--runs-dir", str(tmp_path / "afile" / "runs")])
    one_line_error(code, capsys.readouterr().err, "cannot write the run store")
    assert (tmp_path / "afile").read_text() == "not a folder"


def test_bad_device_on_the_command_line_leaves_no_run_folder(tmp_path, tiny_config):
    code, out = harness(
        "train", str(tiny_config()), "--out", str(tmp_path / "run"), "--device", "gpu"
    )
    assert code == 2 and "--device" in out and "Traceback" not in out, out
    assert not (tmp_path / "run").exists()


def test_a_running_cell_refuses_a_second_writer(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(
        "algorithm: td3\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
        "learner: {hidden: [32, 32]}\nbudget: {env_steps: 5000}\nrecord: false\n"
    )
    run = tmp_path / "run"
    first = harness("train", str(cfg), "--out", str(run), wait=False)
    t0 = time.time()
    while not (run / store.METRICS).exists() or (run / store.METRICS).stat().st_size == 0:
        assert time.time() - t0 < 120 and first.poll() is None
        time.sleep(0.05)
    code, out = harness("train", "--out", str(run))
    assert code == 2 and "in use by another `harness train`" in out and "Traceback" not in out, out
    assert store.read_status(run)["status"] == "running"  # the refused process wrote nothing
    first.wait(timeout=300)
    assert first.returncode == 0 and store.read_status(run)["status"] == "done"


def test_cells_stop_with_a_killed_runner_and_a_rerun_resumes_them_exactly(tmp_path):
    """SIGKILL of `harness run` (or a closed terminal) leaves no cell writing unwatched: each
    gets SIGTERM from the kernel, checkpoints and stops; a rerun resumes each once, to the
    metrics of an uninterrupted run."""
    suite = suite_file(tmp_path, seeds="[0, 1]", env_steps=3000)
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    code, out = harness("run", str(suite), "--runs-dir", str(straight), "--workers", "2")
    assert code == 0, out
    proc = harness("run", str(suite), "--runs-dir", str(killed), "--workers", "2", wait=False)
    cells = [killed / "p" / "seed0", killed / "p" / "seed1"]
    wait_for_checkpoints(cells)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t0 = time.time()
    while any(store.cell_in_use(c) for c in cells):  # they stop by themselves, nobody kills them
        assert time.time() - t0 < 60, [store.cell_in_use(c) for c in cells]
        time.sleep(0.2)
    for c in cells:
        assert store.read_status(c)["status"] == "interrupted", store.read_status(c)
    code, out = harness("run", str(suite), "--runs-dir", str(killed), "--workers", "2")
    assert code == 0, out
    for c in cells:
        st = store.read_status(c)
        assert st["status"] == "done" and st["resumed"], st
        assert metrics(c) == metrics(straight / "p" / c.name)


def test_a_rerun_waits_for_a_cell_still_stopping_and_skips_one_held_by_hand(tmp_path):
    suite = suite_file(tmp_path, seeds="[0]", env_steps=20000)
    runs = tmp_path / "runs"
    cell = runs / "p" / "seed0"
    cell.mkdir(parents=True)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from harness import store\nimport time, pathlib\n"
            f"with store.folder_lock(pathlib.Path('{cell}'), store.CELL_LOCK, 'x'):\n"
            "    print('held', flush=True); time.sleep(120)",
        ],
        stdout=subprocess.PIPE,
    )
    assert holder.stdout.readline().strip() == b"held"
    try:
        code, out = harness("run", str(suite), "--runs-dir", str(runs), timeout=120)
        assert "skipping seed0" in out and "Traceback" not in out, out
        # untouched: never started, never marked running
        assert store.read_status(cell)["status"] == "pending"
    finally:
        holder.kill()
        holder.wait()
    assert os.path.exists(cell / store.CONFIG)


def test_the_wall_budget_counts_the_cells_start_up(tmp_path, tiny_config):
    """The runner's clock starts when it starts the process; the cell's must too."""
    cfg = tiny_config(extra="budget: {pretrain_steps: 200, env_steps: 200, wall_seconds: 600}\n")
    code, out = harness(
        "train",
        str(cfg),
        "--out",
        str(tmp_path / "run"),
        env={"HARNESS_CELL_STARTED": repr(time.time() - 700)},
    )
    st = store.read_status(tmp_path / "run")
    assert (st["status"], st["stop_reason"], st["grad_step"]) == (
        "budget_exceeded",
        "wall_seconds",
        0,
    ), (st, out)


@contextlib.contextmanager
def read_only(*paths: Path):
    """Folders nobody may write into, root included (the immutable attribute: root ignores
    permission bits). Skips where chattr does not work (not root, or a file system without it)."""
    done = []
    try:
        for p in paths:
            if subprocess.run(["chattr", "+i", str(p)], capture_output=True).returncode != 0:
                pytest.skip("chattr +i does not work here (needs root on ext4/xfs/btrfs)")
            done.append(p)
        yield
    finally:
        for p in done:
            subprocess.run(["chattr", "-i", str(p)], check=True)


def test_a_read_only_store_or_report_folder_is_one_line_and_nothing_changes(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(BASE)
    runs = tmp_path / "runs"
    assert main(["run", str(tmp_path / "s.yaml"), "--runs-dir", str(runs)]) == 0
    before = snapshot(runs)
    capsys.readouterr()
    with read_only(runs / "f", runs / "f" / "seed0"):
        code = main(["run", str(tmp_path / "s.yaml"), "--runs-dir", str(runs), "--retry-failed"])
        one_line_error(
            code,
            capsys.readouterr().err,
            "cannot write the run store",
            "give --runs-dir a folder you can write",
        )
        code = main(["report", str(runs / "f")])
        one_line_error(code, capsys.readouterr().err, "Operation not permitted", "permissions")
    out = tmp_path / "out"
    out.mkdir()
    with read_only(out):
        code = main(["report", str(runs / "f"), "--out", str(out)])
        one_line_error(code, capsys.readouterr().err, str(out), "permissions")
    assert snapshot(runs) == before


def test_a_read_only_dataset_cache_is_one_line(tmp_path, capsys, monkeypatch):
    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setenv("HARNESS_CACHE", str(cache))
    with read_only(cache):
        code = main(["demos", "make", "lift-ph", "--demos", "2"])
    one_line_error(code, capsys.readouterr().err, str(cache), "permissions")
    assert list(cache.iterdir()) == []


@pytest.mark.slow
def test_a_cell_folder_made_read_only_mid_run_fails_that_cell_and_the_queue_goes_on(tmp_path):
    suite = suite_file(tmp_path, seeds="[0, 1, 2]", env_steps=1500)
    runs = tmp_path / "runs"
    proc = harness("run", str(suite), "--runs-dir", str(runs), "--workers", "1", wait=False)
    cells = [runs / "p" / f"seed{i}" for i in range(3)]
    wait_for_checkpoints(cells[:1])
    with read_only(cells[0], cells[1]):  # seed0 while it trains, seed1 before it starts
        out = proc.communicate(timeout=600)[0].decode()
    assert proc.returncode == 1 and "Traceback" not in out, out
    assert (
        "seed0: unrecorded (Operation not permitted" in out
        and "seed1: unrecorded (Operation not permitted" in out
    ), out
    assert "Operation not permitted" in (cells[0] / store.LOG).read_text().splitlines()[-1]
    assert store.read_status(cells[2])["status"] == "done"


@pytest.mark.parametrize(
    ("budget", "needle"),
    [("", "this machine's memory"), ("memory_mb: 4000", "its memory_mb budget, 4,000 MB")],
)
def test_a_cell_out_of_memory_says_which_limit_it_met(
    tmp_path, capsys, monkeypatch, tiny_config, budget, needle
):
    from harness.train import training

    def out_of_memory(self):
        raise MemoryError

    monkeypatch.setattr(training.Trainer, "run", out_of_memory)
    config = tiny_config(extra=f"budget: {{pretrain_steps: 200, env_steps: 200, {budget}}}")
    code = main(["train", str(config), "--out", str(tmp_path / "cell")])
    err = capsys.readouterr().err
    assert code == 4 and needle in err and "Traceback" not in err, err
    st = store.read_status(tmp_path / "cell")
    assert st["status"] == "budget_exceeded" and st["stop_reason"] == "memory_mb"


def test_train_out_a_file_is_one_line_and_the_file_is_kept(tmp_path, capsys, tiny_config):
    """Found by a fault sweep: the error named status.json, not the --out given."""
    out = tmp_path / "afile"
    out.write_text("mine")
    code = main(["train", str(tiny_config()), "--out", str(out)])
    one_line_error(code, capsys.readouterr().err, f"--out {out}: a file, not a run folder")
    assert out.read_text() == "mine"


def test_a_dataset_under_an_unknown_users_home_is_one_line(tmp_path, capsys, tiny_config):
    """Found by a fault sweep: a RuntimeError, reported as a status.json write that failed."""
    config = tiny_config(dataset="'~no-such-user-o2o/x.hdf5'")
    code = main(["train", str(config), "--out", str(tmp_path / "cell")])
    one_line_error(
        code, capsys.readouterr().err, "~no-such-user-o2o/x.hdf5", "give the path in full"
    )
    assert not (tmp_path / "cell").exists()
    (tmp_path / "s.yaml").write_text(
        BASE.replace("dataset: null", "dataset: '~no-such-user-o2o/x'")
    )
    code = main(["run", str(tmp_path / "s.yaml"), "--runs-dir", str(tmp_path / "r"), "--dry-run"])
    one_line_error(code, capsys.readouterr().err, str(tmp_path / "s.yaml"), "give the path in full")


def test_a_task_name_the_dataset_contradicts_is_one_line(tmp_path, capsys, tiny_config):
    """Found by a fault sweep: task.name can with a lift dataset silently ran lift."""
    config = tiny_config(extra="task: {name: can, horizon: 40}")
    code = main(["train", str(config), "--out", str(tmp_path / "cell")])
    one_line_error(code, capsys.readouterr().err, str(config), "task.name is 'can'", "Lift")
    assert not (tmp_path / "cell").exists()


def test_the_default_task_name_follows_the_dataset():
    from harness.train.cell_config import TrainConfig, resolve

    cfg = resolve(TrainConfig(algorithm="td3", dataset="can-ph"))  # task.name left at lift
    assert cfg.task.name == "can"
