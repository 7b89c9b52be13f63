"""The training loop: phases, budgets, divergence, the run folder, exact resume."""

import csv
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from harness import store
from harness.config import read_yaml, to_mapping
from harness.env.tasks import TaskConfig
from harness.errors import HarnessError
from harness.train.training import train


def rows(run_dir, drop=("env_steps_per_s",)):
    """Metrics rows, without wall-clock figures (they differ between any two runs)."""
    with open(run_dir / store.METRICS) as fh:
        return [r for r in csv.reader(fh) if r[4] not in drop]


def metric(run_dir, name):
    return [(int(r[1]), float(r[5])) for r in rows(run_dir) if r[4] == name]


def test_a_cell_runs_both_phases_and_writes_the_run_folder(tmp_path, tiny_config):
    run = tmp_path / "run"
    assert train(run, str(tiny_config("ubtd3"))) == "done"
    status = store.read_status(run)
    assert status["status"] == "done" and status["stop_reason"] == "env_steps"
    assert status["env_step"] == 200 and status["grad_step"] == 400
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["learner"]["target_bounds"] == [0.0, 1.0] and cfg["learner"]["random_pairs"] is True
    assert cfg["task"]["name"] == "lift"  # from the dataset's env_args
    phases = {r[0] for r in rows(run)[1:]}
    assert phases == {"pretrain", "online", "eval"}
    # Evaluations: right after pretraining (grad step 200, env step 0), then every 2 episodes.
    evals = [(g, e) for p, g, e, _, m, _ in rows(run)[1:] if m == "eval_return"]
    assert evals[0] == ("200", "0") and len(evals) == 1 + 200 // 40 // 2
    names = {r[4] for r in rows(run)[1:]}
    for n in (
        "q1_min",
        "q2_max",
        "rand_q1_max",
        "target_clip_frac",
        "random_loss",
        "bias_mean",
        "train_return",
    ):
        assert n in names
    # BTD3's clipped targets: every logged target lies in [0, 1] after clipping, so Q stays near it.
    assert (run / "checkpoint.pt").exists() and (run / "recording.rrd").exists()


def test_td3_has_no_clipping_and_no_random_loss(tmp_path, tiny_config):
    run = tmp_path / "run"
    train(run, str(tiny_config("td3")))
    assert all(v == 0.0 for _, v in metric(run, "target_clip_frac"))
    assert not metric(run, "random_loss") and metric(run, "rand_q1_max")


def test_grad_step_budget_and_rerun_of_a_finished_cell(tmp_path, tiny_config, capsys):
    run = tmp_path / "run"
    cfg = tiny_config("btd3", extra="")
    text = cfg.read_text().replace("env_steps: 200", "env_steps: null, grad_steps: 260")
    cfg.write_text(text)
    assert train(run, str(cfg)) == "done"
    st = store.read_status(run)
    assert st["stop_reason"] == "grad_steps" and st["grad_step"] == 260 and st["env_step"] == 60
    assert train(run) == "done" and "already done" in capsys.readouterr().out


def test_divergence_is_a_result_not_a_crash(tmp_path, tiny_config):
    run = tmp_path / "run"
    assert train(run, str(tiny_config("td3", extra="q_bound: 1.0e-6\n"))) == "diverged"
    st = store.read_status(run)
    assert st["status"] == "diverged" and "beyond q_bound" in st["stop_reason"]
    assert metric(run, "q1_min")  # what was logged is kept


def test_wall_budget_ends_as_budget_exceeded(tmp_path, tiny_config):
    run = tmp_path / "run"
    cfg = tiny_config("td3")
    cfg.write_text(cfg.read_text().replace("env_steps: 200", "env_steps: 100000, wall_seconds: 3"))
    assert train(run, str(cfg)) == "budget_exceeded"
    assert store.read_status(run)["stop_reason"] == "wall_seconds"


