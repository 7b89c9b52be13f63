"""Speed benchmarks (`make bench`; never part of `make test`). Each measures its variants side by
side in the same process, alternating rounds so a noisy machine hits both alike, and prints
medians and ratios. Figures also land in .benchmarks/figures.txt."""

from __future__ import annotations

import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
import pytest
import torch

pytestmark = pytest.mark.benchmark
FIGURES = Path(__file__).resolve().parents[2] / ".benchmarks" / "figures.txt"


def paired(fns: dict, rounds: int) -> dict[str, float]:
    """Median seconds per call of each function, alternating calls round by round."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def report(title: str, lines: list[str]) -> None:
    text = f"== {title}\n" + "\n".join(f"   {ln}" for ln in lines) + "\n"
    print("\n" + text)
    FIGURES.parent.mkdir(exist_ok=True)
    with open(FIGURES, "a") as fh:
        fh.write(text)


def random_buffer(obs_dim: int, act_dim: int, n: int = 10_000):
    """A replay buffer holding n random transitions as demonstrations (10% rewarded, 10% done):
    what a learner's update reads, without a dataset."""
    from harness.data.replay import ReplayBuffer

    rng = np.random.default_rng(0)
    buf = ReplayBuffer(obs_dim, act_dim, 2 * n)
    f32 = lambda x: x.astype(np.float32)  # noqa: E731
    obs, act = f32(rng.normal(size=(n, obs_dim))), f32(rng.uniform(-1, 1, (n, act_dim)))
    rew, next_obs = f32(rng.random(n) < 0.1), f32(rng.normal(size=(n, obs_dim)))
    buf.load_demonstrations(obs, act, rew, next_obs, f32(rng.random(n) < 0.1))
    return buf


def _warm(task, steps=30):
    task.reset(seed=0)
    for _ in range(steps):  # numba JIT and caches, kept out of measured time
        task.step(np.zeros(task.act_dim))


@pytest.mark.parametrize("name", ["lift", "can"])
def test_task_layer_vs_raw_robosuite_step(benchmark, name):
    from harness.env.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name=name, horizon=10**6, hold_steps=10**6))
    _warm(task)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(100, 7))

    def ours():
        for a in actions:
            task.step(a)

    def raw():
        for a in actions:
            task.env.step(a)

    med = paired({"task layer": ours, "raw robosuite": raw}, rounds=20)
    benchmark.pedantic(ours, rounds=3)
    r = med["task layer"] / med["raw robosuite"]
    report(
        f"{name}: env step through the task layer vs raw env.step "
        "(same env, 100 steps x 20 rounds)",
        [
            f"task layer     {med['task layer'] * 10:.3f} ms/step  "
            f"({100 / med['task layer']:.0f} steps/s)",
            f"raw robosuite  {med['raw robosuite'] * 10:.3f} ms/step  "
            f"({100 / med['raw robosuite']:.0f} steps/s)",
            f"overhead       {100 * (r - 1):+.1f}%  (target <= +5%)",
        ],
    )


@pytest.mark.parametrize("name", ["lift", "can"])
def test_thesis_obs_preset_vs_robomimic_step(benchmark, name):
    """What the thesis' observation set costs per step beside robomimic's (its two computed keys
    and the observables it keeps on)."""
    from harness.env.tasks import TaskConfig, make_task

    tasks = {
        p: make_task(TaskConfig(name=name, obs_keys=p, horizon=10**6, hold_steps=10**6))
        for p in ("robomimic", "thesis")
    }
    for t in tasks.values():
        _warm(t)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(100, 7))

    def stepper(t):
        return lambda: [t.step(a) for a in actions]

    med = paired({p: stepper(t) for p, t in tasks.items()}, rounds=20)
    benchmark.pedantic(stepper(tasks["thesis"]), rounds=3)
    report(
        f"{name}: env step with the thesis obs preset vs robomimic's (100 steps x 20 rounds)",
        [
            *(
                f"{p:10s} {m * 10:.3f} ms/step  (obs dim {tasks[p].obs_dim})"
                for p, m in med.items()
            ),
            f"ratio      {med['thesis'] / med['robomimic']:.3f}",
        ],
    )


