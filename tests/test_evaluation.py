"""The estimation bias of test episodes on hand-computed numbers (its discounted returns:
tests/test_returns.py)."""

import numpy as np

from harness.train.evaluation import estimation_bias


def test_estimation_bias_is_q_minus_the_return():
    assert np.allclose(
        estimation_bias([0.3, 0.6, 1.2], [0, 0, 1], [0, 0, 1], 0.5), [0.05, 0.1, 0.2]
    )