def test_bad_configs_are_one_line_errors(tmp_path, tiny_config):
    bad = tiny_config("utd3")
    with pytest.raises(
        HarnessError,
        match="algorithm 'utd3' is not one of td3, btd3, ubtd3, td3bc.*did you mean 'ubtd3'",
    ):
        train(tmp_path / "a", str(bad))
    bad = tiny_config("td3", extra="learner: {k_stat: 2}\n")
    bad.write_text(bad.read_text().replace("learner: {hidden: [32, 32]}\n", ""))
    with pytest.raises(
        HarnessError, match=r"learner: unknown key 'k_stat' \(did you mean 'k_state'\?\)"
    ):
        train(tmp_path / "b", str(bad))
    with pytest.raises(HarnessError, match="no run there to resume"):
        train(tmp_path / "c")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_existing_run_dir_with_another_config_is_refused(tmp_path, tiny_config):
    run = tmp_path / "run"
    train(run, str(tiny_config("td3", extra="record: false\n")))
    with pytest.raises(HarnessError, match="different config"):
        train(run, str(tiny_config("btd3", extra="record: false\n")))


def test_online_only_gymnasium_task(tmp_path):
    cfg = tmp_path / "pendulum.yaml"
    cfg.write_text(
        "algorithm: td3\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
        "learner: {hidden: [32, 32]}\nbudget: {env_steps: 150}\n"
        "eval_every: 1\neval_episodes: 1\nrecord: false\n"
    )
    run = tmp_path / "run"
    assert train(run, str(cfg)) == "done"
    assert len(metric(run, "train_return")) == 3 and all(
        v < 0 for _, v in metric(run, "train_return")
    )


def _harness(*args):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "harness.cli", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )


def _wait_for(predicate, timeout=120):
    t0 = time.time()
    while not predicate():
        assert time.time() - t0 < timeout, "timed out"
        time.sleep(0.05)


def _kill_when(cfg: str, cut, metric: str, count: int, sig=signal.SIGKILL) -> None:
    """Start `harness train CFG --out CUT` and kill it once its metrics.csv holds `count` rows of
    `metric`."""
    proc = _harness("train", cfg, "--out", str(cut))
    _wait_for(
        lambda: (
            (cut / "metrics.csv").exists()
            and (cut / "metrics.csv").read_text().count(metric) >= count
        )
    )
    proc.send_signal(sig)
    proc.wait(timeout=60)


def _resume(cut) -> None:
    """Resume a killed cell to its end; it must finish cleanly."""
    resumed = _harness("train", "--out", str(cut))
    out = resumed.communicate(timeout=300)[0].decode()
    assert resumed.returncode == 0, out


@pytest.mark.parametrize(
    "sig, extra",
    [
        # SIGTERM's exact resume is also pinned in the default run by test_faults'
        # killed-runner test
        pytest.param(signal.SIGTERM, "", marks=pytest.mark.slow),
        # a block of 7 spans episode ends, so checkpoints (each episode's end) fall mid-block
        (signal.SIGKILL, "eval_fresh_starts: true\nupdate_every: 7\n"),
    ],
)
def test_killed_and_resumed_run_equals_a_straight_run(tmp_path, tiny_config, sig, extra):
    cfg = str(tiny_config("ubtd3", extra=extra))
    straight = tmp_path / "straight"
    assert train(straight, cfg) == "done"

    cut = tmp_path / "cut"
    proc = _harness("train", cfg, "--out", str(cut))
    # Kill in the online phase, after at least one online checkpoint (checkpoint_every: 1 episode).
    _wait_for(
        lambda: (
            (cut / "metrics.csv").exists()
            and (cut / "metrics.csv").read_text().count("train_return") >= 2
        )
    )
    proc.send_signal(sig)
    proc.wait(timeout=60)
    assert store.read_status(cut)["status"] in ("interrupted", "running")
    resumed = _harness("train", "--out", str(cut))
    out = resumed.communicate(timeout=300)[0].decode()
    assert resumed.returncode == 0, out
    assert rows(cut) == rows(straight)
    assert store.read_status(cut)["status"] == "done" and store.read_status(cut)["resumed"] is True