def test_episode_vs_robosuite_default_config(benchmark):
    """robosuite's own defaults differ from the robomimic datasets' physics (lite_physics True
    there, False in the datasets and so in our tasks), so two baselines: robosuite's defaults as
    they are, and robosuite with the datasets' env kwargs but its default hard reset and
    observables (what a harness without our task layer would run)."""
    import copy

    from harness.env.tasks import OSC_POSE_WORLD, TaskConfig, import_robosuite, make_task

    robosuite = import_robosuite()
    common = dict(
        robots="Panda",
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        horizon=200,
    )
    variants = {
        "task layer (dataset physics, soft reset, unused observables off)": make_task(
            TaskConfig(name="lift", horizon=200, hold_steps=10**6)
        ),
        "task layer, lite_physics (robosuite's default physics)": make_task(
            TaskConfig(
                name="lift", horizon=200, hold_steps=10**6, env_kwargs={"lite_physics": True}
            )
        ),
    }
    envs = {
        "robosuite, dataset env kwargs, default hard reset + observables": robosuite.make(
            "Lift", **common, lite_physics=False, controller_configs=copy.deepcopy(OSC_POSE_WORLD)
        ),
        "robosuite default config (lite_physics, hard reset, all observables)": robosuite.make(
            "Lift", **common
        ),
    }
    zeros = np.zeros(7)
    fns = {}
    for name, task in variants.items():
        _warm(task)
        fns[name] = lambda task=task: (task.reset(), [task.step(zeros) for _ in range(200)])
    for name, env in envs.items():
        env.reset()
        fns[name] = lambda env=env: (env.reset(), [env.step(zeros) for _ in range(200)])
    med = paired(fns, rounds=6)
    benchmark.pedantic(next(iter(fns.values())), rounds=1)
    names = list(fns)
    report(
        "lift: whole episode (reset + 200 steps)",
        [f"{n:<72} {med[n] * 1000:5.0f} ms/episode" for n in names]
        + [
            f"same physics: task layer {med[names[2]] / med[names[0]]:.2f}x faster "
            "than robosuite with hard reset + all observables",
            f"lite physics: task layer {med[names[3]] / med[names[1]]:.2f}x faster "
            "than robosuite's default config",
        ],
    )


def test_demonstration_generation_rate(benchmark):
    from harness.data.demos import generate
    from harness.env.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name="lift", horizon=10**6, hold_steps=10**6))
    _warm(task)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(300, 7))
    t0 = time.perf_counter()
    for a in actions:
        task.env.step(a)
    raw = 300 / (time.perf_counter() - t0)
    generate("lift-ph", 2, seed=1)  # warm
    rates = {}
    for name, n in (("lift-ph", 20), ("lift-mh", 12), ("lift-mg", 6)):
        _, _, attrs = generate(name, n, seed=0)
        rates[name] = attrs["steps_per_second"]
    benchmark.pedantic(lambda: None, rounds=1)
    report(
        "demonstration generation vs raw robosuite steps/s (lift)",
        [f"raw env.step    {raw:.0f} steps/s"]
        + [f"{k:<15} {v:.0f} steps/s ({v / raw:.0%} of raw)" for k, v in rates.items()],
    )


def _sb3_td3(batch_size: int, obs_dim=19, act_dim=7):
    import gymnasium as gym
    from stable_baselines3 import TD3 as SB3TD3

    class Box(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (act_dim,), np.float32)

        def reset(self, seed=None, options=None):
            return np.zeros(obs_dim, np.float32), {}

        def step(self, a):
            return np.zeros(obs_dim, np.float32), 0.0, False, False, {}

    model = SB3TD3(
        "MlpPolicy",
        Box(),
        batch_size=batch_size,
        learning_starts=0,
        policy_kwargs={"net_arch": [256, 256]},
        learning_rate=1e-3,
        tau=0.005,
        gamma=0.99,
        policy_delay=2,
        buffer_size=20_000,
        device="cpu",
        seed=0,
    )
    rng = np.random.default_rng(0)
    for _ in range(10_000):
        model.replay_buffer.add(
            rng.normal(size=(1, obs_dim)),
            rng.normal(size=(1, obs_dim)),
            rng.uniform(-1, 1, (1, act_dim)),
            np.array([rng.random() < 0.1], np.float32),
            np.array([rng.random() < 0.1]),
            [{}],
        )
    model._setup_learn(1, None)
    return model


