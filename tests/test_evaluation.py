"""The estimation bias of test episodes on hand-computed numbers."""

import numpy as np

from harness.train.evaluation import discounted_returns, estimation_bias


def test_discounted_returns_stop_at_success_and_count_nothing_past_the_end():
    # success (r = 1, terminal) at the last step: G = gamma^k back from it
    assert np.allclose(discounted_returns([0, 0, 1], [0, 0, 1], 0.5), [0.25, 0.5, 1.0])
    # held success: terminal on every success step, so each G_t is just r_t
    assert np.allclose(discounted_returns([0, 1, 1], [0, 1, 1], 0.9), [0.9, 1.0, 1.0])
    # a truncated failure: all zeros, nothing bootstrapped past the horizon
    assert np.allclose(discounted_returns([0, 0, 0], [0, 0, 0], 0.99), [0.0, 0.0, 0.0])
    # a non-terminal reward keeps discounting through
    assert np.allclose(discounted_returns([1, 0, 2], [0, 0, 0], 0.5), [1 + 0.25 * 2, 1.0, 2.0])


def test_estimation_bias_is_q_minus_the_return():
    assert np.allclose(
        estimation_bias([0.3, 0.6, 1.2], [0, 0, 1], [0, 0, 1], 0.5), [0.05, 0.1, 0.2]
    )