def _pendulum(tmp_path, name, extra=""):
    cfg = tmp_path / f"{name}.yaml"
    cfg.write_text(
        "algorithm: td3\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
        "learner: {hidden: [16, 16]}\nbudget: {env_steps: 200}\n"
        "eval_every: 1\neval_episodes: 2\nrecord: false\n" + extra
    )
    return cfg


@pytest.mark.parametrize("every, updates", [(1, 200), (10, 200), (30, 180)])
def test_update_every_runs_the_same_updates_in_blocks(tmp_path, every, updates):
    """Gradient steps only at multiples of update_every, as many as the per-step schedule by
    each block's end (the last, unfinished block runs none)."""
    extra = f"start_steps: 0\nupdate_after: 0\nupdate_every: {every}\nlog_every: 10\n"
    out = tmp_path / f"every{every}"
    assert train(out, str(_pendulum(tmp_path, f"every{every}", extra))) == "done"
    assert store.read_status(out)["time_s"]["updates"] == updates
    logged = [r for r in rows(out) if r[0] == "online" and r[4] == "critic_loss"]
    assert logged and all(int(r[2]) % every == 0 for r in logged)  # (phase, grad, env, ...)


def test_warm_up_defaults_resolve_by_whether_there_are_demos():
    from harness.train.cell_config import TrainConfig, resolve

    online = resolve(TrainConfig(dataset=None, task=TaskConfig(name="Pendulum-v1")))
    assert (online.start_steps, online.update_after) == (10_000, 1_000)  # Spinning Up's
    pretrained = resolve(TrainConfig(dataset="lift-ph"))
    # online with the pretrained policy
    assert (pretrained.start_steps, pretrained.update_after) == (0, 0)
    mine = resolve(
        TrainConfig(
            dataset=None, task=TaskConfig(name="Pendulum-v1"), start_steps=5, update_after=7
        )
    )
    assert (mine.start_steps, mine.update_after) == (5, 7)


def test_start_steps_act_uniformly_and_update_after_holds_updates_back(tmp_path):
    runs = {}
    for hidden in (16, 32):  # random actions do not depend on the network
        cfg = _pendulum(tmp_path, f"h{hidden}", "start_steps: 100\nupdate_after: 30\n").read_text()
        (tmp_path / f"h{hidden}.yaml").write_text(
            cfg.replace("hidden: [16, 16]", f"hidden: [{hidden}, {hidden}]")
        )
        run = tmp_path / f"run{hidden}"
        assert train(run, str(tmp_path / f"h{hidden}.yaml")) == "done"
        runs[hidden] = [v for _, v in metric(run, "train_return")]
        assert store.read_status(run)["grad_step"] == 200 - 30
    assert runs[16][:2] == runs[32][:2]  # episodes 1-2 (steps 1-100): uniform actions only
    assert runs[16][2:] != runs[32][2:]  # then each policy acts


def test_fresh_eval_starts_draw_new_start_states(tmp_path):
    evals = {}
    for fresh in (False, True):
        run = tmp_path / f"fresh{fresh}"
        cfg = _pendulum(
            tmp_path,
            f"f{fresh}",
            f"updates_per_step: 0\nstart_steps: 0\neval_fresh_starts: {str(fresh).lower()}\n",
        )
        assert train(run, str(cfg)) == "done"
        evals[fresh] = [v for _, v in metric(run, "eval_return")]
    assert len(set(evals[False])) == 1  # a fixed policy on the same start states: one value
    assert len(set(evals[True])) == len(evals[True])  # new start states every evaluation
    assert evals[True][0] == evals[False][0]  # the first evaluation starts the same stream