def _ours(preset_name: str, batch_size: int, obs_dim=19, act_dim=7):
    from algorithms.td3 import TD3, preset
    from harness.data.replay import ReplayBuffer

    rng = np.random.default_rng(0)
    buf = ReplayBuffer(obs_dim, act_dim, 20_000)
    buf.load_demonstrations(
        rng.normal(size=(10_000, obs_dim)).astype(np.float32),
        rng.uniform(-1, 1, (10_000, act_dim)).astype(np.float32),
        (rng.random(10_000) < 0.1).astype(np.float32),
        rng.normal(size=(10_000, obs_dim)).astype(np.float32),
        (rng.random(10_000) < 0.1).astype(np.float32),
    )
    agent = TD3(preset(preset_name, batch_size=batch_size), obs_dim, act_dim, box=buf.box(), seed=0)
    return agent, buf


@pytest.mark.parametrize("threads", [1, 2])
def test_learner_updates_vs_stable_baselines3(benchmark, threads):
    pytest.importorskip("stable_baselines3", reason="make bench installs the bench extra")
    torch.set_num_threads(threads)
    n = 200
    lines = []
    for batch in (100, 256):
        sb3 = _sb3_td3(batch)
        td3, buf = _ours("td3", batch)
        btd3, _ = _ours("btd3", batch)
        ubtd3, _ = _ours("ubtd3", batch)

        def run(agent, buf=buf, batch=batch):
            return lambda: [agent.update(buf.sample(batch)) for _ in range(n)]

        def sb3_train(sb3=sb3, batch=batch):
            sb3.train(gradient_steps=n, batch_size=batch)

        med = paired(
            {"sb3": sb3_train, "td3": run(td3), "btd3": run(btd3), "ubtd3": run(ubtd3)}, rounds=7
        )
        ups = {k: n / v for k, v in med.items()}
        lines += [
            f"batch {batch}: SB3 TD3.train {ups['sb3']:.0f} updates/s | "
            f"ours td3 {ups['td3']:.0f} ({ups['td3'] / ups['sb3']:.2f}x SB3), "
            f"btd3 {ups['btd3']:.0f}, ubtd3 {ups['ubtd3']:.0f} "
            f"(UBTD3 costs {100 * (ups['btd3'] / ups['ubtd3'] - 1):+.0f}% per update vs BTD3)",
        ]
    benchmark.pedantic(run(td3), rounds=1)
    torch.set_num_threads(1)
    report(
        f"gradient updates/s, fp32 CPU, {threads} thread(s), MLP 256x256, obs 19, act 7 "
        "(targets: 1.5x SB3 at batch 100, 1.2x at 256)",
        lines,
    )


def test_acting_numpy_forward_vs_torch(benchmark):
    """Microseconds per action of a thesis actor (obs 42, 256x256, act 7) on one observation:
    TD3.act with its numpy forward (algorithms/host_forward.py) against the same call on torch."""
    from algorithms.td3 import TD3, preset

    torch.set_num_threads(1)
    host, ref = TD3(preset("btd3"), 42, 7, seed=0), TD3(preset("btd3"), 42, 7, seed=0)
    ref._host_actor = None  # the torch path
    observations = np.random.default_rng(0).normal(size=(500, 42))

    def acting(agent):
        return lambda: [agent.act(o, explore=True) for o in observations]

    med = paired({"numpy": acting(host), "torch": acting(ref)}, rounds=15)
    us = {k: 1e6 * v / len(observations) for k, v in med.items()}
    benchmark.pedantic(acting(host), rounds=1)
    report(
        "TD3.act on one observation, 1 thread (thesis actor: obs 42, 256x256, act 7)",
        [
            f"numpy forward {us['numpy']:.0f} us, torch {us['torch']:.0f} us "
            f"({us['torch'] / us['numpy']:.1f}x)"
        ],
    )


