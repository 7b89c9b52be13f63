"""Our SAC against stable-baselines3's on Pendulum-v1 with one set of settings (`make bench`;
never part of `make test`): 3 seeds, deterministic test returns (10 episodes) at 5k, 10k and 20k
env steps, and the wall time of each run, one thread, side by side in one process.

Settings, SB3's SAC defaults on both sides: lr 3e-4, batch 256, buffer 1e6, tau 0.005, gamma 0.99,
one update per env step, learned temperature towards -|A|, MLP 256x256, 100 uniform random steps
before learning (SB3's learning_starts; ours start_steps = update_after = 100). About 6 x 6 min
of one core on a quiet machine; the figures go to the issue's note, not into an assertion
beyond "both learn" (Pendulum's random policy scores about -1,200)."""

from __future__ import annotations

import csv
import time

import numpy as np
import pytest
import torch
from test_speed import report

pytestmark = pytest.mark.benchmark
SEEDS, CHECKPOINTS, EPISODES = (0, 1, 2), (5_000, 10_000, 20_000), 10


def _ours(seed: int, tmp_path) -> tuple[list[float], float]:
    from harness import store
    from harness.train.training import train

    cfg = tmp_path / f"sac-{seed}.yaml"
    cfg.write_text(
        f"algorithm: sac\ndataset: null\nseed: {seed}\ntask: {{name: Pendulum-v1}}\n"
        f"budget: {{env_steps: {CHECKPOINTS[-1]}}}\nstart_steps: 100\nupdate_after: 100\n"
        f"eval_every: null\neval_every_steps: {CHECKPOINTS[0]}\neval_episodes: {EPISODES}\n"
        "eval_fresh_starts: true\nlog_every: 1000\nrecord: false\n"
    )
    t0 = time.perf_counter()
    assert train(tmp_path / f"ours-{seed}", str(cfg)) == "done"
    seconds = time.perf_counter() - t0
    with open(tmp_path / f"ours-{seed}" / store.METRICS) as fh:
        got = {int(r[2]): float(r[5]) for r in csv.reader(fh) if r[4] == "eval_return"}
    return [got[c] for c in CHECKPOINTS], seconds


def _sb3(seed: int) -> tuple[list[float], float]:
    import gymnasium as gym
    from stable_baselines3 import SAC as SB3SAC
    from stable_baselines3.common.evaluation import evaluate_policy

    model = SB3SAC("MlpPolicy", gym.make("Pendulum-v1"), seed=seed, device="cpu", verbose=0)
    eval_env = gym.make("Pendulum-v1")
    eval_env.reset(seed=seed + 10_000)
    out, done, seconds = [], 0, 0.0
    for c in CHECKPOINTS:
        t0 = time.perf_counter()
        model.learn(c - done, reset_num_timesteps=done == 0)
        seconds += time.perf_counter() - t0
        done = c
        mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=EPISODES, deterministic=True)
        out.append(float(mean))
    return out, seconds


def test_sac_learns_pendulum_as_stable_baselines3_does(benchmark, tmp_path):
    torch.set_num_threads(1)
    runs = {"ours": [], "sb3": []}
    for seed in SEEDS:  # alternating, so a busy machine slows both alike
        runs["sb3"].append(_sb3(seed))
        runs["ours"].append(_ours(seed, tmp_path))
    benchmark.pedantic(lambda: None, rounds=1)
    lines = []
    for name, rs in runs.items():
        r = np.array([x[0] for x in rs])  # seeds x checkpoints
        cells = ", ".join(
            f"{c // 1000}k {r[:, i].mean():7.1f} +- {r[:, i].std(ddof=1):5.1f}"
            for i, c in enumerate(CHECKPOINTS)
        )
        per_seed = " | ".join(" ".join(f"{v:7.1f}" for v in row) for row in r)
        wall = np.median([x[1] for x in rs])
        lines.append(f"{name:4s} mean +- sd over seeds: {cells}; median wall {wall:6.0f} s")
        lines.append(f"     per seed (5k 10k 20k): {per_seed}")
    report(
        f"SAC on Pendulum-v1, deterministic return over {EPISODES} episodes, seeds {SEEDS}",
        lines,
    )
    final = {n: np.mean([x[0][-1] for x in rs]) for n, rs in runs.items()}
    assert final["ours"] > -600 and final["sb3"] > -600, final  # both learn (random: ~-1200)
