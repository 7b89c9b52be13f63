"""Test episodes: the rollout (`eval_episode`, `evaluation_row`) and the estimation-bias maths
as pure functions (tested on hand numbers; G_t is algorithms/returns.py's).

The thesis measures how far the critic is from the truth on the states the policy visits:
bias_t = Q1(s_t, pi(s_t)) - G_t, with G_t the discounted return actually collected from t on,
bootstrapped with nothing past the episode's end (a truncated episode's tail counts 0, which
makes G_t a lower bound there; terminal success stops the sum as the TD target does).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from algorithms.agent import Agent
from algorithms.returns import discounted_returns


def estimation_bias(q_values, rewards, terminals, gamma: float) -> np.ndarray:
    """Q(s_t, a_t) - G_t per step of one test episode."""
    return np.asarray(q_values, dtype=np.float64) - discounted_returns(rewards, terminals, gamma)


@dataclass(frozen=True)
class EvalEpisode:
    """One deterministic test episode: what an evaluation row and the recording are made of."""

    rewards: np.ndarray
    held: bool
    """Success held for hold_steps (the thesis' success)."""
    bias: np.ndarray | None
    """Q1(s_t, a_t) - G_t per step; None for a learner without a critic."""
    path: dict[str, list]
    """eef_pos and object_pos per step, for the recording's trajectories."""


STOP_CHECK_STEPS = 10  # how often (env steps) an episode asks whether to stop


def eval_episode(
    agent: Agent, task, hold_steps: int, seed: int | None, stop: Callable[[], bool] | None = None
) -> EvalEpisode | None:
    """Run the deterministic policy from task.reset(seed) until the episode is over; None if
    `stop()` turns true on the way (a signal, the wall budget: a cell stops within seconds)."""
    obs, info = task.reset(seed=seed)
    observations, actions, rewards, terminals = [], [], [], []
    path = {"eef_pos": [info.get("eef_pos")], "object_pos": [info.get("object_pos")]}
    while True:
        a = agent.act(obs, explore=False)
        next_obs, r, term, _trunc, info = task.step(a)
        observations.append(obs)
        actions.append(a)
        rewards.append(r)
        terminals.append(term)
        path["eef_pos"].append(info.get("eef_pos"))
        path["object_pos"].append(info.get("object_pos"))
        obs = next_obs
        if info["episode_over"]:
            break
        if stop is not None and len(rewards) % STOP_CHECK_STEPS == 0 and stop():
            return None
    bias = None
    if agent.has_critic:
        q = agent.q_value(np.stack(observations), np.stack(actions))
        bias = estimation_bias(q, rewards, terminals, agent.gamma)
    held = info["success_steps"] >= hold_steps
    return EvalEpisode(np.asarray(rewards, dtype=np.float64), bool(held), bias, path)


def evaluation_row(episodes: list[EvalEpisode]) -> dict[str, float]:
    """The eval metrics of harness/train/metrics.py over the episodes of one evaluation."""
    row = {
        "eval_return": float(np.mean([float(np.sum(e.rewards)) for e in episodes])),
        "eval_success": float(np.mean([float(e.held) for e in episodes])),
        "eval_length": float(np.mean([len(e.rewards) for e in episodes])),
    }
    biases = [e.bias for e in episodes if e.bias is not None]
    if biases:
        bias = np.concatenate(biases)
        row.update(bias_mean=float(bias.mean()), bias_std=float(bias.std()))
    return row