def test_end_to_end_training_cell_vs_sb3_gymwrapper(benchmark, tmp_path):
    """Milliseconds per env step of online training on Lift (env + 1 update per step, batch 100)."""
    pytest.importorskip("stable_baselines3", reason="make bench installs the bench extra")
    from robosuite.wrappers import GymWrapper
    from stable_baselines3 import TD3 as SB3TD3

    from harness.env.tasks import import_robosuite
    from harness.train.training import train

    torch.set_num_threads(1)
    steps = 1200
    cfg = tmp_path / "e2e.yaml"
    cfg.write_text(
        "algorithm: td3\ndataset: lift-ph\ndataset_demos: 2\n"
        f"budget: {{pretrain_steps: 0, env_steps: {steps}}}\neval_every: 100000\n"
    )
    os.environ.setdefault("HARNESS_CACHE", str(tmp_path / "cache"))
    train(tmp_path / "warm", str(cfg))  # dataset, numba, imports
    train(tmp_path / "ours", str(cfg))
    st = json.loads((tmp_path / "ours" / "status.json").read_text())
    import csv

    with open(tmp_path / "ours" / "metrics.csv") as fh:
        sps = [float(r["value"]) for r in csv.DictReader(fh) if r["metric"] == "env_steps_per_s"]
    ours_ms = 1000.0 / statistics.median(sps)

    cfg.write_text(cfg.read_text() + "task: {env_kwargs: {lite_physics: true}}\n")
    train(tmp_path / "ours_lite", str(cfg))
    with open(tmp_path / "ours_lite" / "metrics.csv") as fh:
        sps = [float(r["value"]) for r in csv.DictReader(fh) if r["metric"] == "env_steps_per_s"]
    ours_lite_ms = 1000.0 / statistics.median(sps)

    robosuite = import_robosuite()
    env = GymWrapper(
        robosuite.make(
            "Lift",
            robots="Panda",
            has_renderer=False,
            has_offscreen_renderer=False,
            use_camera_obs=False,
            reward_shaping=False,
            horizon=200,
        )
    )
    model = SB3TD3(
        "MlpPolicy",
        env,
        batch_size=100,
        learning_starts=0,
        train_freq=1,
        gradient_steps=1,
        policy_kwargs={"net_arch": [256, 256]},
        learning_rate=1e-3,
        device="cpu",
        seed=0,
    )
    model.learn(200)  # warm
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    sb3_ms = (time.perf_counter() - t0) * 1000 / steps
    benchmark.pedantic(lambda: None, rounds=1)
    env_share = st["time_env_s"] / (st["time_env_s"] + st["time_learner_s"])
    report(
        f"end to end: online training on Lift, 1 update/step, batch 100, 1 thread, {steps} steps",
        [
            "ours, dataset physics (lite_physics False, as robomimic)  "
            f"{ours_ms:.2f} ms/env step (median over episodes)",
            "ours, lite_physics True (robosuite's default physics)     "
            f"{ours_lite_ms:.2f} ms/env step",
            f"SB3 TD3 + robosuite GymWrapper, default settings          {sb3_ms:.2f} ms/env step",
            f"speed-up, same physics: {sb3_ms / ours_lite_ms:.2f}x; "
            f"with the datasets' heavier physics: {sb3_ms / ours_ms:.2f}x (target >= 1.35x)",
            f"our cell's wall time: env {env_share:.0%}, learner {1 - env_share:.0%}",
        ],
    )


def test_runner_throughput_two_workers_vs_one(benchmark, tmp_path):
    import shutil
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "HARNESS_CACHE": str(tmp_path / "cache")}
    cmd = [sys.executable, "-m", "harness.cli", "run", str(root / "suites" / "smoke.yaml")]
    subprocess.run(  # a first run, so the datasets are cached
        [*cmd, "--runs-dir", str(tmp_path / "warm"), "--workers", "2"],
        env=env,
        check=True,
        capture_output=True,
    )
    results = {}
    for workers in (1, 2):
        runs = tmp_path / f"w{workers}"
        t0 = time.perf_counter()
        subprocess.run(
            [*cmd, "--runs-dir", str(runs), "--workers", str(workers)],
            env=env,
            check=True,
            capture_output=True,
        )
        wall = time.perf_counter() - t0
        statuses = [
            json.loads(p.read_text()) for p in sorted((runs / "smoke").glob("*/status.json"))
        ]
        overhead = statistics.median(s["run_seconds"] - s["wall_seconds"] for s in statuses)
        steps = sum(s["env_step"] for s in statuses)
        results[workers] = (wall, len(statuses) * 3600 / wall, steps / wall, overhead)
        shutil.rmtree(runs)
    benchmark.pedantic(lambda: None, rounds=1)
    report(
        "runner: smoke suite (12 cells), datasets cached, 2 cores",
        [
            f"{w} worker(s): {r[0]:.0f} s wall, {r[1]:.0f} cells/hour, "
            f"{r[2]:.0f} env steps/s summed; per-cell start-up overhead {r[3]:.1f} s (median)"
            for w, r in results.items()
        ]
        + [
            f"throughput ratio 2 vs 1 workers: {results[2][1] / results[1][1]:.2f}x "
            "(target >= 1.8x)"
        ],
    )


