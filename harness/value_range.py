"""Where true Q-values can lie, and the numbers derived from it: the divergence bound and the
report's two rules on the critic's range (defined before any thesis-scale data came in).

With rewards in [r_min, r_max] and discount gamma, every true Q(s, a) = E[sum_t gamma^t r_t]
lies in [min(0, r_min) / (1 - gamma), max(0, r_max) / (1 - gamma)]. Where every positive
reward ends the episode (the thesis' tasks: reward 1 on success, terminal on success) at most
one positive reward is ever collected, so the upper end is max(0, r_max): [0, 1] for the 0/1
reward (thesis, Theorem 5-1.3).
"""

from __future__ import annotations

import math

DIVERGENCE_MARGIN = 100.0
"""A critic is `diverged` once a logged batch Q lies this many times beyond the largest |Q| a
true value can take (two orders of magnitude: 100 on the thesis' [0, 1] tasks; the TD3 critic
that reached 1,882 on lift-mg counts as diverged, the TD3 seed that learned, batch Q -16.7 to
2.2, does not)."""
UNKNOWN_Q_BOUND = 1e4
"""The bound where the task's reward range is not known (a Gymnasium env without a finite one)."""

PRETRAIN_MARGIN = 0.5
"""'Could not be pretrained': over the last PRETRAIN_TAIL of pretraining's updates some batch Q
lies more than this many interval widths outside the true interval ([-0.5, 1.5] on [0, 1]),
or the cell diverged while pretraining."""
PRETRAIN_TAIL = 0.1
"""The share of pretraining, at its end, that the rule above looks at (the last 2,000 of 20,000)."""
ONLINE_MARGIN = 1.0
"""'Unstable online': at some online log interval a batch Q lies more than this many interval
widths outside the true interval ([-1, 2] on [0, 1]), or the cell diverged online."""


def q_interval(
    r_min: float, r_max: float, gamma: float, terminal_on_reward: bool
) -> tuple[float, float]:
    """[min(0, r_min) / (1 - gamma), max(0, r_max) / (1 - gamma)]; the upper end is max(0, r_max)
    where every positive reward is terminal."""
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must be in [0, 1), got {gamma}")
    low = min(0.0, r_min) / (1.0 - gamma)
    high = max(0.0, r_max) if terminal_on_reward else max(0.0, r_max) / (1.0 - gamma)
    return low, high


def default_q_bound(interval: tuple[float, float] | None) -> float:
    """DIVERGENCE_MARGIN x the largest |Q| in the interval; UNKNOWN_Q_BOUND without one."""
    if interval is None:
        return UNKNOWN_Q_BOUND
    reach = max(abs(interval[0]), abs(interval[1]))
    return DIVERGENCE_MARGIN * reach if reach > 0 else UNKNOWN_Q_BOUND


def widened(interval: tuple[float, float], margin: float) -> tuple[float, float]:
    """The interval widened by `margin` times its width on each side."""
    low, high = interval
    width = high - low
    return low - margin * width, high + margin * width


def outside(q_min: float, q_max: float, interval: tuple[float, float], margin: float) -> bool:
    """True where [q_min, q_max] is not inside the interval widened by `margin` widths
    (NaN: out)."""
    low, high = widened(interval, margin)
    if math.isnan(q_min) or math.isnan(q_max):
        return True
    return q_min < low or q_max > high