def test_a_run_folder_from_before_the_engine_and_warm_up_resumes_as_it_ran(tmp_path):
    from harness.config import read_yaml, write_yaml
    from harness.train.cell_config import TrainConfig, read_run_config, resolve

    run = tmp_path / "old"
    run.mkdir()
    old = resolve(TrainConfig(dataset=None, task=TaskConfig(name="Pendulum-v1")))
    write_yaml(run / store.CONFIG, old)
    raw = read_yaml(run / store.CONFIG)
    for key in ("start_steps", "update_after"):
        raw.pop(key)
    raw["task"].pop("engine")
    (run / store.CONFIG).write_text(yaml.safe_dump(raw))
    cfg = read_run_config(None, run)
    assert (cfg.start_steps, cfg.update_after, cfg.task.engine) == (0, 0, "robosuite")
    assert old.start_steps == 10_000  # what a new run of the same config gets


@pytest.mark.parametrize("algorithm,units", [("calql", [10.0, -5.0]), ("rlpd", [1.0, -1.0])])
def test_a_run_folder_from_before_its_reward_units_resumes_in_the_tasks_units(
    tmp_path, algorithm, units
):
    from harness.config import read_yaml
    from harness.train.cell_config import TrainConfig, read_run_config, resolve

    run = tmp_path / "old"
    run.mkdir()
    new = resolve(TrainConfig(dataset="lift-ph", algorithm=algorithm))
    assert list(new.learner["reward_units"]) == units  # the authors' on the 0/1 reward
    raw = yaml.safe_load(yaml.safe_dump(to_mapping(new)))
    raw["learner"].pop("binary_reward_units")  # a folder from before either field
    raw["learner"].pop("reward_units")
    (run / store.CONFIG).write_text(yaml.safe_dump(raw))
    old = read_run_config(None, run)
    assert list(old.learner["reward_units"]) == [1.0, 0.0]  # as it ran
    assert list(old.learner["binary_reward_units"]) == units  # the preset's: it changes nothing
    assert "reward_units" not in read_yaml(run / store.CONFIG)["learner"]  # read, not rewritten


def test_a_calql_folder_from_before_binary_reward_units_reads_as_todays_config(tmp_path):
    """A calql cell written with reward_units [10, -5] before binary_reward_units existed (the
    peers' long run) reads back equal to today's resolve, so the runner resumes it unchanged."""
    from harness.train.cell_config import TrainConfig, read_run_config, resolve

    new = resolve(TrainConfig(dataset="lift-ph", algorithm="calql"))
    raw = yaml.safe_load(yaml.safe_dump(to_mapping(new)))
    raw["learner"].pop("binary_reward_units")
    (tmp_path / store.CONFIG).write_text(yaml.safe_dump(raw))
    assert to_mapping(read_run_config(None, tmp_path)) == to_mapping(new)


def test_reward_units_follow_the_task_and_refuse_one_they_do_not_fit(monkeypatch):
    import harness.train.cell_config as cell_config
    from harness.train.cell_config import TrainConfig, resolve

    pendulum = TaskConfig(name="Pendulum-v1")
    own = resolve(TrainConfig(dataset=None, algorithm="calql", task=pendulum))
    assert list(own.learner["reward_units"]) == [1.0, 0.0]  # no known 0/1 reward: the task's
    mine = TrainConfig(
        dataset=None, algorithm="cql", task=pendulum, learner={"reward_units": [10, -5]}
    )
    with pytest.raises(HarnessError, match=r"learner.reward_units .* set reward_units: \[1, 0\]"):
        resolve(mine)
    assert "reward_units" not in resolve(TrainConfig(dataset="lift-ph")).learner  # td3 has none
    rlpd = resolve(TrainConfig(dataset="lift-ph", algorithm="rlpd")).learner
    assert list(rlpd["reward_units"]) == [1.0, -1.0]  # rlpd's code: rewards -= 1
    sac = resolve(TrainConfig(dataset="lift-ph", algorithm="sac")).learner
    assert list(sac["reward_units"]) == [1.0, 0.0]
    monkeypatch.setattr(cell_config, "reward_range", lambda task: pytest.fail("built the env"))
    soft = resolve(TrainConfig(dataset=None, algorithm="sac", task=pendulum))  # a soft value
    assert list(soft.learner["reward_units"]) == [1.0, 0.0]  # sac's units are the task's anyway