@pytest.mark.parametrize("name", ["lift", "can"])
def test_fast_step_vs_robosuite_step(benchmark, name):
    """env steps/s of the fast step vs robosuite's own env.step on the same env config, the
    cost of each part per substep, and the physics-only floor (MuJoCo stepping the same model
    25 substeps with zero Python in between)."""
    import mujoco

    import harness.env.fast_step as F
    from harness.env.tasks import TaskConfig, make_task

    fast = make_task(TaskConfig(name=name, horizon=10**6, hold_steps=10**6, engine="fast"))
    slow = make_task(TaskConfig(name=name, horizon=10**6, hold_steps=10**6, engine="robosuite"))
    _warm(fast)
    _warm(slow)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(100, 7))
    fs = F.FastStep(fast.env, observe=True)  # sampling robosuite's sensors, as env.step does
    m, d = fs.m, fs.d
    n = fs.n_substeps

    def run(step):
        def go():
            for a in actions:
                step(a)

        return go

    def physics_floor():
        for _ in actions:
            mujoco.mj_step(m, d, n)

    def physics_split():
        for _ in actions:
            for _ in range(n):
                mujoco.mj_step1(m, d)
                mujoco.mj_step2(m, d)

    arm = fs.arm

    def controller():
        for _ in actions:
            for _ in range(n):
                mujoco.mj_jacSite(m, d, fs.jacp, fs.jacr, fs.eef_site)
                mujoco.mj_fullM(m, fs.mass_full, d.qM)
                fs.ctrl[fs.arm_act] = F.osc_torques(
                    fs.site_xpos,
                    fs.site_xmat,
                    fs.jacp,
                    fs.jacr,
                    fs.qpos,
                    fs.qvel,
                    fs.mass_full,
                    fs.qfrc_bias,
                    fs.qpos_idx,
                    fs.qvel_idx,
                    arm.goal_pos,
                    arm.goal_ori,
                    arm.kp,
                    arm.kd,
                    np.asarray(arm.initial_joint, dtype=np.float64),
                    fs.arm_low,
                    fs.arm_high,
                )

    def observation():
        for _ in actions:
            fs.clock.sample()
            fast.env._get_observations()
            fast.observe_state()

    med = paired(
        {
            "robosuite env.step": run(lambda a: slow.env.step(a)),
            "fast step": run(fs),
            "task.step, robosuite engine": run(slow.step),
            "task.step, fast engine": run(fast.step),
            "physics floor": physics_floor,
            "physics (step1+step2)": physics_split,
            "controller": controller,
            "observation": observation,
        },
        rounds=15,
    )
    benchmark.pedantic(run(fs), rounds=3)
    ms = {k: v * 10 for k, v in med.items()}  # 100 env steps per call
    us_sub = {k: v * 1000 / n for k, v in ms.items()}
    task_robosuite, task_fast = ms["task.step, robosuite engine"], ms["task.step, fast engine"]
    report(
        f"{name}: fast step vs robosuite's env.step (100 steps x 15 rounds, medians)",
        [
            f"robosuite env.step        {ms['robosuite env.step']:.3f} ms/step "
            f"({1000 / ms['robosuite env.step']:.0f} steps/s)",
            f"fast step                 {ms['fast step']:.3f} ms/step "
            f"({1000 / ms['fast step']:.0f} steps/s)  "
            f"speed-up {ms['robosuite env.step'] / ms['fast step']:.2f}x (target >= 3x)",
            f"task.step robosuite/fast  {task_robosuite:.3f} / {task_fast:.3f} ms/step  "
            f"speed-up {task_robosuite / task_fast:.2f}x (with the state-consistent observation)",
            f"physics floor             {ms['physics floor']:.3f} ms/step "
            f"(mj_step x {n}, no Python); "
            f"fast step = {ms['fast step'] / ms['physics floor']:.2f}x the floor",
            f"per substep: physics {us_sub['physics (step1+step2)']:.1f} us, "
            f"controller {us_sub['controller']:.1f} us; "
            f"per env step: observation {ms['observation'] * 1000:.0f} us",
        ],
    )
    fast.close()
    slow.close()


