"""Discounted returns: the one function every part of the project uses for them (the harness'
estimation bias of test episodes, the Monte-Carlo returns Cal-QL's floor reads).

    G_t = r_t + gamma (1 - d_t) G_{t+1}, restarting after each episode end, G = 0 past the end

Terminal on success, as the harness' data is: a done row stops the sum as the TD target does.
Nothing is bootstrapped past an episode's last row, so a truncated episode's tail counts 0 (a
lower bound where rewards are >= 0); the Cal-QL code's calc_return_to_go does the same, less its
reward_neg / (1 - gamma) case for an all-negative episode (rewards here are 0/1).
"""

from __future__ import annotations

import numpy as np


def discounted_returns(rewards, dones, gamma: float, episode_ends=None) -> np.ndarray:
    """G_t over flat arrays of transitions in episode order (float64). `episode_ends` marks the
    last row of each episode (the sum restarts after it); None = the rows are one episode."""
    r, d = np.asarray(rewards, np.float64), np.asarray(dones, np.float64)
    ends = np.zeros(r.shape, bool) if episode_ends is None else np.asarray(episode_ends, bool)
    if not r.shape == d.shape == ends.shape or r.ndim != 1:
        shapes = f"{r.shape}, {d.shape}, {ends.shape}"
        raise ValueError(f"need 1-d rewards, dones, episode_ends of one length, got {shapes}")
    out = np.empty_like(r)
    g = 0.0
    for t in range(len(r) - 1, -1, -1):
        g = r[t] + gamma * (1.0 - d[t]) * (0.0 if ends[t] else g)
        out[t] = g
    return out


def episode_ends(lengths) -> np.ndarray:
    """The `episode_ends` mask of episodes of these lengths laid end to end."""
    lengths = np.asarray(lengths, np.int64)
    if lengths.ndim != 1 or (lengths < 1).any():
        raise ValueError(f"need 1-d episode lengths >= 1, got {lengths}")
    ends = np.zeros(int(lengths.sum()), bool)
    ends[np.cumsum(lengths) - 1] = True
    return ends