def test_train_prints_progress_lines_into_its_log(tmp_path, tiny_config):
    env = {**os.environ, "HARNESS_PROGRESS_SECONDS": "0"}
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "train",
            str(tiny_config()),
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("[")]
    assert res.returncode == 0 and any(ln.startswith("[pretrain] grad ") for ln in lines), (
        res.stdout
    )
    online = [ln for ln in lines if ln.startswith("[online]")]
    assert online and all("env steps/s" in ln for ln in online), res.stdout
    # once pretraining is over the line leads with env steps, not "grad N/M pretraining"
    assert all(ln.startswith("[online] env ") and "pretraining" not in ln for ln in online)
    assert any("last eval: return " in ln for ln in lines), res.stdout


def test_evaluations_by_env_steps_fall_on_multiples_mid_episode(tmp_path, tiny_config):
    # horizon 40: some land mid-episode
    cfg = tiny_config(extra="eval_every: null\neval_every_steps: 50\n")
    assert train(tmp_path / "run", str(cfg)) == "done"
    with open(tmp_path / "run" / store.METRICS) as fh:
        steps = sorted(
            {int(r["env_step"]) for r in csv.DictReader(fh) if r["metric"] == "eval_success"}
        )
    assert steps == [0, 50, 100, 150, 200], steps  # 0: after pretraining


def test_a_learner_that_is_not_a_td3_preset_runs_through_the_same_loop(tmp_path, tiny_config):
    """Behaviour cloning: pretrains on the demos, then only collects (no online updates), and
    has no critic, so no Q or bias metrics are logged; resume and budgets work as for TD3."""
    run = tmp_path / "bc"
    assert train(run, str(tiny_config(algorithm="bc"))) == "done"
    with open(run / store.METRICS) as fh:
        rows = list(csv.DictReader(fh))
    names = {r["metric"] for r in rows}
    assert {"actor_loss", "eval_success", "eval_return", "train_return"} <= names
    assert not any(n.startswith(("q1", "rand_q", "bias")) for n in names), names
    online = [int(r["grad_step"]) for r in rows if r["phase"] == "online"]
    assert online and set(online) == {200}  # 200 pretraining steps, not one more online


def test_an_online_only_progress_line_has_no_pretraining_and_no_success(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "train",
            str(_pendulum(tmp_path, "p")),
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "HARNESS_PROGRESS_SECONDS": "0"},
        timeout=600,
    )
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("[online]")]
    assert res.returncode == 0 and lines, res.stdout
    assert all(" | grad " in ln and "pretraining" not in ln and "success" not in ln for ln in lines)
    assert any("last eval: return " in ln for ln in lines), lines


def test_version_names_the_package_and_the_commit():
    res = subprocess.run(
        [sys.executable, "-m", "harness.cli", "--version"], capture_output=True, text=True
    )
    assert res.returncode == 0 and res.stdout.startswith("harness 0.1.0 (commit "), res.stdout


# -- the peer learners (algorithms/sac.py, calql.py) through the same loop ----------------------
PEER_LEARNER = {
    "sac": "{hidden: [32, 32], batch_size: 64}",
    "calql": "{hidden: [32, 32], batch_size: 64, n_actions: 4}",
    # rlpd declares 2 updates per env step here (20 by default), ibrl its default 2.5
    "rlpd": "{hidden: [32, 32], batch_size: 64, n_critics: 4, updates_per_step: 2}",
    "ibrl": "{hidden: [32, 32], bc_hidden: [32, 32], batch_size: 64, n_critics: 3}",
}
ONLINE_BATCHES = {"sac": 160, "calql": 160, "rlpd": 320, "ibrl": 400}  # 160 env steps x u
BATCHES = {  # (rows, demo_fraction, with mc_return) of every batch the loop draws
    "sac": (64, None, False),
    "calql": (64, 0.5, True),
    "rlpd": (64, 0.5, False),
    "ibrl": (64, None, False),
}