def test_end_to_end_cell_fast_vs_robosuite_engine(benchmark, tmp_path):
    """ms per env step of a whole online cell on Lift, evaluations included (td3, 1 update per
    step, batch 256, eval every 5 episodes x 5 test episodes), robosuite engine vs fast engine."""
    from harness.train.training import train

    torch.set_num_threads(1)
    os.environ.setdefault("HARNESS_CACHE", str(tmp_path / "cache"))
    steps = 2000
    base = (
        "algorithm: td3\ndataset: lift-ph\ndataset_demos: 2\n"
        f"budget: {{pretrain_steps: 0, env_steps: {steps}}}\n"
        "eval_every: 5\neval_episodes: 5\nrecord: false\n"
    )
    cfg = tmp_path / "warm.yaml"
    cfg.write_text(base)
    train(tmp_path / "warm", str(cfg))  # dataset, numba, imports
    wall = {}
    for engine in ("robosuite", "fast"):
        cfg = tmp_path / f"{engine}.yaml"
        cfg.write_text(base + f"task: {{engine: {engine}}}\n")
        t0 = time.perf_counter()
        train(tmp_path / engine, str(cfg))
        wall[engine] = (time.perf_counter() - t0) * 1000 / steps
    benchmark.pedantic(lambda: None, rounds=1)
    report(
        f"end to end: online TD3 cell on Lift, {steps} env steps + evaluations "
        "(5 x 5 episodes), 1 thread",
        [
            f"robosuite engine  {wall['robosuite']:.2f} ms per training env step "
            "(evaluations included)",
            f"fast engine       {wall['fast']:.2f} ms per training env step",
            f"speed-up          {wall['robosuite'] / wall['fast']:.2f}x (target >= 2x)",
        ],
    )


@pytest.mark.parametrize("dataset", ["lift-mg", "can-mg"])
def test_thesis_cell_cost_per_env_step(benchmark, tmp_path, dataset):
    """What a cell of suites/thesis.yaml costs per training env step here, fast engine, one
    core: thesis settings (horizon 200, hold 20, 5 test episodes after every 5th episode, MLP
    256x256, batch 100, 1 update per step), 2000 online env steps with the demos in the buffer
    (pretraining, 20k updates, is costed apart: about its share of learner time)."""
    from harness.data.demos import make_dataset
    from harness.train.training import train

    torch.set_num_threads(1)
    os.environ.setdefault("HARNESS_CACHE", str(tmp_path / "cache"))
    make_dataset(dataset, 10, 0)
    steps = 2000
    lines = []
    for algorithm in ("td3", "btd3", "ubtd3"):
        cfg = tmp_path / f"{algorithm}.yaml"
        cfg.write_text(
            f"algorithm: {algorithm}\ndataset: {dataset}\ndataset_demos: 10\n"
            "task: {horizon: 200, hold_steps: 20}\n"
            f"budget: {{pretrain_steps: 0, env_steps: {steps}}}\n"
            "eval_every: 5\neval_episodes: 5\nrecord: false\n"
        )
        t0 = time.perf_counter()
        train(tmp_path / algorithm, str(cfg))
        total = time.perf_counter() - t0
        st = json.loads((tmp_path / algorithm / "status.json").read_text())
        per_step = total * 1000 / steps
        lines.append(
            f"{algorithm:<6} {per_step:.2f} ms per training env step "
            f"(evaluations included; env {st['time_env_s']:.0f} s, "
            f"learner {st['time_learner_s']:.0f} s of {total:.0f} s) "
            f"-> 500k env steps = {per_step * 500:.0f} s = {per_step * 500 / 3600:.1f} h"
        )
    benchmark.pedantic(lambda: None, rounds=1)
    report(f"thesis cell cost on {dataset}, fast engine, 1 core", lines)


def test_adam_step_vs_torch_optim(benchmark):
    """ms per BTD3 update (batch 100, 256x256, obs 42, act 7, one thread) with adam_step and
    clear_grads (algorithms/adam_step.py) against torch.optim.Adam's step and zero_grad: the
    same kernel and the same numbers, less the optimiser's Python."""
    import algorithms.td3 as td3_module

    torch.set_num_threads(1)
    buf = random_buffer(42, 7, 4000)
    batches = [buf.sample(100) for _ in range(40)]
    lean = td3_module.TD3(td3_module.preset("btd3"), 42, 7, seed=0)
    ref = td3_module.TD3(td3_module.preset("btd3"), 42, 7, seed=0)

    def with_torch_optim():
        saved = td3_module.adam_step, td3_module.clear_grads
        td3_module.adam_step = lambda o: o.step()  # type: ignore[assignment]
        td3_module.clear_grads = lambda o: o.zero_grad(set_to_none=True)  # type: ignore[assignment]
        try:
            for b in batches:
                ref.update(b)
        finally:
            td3_module.adam_step, td3_module.clear_grads = saved

    def with_adam_step():
        for b in batches:
            lean.update(b)

    with_torch_optim(), with_adam_step()  # warm
    med = paired({"adam_step": with_adam_step, "torch": with_torch_optim}, rounds=15)
    ms = {k: 1e3 * v / len(batches) for k, v in med.items()}
    benchmark.pedantic(with_adam_step, rounds=1)
    report(
        "BTD3 update, batch 100, 1 thread: adam_step + clear_grads vs torch.optim.Adam (fused)",
        [
            f"adam_step {ms['adam_step']:.2f} ms, torch {ms['torch']:.2f} ms per update "
            f"({ms['torch'] / ms['adam_step']:.2f}x)"
        ],
    )


