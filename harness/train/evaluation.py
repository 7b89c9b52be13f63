"""The estimation-bias maths of test episodes, as pure functions (tested on hand numbers).

The thesis measures how far the critic is from the truth on the states the policy visits:
bias_t = Q1(s_t, pi(s_t)) - G_t, with G_t the discounted return actually collected from t on,
bootstrapped with nothing past the episode's end (a truncated episode's tail counts 0, which
makes G_t a lower bound there; terminal success stops the sum as the TD target does).
"""

from __future__ import annotations

import numpy as np


def discounted_returns(rewards, terminals, gamma: float) -> np.ndarray:
    """G_t = r_t + gamma (1 - d_t) G_{t+1}, G = 0 past the last step."""
    r = np.asarray(rewards, dtype=np.float64)
    d = np.asarray(terminals, dtype=np.float64)
    g, ret = np.zeros(r.size), 0.0
    for t in range(r.size - 1, -1, -1):
        ret = r[t] + gamma * (1.0 - d[t]) * ret
        g[t] = ret
    return g


def estimation_bias(q_values, rewards, terminals, gamma: float) -> np.ndarray:
    """Q(s_t, a_t) - G_t per step of one test episode."""
    return np.asarray(q_values, dtype=np.float64) - discounted_returns(rewards, terminals, gamma)