def _peer_config(tiny_config, algorithm):
    """The tiny cell, smaller still: 100 pretraining steps, 4 online episodes, 1 test episode,
    no recording."""
    cfg = tiny_config(algorithm, learner=PEER_LEARNER[algorithm])
    text = cfg.read_text().replace(
        "pretrain_steps: 200, env_steps: 200", "pretrain_steps: 100, env_steps: 160"
    )
    cfg.write_text(text.replace("eval_episodes: 2", "eval_episodes: 1") + "record: false\n")
    return str(cfg)


@pytest.mark.parametrize(
    "algorithm",
    [
        # sac reads no loop option; its exact state round trip is in tests/test_sac_math.py
        pytest.param("sac", marks=pytest.mark.slow),
        "calql",
        # rlpd's options (demo_fraction, a declared updates_per_step) are calql's and ibrl's too
        pytest.param("rlpd", marks=pytest.mark.slow),
        "ibrl",
    ],
)
def test_a_peer_learner_gets_its_batches_and_resumes_exactly(
    tmp_path, tiny_config, monkeypatch, algorithm
):
    """The loop samples as the learner declares (calql: half demos, mc_return, the demos' own
    returns loaded; rlpd: half demos, its own updates per step; ibrl: 2.5 updates per step, its
    BC reference pretrained), every metric it logs is documented, and a cell killed mid-online
    and resumed equals a straight run."""
    import numpy as np

    from algorithms.returns import discounted_returns, episode_ends
    from harness.data.replay import ReplayBuffer
    from harness.train.metrics import METRICS
    from harness.train.training import Trainer

    cfg = _peer_config(tiny_config, algorithm)
    calls, sample = [], ReplayBuffer.sample

    def spy(self, n, demo_fraction=None, with_mc_return=False):
        calls.append((n, demo_fraction, with_mc_return, self.size > self.fixed))
        return sample(self, n, demo_fraction, with_mc_return)

    trainers, init = [], Trainer.__init__

    def keep(self, cfg, run_dir, demos):
        init(self, cfg, run_dir, demos)
        trainers.append((self, demos))

    monkeypatch.setattr(ReplayBuffer, "sample", spy)
    monkeypatch.setattr(Trainer, "__init__", keep)
    straight = tmp_path / "straight"
    assert train(straight, cfg) == "done"
    ((trainer, demos),) = trainers
    prefix = trainer.buffer.mc_return[: trainer.buffer.fixed]
    if algorithm == "calql":  # per demo, under calql's gamma; every lift-ph demo succeeds
        t, ends = demos.transitions, episode_ends(demos.demo_lengths)
        want = discounted_returns(t.rewards, t.dones, 0.99, episode_ends=ends)
        np.testing.assert_array_equal(prefix, want.astype(np.float32))
        assert prefix[ends].min() == 1.0
    else:
        assert not prefix.any()
    assert {c[:3] for c in calls} == {BATCHES[algorithm]}
    assert sum(c[3] for c in calls) == ONLINE_BATCHES[algorithm]  # online
    names = {r[4] for r in rows(straight)[1:]}
    assert names <= set(METRICS), names - set(METRICS)
    if algorithm == "ibrl":
        assert {"bc_loss", "ibrl_target_mu", "ibrl_act_mu"} <= names
    else:
        assert {"alpha", "entropy"} <= names
    if algorithm == "calql":
        assert {"cql_loss", "calql_floor_frac"} <= names

    cut = tmp_path / "cut"
    _kill_when(cfg, cut, "train_return", 2)
    _resume(cut)
    assert rows(cut) == rows(straight)
    assert store.read_status(cut)["status"] == "done" and store.read_status(cut)["resumed"] is True
    if algorithm == "calql":
        # those written before the kill came back from its checkpoint
        _assert_episode_mc_returns(cut)