def test_update_dispatch_floor_and_compile(benchmark):
    """Where a BTD3 update's time goes beyond its matrix multiplies (lift's thesis observation:
    obs 18, act 7; batch 100, 256x256; one thread): the same update on 8-wide networks at batch
    2, whose kernels cost next to nothing, is its dispatch, autograd and Python alone; and the
    update's two losses under torch.compile (inductor, C++), the lever that is left beside it
    (not used: compiling takes tens of seconds per process, and its numbers are no longer
    eager's bit for bit)."""
    import algorithms.td3 as td3_module
    from algorithms.adam_step import adam_step, clear_grads

    torch.set_num_threads(1)
    obs_dim, act_dim = 18, 7
    buf = random_buffer(obs_dim, act_dim, 4000)
    agents = {
        "256x256, batch 100": td3_module.TD3(td3_module.preset("btd3"), obs_dim, act_dim),
        "8x8, batch 2": td3_module.TD3(
            td3_module.preset("btd3", hidden=(8, 8), batch_size=2), obs_dim, act_dim
        ),
    }
    batches = {k: [buf.sample(a.batch_size) for _ in range(40)] for k, a in agents.items()}

    def updates(k):
        return lambda: [agents[k].update(b) for b in batches[k]]

    compiled = td3_module.TD3(td3_module.preset("btd3"), obs_dim, act_dim)

    cfg = compiled.cfg

    def q_loss(agent, b, eps):
        """The critic's loss with its targets, as TD3.update computes it (eps drawn outside:
        a generator does not compile)."""
        obs, next_obs = agent.normalize(b.obs), agent.normalize(b.next_obs)
        with torch.no_grad():
            smoothed = agent.actor_targ(next_obs) + eps.clamp(-cfg.noise_clip, cfg.noise_clip)
            t1, t2 = agent.critic_targ(next_obs, smoothed.clamp(-1, 1))
            y, _ = td3_module.td_target(b.rew, b.done, t1, t2, cfg.gamma, cfg.target_bounds)
        return td3_module.critic_loss(agent.critic(obs, b.act), y)

    def pi_loss(agent, obs):
        """The actor's loss, as TD3.update computes it."""
        obs = agent.normalize(obs)
        return td3_module.actor_loss(agent.critic.q1(obs, agent.actor(obs)))

    q_fn, pi_fn = torch.compile(q_loss), torch.compile(pi_loss)

    def compiled_updates():
        for i, b in enumerate(batches["256x256, batch 100"], start=1):
            eps = torch.randn(b.obs.shape[0], act_dim, generator=compiled.gen) * cfg.target_noise
            loss = q_fn(compiled, b, eps)
            clear_grads(compiled.q_opt)
            loss.backward()
            adam_step(compiled.q_opt)
            if i % cfg.policy_delay == 0:
                lp = pi_fn(compiled, b.obs)
                clear_grads(compiled.pi_opt)
                lp.backward()
                adam_step(compiled.pi_opt)
                td3_module.polyak_update(compiled._targets, compiled._online, cfg.polyak)

    t0 = time.perf_counter()
    compiled_updates()
    compile_s = time.perf_counter() - t0
    fns = {k: updates(k) for k in agents} | {"compiled": compiled_updates}
    for f in fns.values():
        f()
    med = paired(fns, rounds=15)
    ms = {k: 1e3 * v / 40 for k, v in med.items()}
    benchmark.pedantic(fns["256x256, batch 100"], rounds=1)
    full, floor = ms["256x256, batch 100"], ms["8x8, batch 2"]
    report(
        "BTD3 update (obs 18, act 7, 1 thread): its dispatch floor and torch.compile",
        [
            f"256x256, batch 100 {full:.2f} ms per update; 8x8, batch 2 {floor:.2f} ms "
            f"(dispatch, autograd and Python: {100 * floor / full:.0f}% of the update)",
            f"the losses under torch.compile {ms['compiled']:.2f} ms per update "
            f"({full / ms['compiled']:.2f}x; {compile_s:.0f} s to compile, first calls)",
        ],
    )