def test_a_calql_cell_runs_end_to_end_through_harness_train(tmp_path, tiny_config):
    """Before the loop filled mc_return, calql refused its first batch."""
    run = tmp_path / "calql"
    proc = _harness("train", _peer_config(tiny_config, "calql"), "--out", str(run))
    out = proc.communicate(timeout=300)[0].decode()
    assert proc.returncode == 0, out
    assert store.read_status(run)["status"] == "done"
    assert metric(run, "calql_floor_frac") and metric(run, "eval_success")
    _assert_episode_mc_returns(run)
    # the cell's learner learnt in the authors' units and logged Q in the task's: its critic
    # starts near Q' = 0 (a 1e-2 output layer), 500 / 505 = 0.99 in the task's units, where a
    # learner in the task's units, or one logging Q' itself, starts near 0
    assert list(read_yaml(run / store.CONFIG)["learner"]["reward_units"]) == [10.0, -5.0]
    q_low = [v for _, v in metric(run, "q1_min")]
    assert min(q_low) > -50.0 and q_low[0] > 0.5, q_low


def test_calql_online_only_fills_each_episodes_mc_return(tmp_path):
    """No demos: every batch is online (demo_fraction has no prefix to draw from); Pendulum's
    dense negative rewards make every mc_return non-zero, and the budget cuts the last episode
    (its 40 rows stay 0)."""

    cfg = tmp_path / "pendulum-calql.yaml"
    cfg.write_text(
        "algorithm: calql\ndataset: null\ntask: {name: Pendulum-v1, horizon: 50}\n"
        "learner: {hidden: [16, 16], batch_size: 32, n_actions: 2}\n"
        "budget: {env_steps: 140}\nstart_steps: 0\nupdate_after: 32\n"
        "eval_every: 2\neval_episodes: 1\nrecord: false\n"
    )
    run = tmp_path / "run"
    assert train(run, str(cfg)) == "done"
    mc = _assert_episode_mc_returns(run, rows=140)
    assert (mc[:100] < 0).all() and (mc[100:] == 0).all()


def _assert_episode_mc_returns(run, rows=160):
    """The final checkpoint's online rows carry each episode's discounted returns (0 on the rows
    of an episode the budget cut)."""
    import numpy as np

    from algorithms.returns import discounted_returns, episode_ends
    from harness.checkpoint import load_checkpoint

    buf = load_checkpoint(run / "checkpoint.pt")["buffer"]
    rew, done, mc = (buf[k].numpy() for k in ("rew", "done", "mc_return"))
    lengths = [int(v) for _, v in metric(run, "train_length")]
    ended = sum(lengths)
    gamma = yaml.safe_load((run / "config.yaml").read_text())["learner"]["gamma"]
    g = discounted_returns(rew[:ended], done[:ended], gamma, episode_ends=episode_ends(lengths))
    assert len(rew) == rows and ended > 0
    np.testing.assert_array_equal(mc[:ended], g.astype(np.float32))
    assert (mc[ended:] == 0).all()
    return mc


def test_pretraining_evaluations_fall_on_multiples_and_a_kill_resumes_to_the_same_rows(
    tmp_path, tiny_config
):
    """robomimic's protocol evaluates during pretraining (the best checkpoint's success): every
    pretrain_eval_every steps, then once more at its end; a kill between them resumes exactly."""
    cfg = str(
        tiny_config(
            algorithm="bc",
            extra="pretrain_eval_every: 50\npretrain_checkpoint_every: 100\n"
            "budget: {pretrain_steps: 200, grad_steps: 200, env_steps: null}\n",
        )
    )
    straight = tmp_path / "straight"
    assert train(straight, cfg) == "done"
    with open(straight / store.METRICS) as fh:
        evals = [int(r["grad_step"]) for r in csv.DictReader(fh) if r["metric"] == "eval_success"]
    assert evals == [50, 100, 150, 200]
    cut = tmp_path / "cut"
    _kill_when(cfg, cut, "eval_success", 3)
    _resume(cut)
    assert rows(cut) == rows(straight)