def test_env_step_parts(benchmark):
    """What one Lift env step (thesis observation set) spends where: `task.step` whole, the fast
    step alone, the observation recomputed from the state, and its forward kinematics."""
    from harness.env.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name="lift", obs_keys="thesis", horizon=10**6, hold_steps=10**6))
    _warm(task, 50)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(100, 7))
    fast_step = task._step_env
    fns = {
        "task.step": lambda: [task.step(a) for a in actions],
        "fast step": lambda: [fast_step(a) for a in actions],
        "observe_state": lambda: [task.observe_state() for _ in actions],
        "sim.forward": lambda: [task.env.sim.forward() for _ in actions],
    }
    med = paired(fns, rounds=20)
    benchmark.pedantic(fns["task.step"], rounds=1)
    report(
        "lift env step (thesis observation set), its parts, ms per step (100 steps x 20 rounds)",
        [", ".join(f"{k} {v * 10:.3f}" for k, v in med.items())],
    )


def test_resident_memory_over_calql_updates_with_and_without_heap_release(benchmark):
    """RSS of a fresh process over 6,000 Cal-QL updates (the peers suite's CPU variant: batch
    100, 4 actions per source; obs 18, act 7), with and without release_freed_memory() every
    500 updates (the loop's log steps): glibc's retention of freed tensors, measured."""
    probe = """
import sys, torch
sys.path.insert(0, "tests/benchmarks")
from test_speed import random_buffer
from algorithms.calql import CQL, preset
from harness.train.heap import release_freed_memory
torch.set_num_threads(1)
rss = lambda: int(open("/proc/self/statm").read().split()[1]) * 4096 / 2**20
buf = random_buffer(18, 7, 4000)
agent = CQL(preset("calql", batch_size=100, n_actions=4), 18, 7)
out = []
for i in range(1, 6001):
    agent.update(buf.sample(100, with_mc_return=True), want_metrics=i % 500 == 0)
    if i % 500 == 0:
        if sys.argv[1] == "release":
            release_freed_memory()
        if i % 2000 == 0:
            out.append(f"{rss():.0f}")
print(" ".join(out))
"""
    benchmark.pedantic(lambda: None, rounds=1)
    report(
        "Cal-QL updates (batch 100, 4 actions), resident MB after 2,000 / 4,000 / 6,000 updates",
        _resident_mb_rows(probe, ("keep", "release")),
    )


def _resident_mb_rows(probe: str, modes: tuple[str, ...]) -> list[str]:
    """Run the probe in a fresh process per mode (its argv[1]); one row of what each printed."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    rows = []
    for mode in modes:
        run = [sys.executable, "-c", probe, mode]
        out = subprocess.run(run, cwd=root, capture_output=True, text=True, check=True)
        rows.append(f"{mode:12s} {out.stdout.strip()}")
    return rows


def test_resident_memory_over_btd3_updates_with_the_polyak_step_recorded_or_not(benchmark):
    """RSS of a fresh process over 6,000 BTD3 updates (obs 32, act 7, batch 100), the heap
    released every 500 as the loop does, with the target update as it was before the fix
    (in grad mode: every call chained an autograd node onto each target parameter) and as it
    is (algorithms/critics.py polyak_update, under no_grad; td3.py's name for it is patched)."""
    probe = """
import sys, torch
sys.path.insert(0, "tests/benchmarks")
from test_speed import random_buffer
import algorithms.td3 as td3
from harness.train.heap import release_freed_memory
torch.set_num_threads(1)
if sys.argv[1] == "recorded":
    td3.polyak_update = lambda t, s, polyak: torch._foreach_lerp_(t, s, 1.0 - polyak)
rss = lambda: int(open("/proc/self/statm").read().split()[1]) * 4096 / 2**20
buf = random_buffer(32, 7, 4000)
agent = td3.TD3(td3.preset("btd3"), 32, 7)
out = []
for i in range(1, 6001):
    agent.update(buf.sample(100), want_metrics=i % 500 == 0)
    if i % 500 == 0:
        release_freed_memory()
        if i % 2000 == 0:
            out.append(f"{rss():.0f}")
print(" ".join(out))
"""
    benchmark.pedantic(lambda: None, rounds=1)
    report(
        "BTD3 updates (batch 100), resident MB after 2,000 / 4,000 / 6,000 updates",
        _resident_mb_rows(probe, ("recorded", "no_grad")),
    )
