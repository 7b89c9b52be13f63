"""algorithms/returns.py, the one discounted-return function, on hand-computed numbers: one
episode (the harness' estimation bias) and flat arrays of many (Cal-QL's mc_return)."""

import numpy as np
import pytest

from algorithms.returns import discounted_returns, episode_ends


def test_discounted_returns_stop_at_success_and_count_nothing_past_the_end():
    # success (r = 1, terminal) at the last step: G = gamma^k back from it
    assert np.allclose(discounted_returns([0, 0, 1], [0, 0, 1], 0.5), [0.25, 0.5, 1.0])
    # held success: terminal on every success step, so each G_t is just r_t
    assert np.allclose(discounted_returns([0, 1, 1], [0, 1, 1], 0.9), [0.9, 1.0, 1.0])
    # a truncated failure: all zeros, nothing bootstrapped past the horizon
    assert np.allclose(discounted_returns([0, 0, 0], [0, 0, 0], 0.99), [0.0, 0.0, 0.0])
    # a non-terminal reward keeps discounting through
    assert np.allclose(discounted_returns([1, 0, 2], [0, 0, 0], 0.5), [1 + 0.25 * 2, 1.0, 2.0])


def test_discounted_returns_restart_at_each_episode_end():
    # episode 1 succeeds at its 3rd step, episode 2 is truncated with nothing, episode 3 succeeds
    rew = [0, 0, 1, 0, 0, 0, 1]
    done = [0, 0, 1, 0, 0, 0, 1]
    ends = [0, 0, 1, 0, 1, 0, 1]
    want = [0.81, 0.9, 1.0, 0.0, 0.0, 0.9, 1.0]
    got = discounted_returns(rew, done, 0.9, episode_ends=ends)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    # the same from the episodes' lengths
    np.testing.assert_array_equal(episode_ends([3, 2, 2]), np.asarray(ends, bool))


def test_an_episode_end_without_a_terminal_stops_the_sum():
    # a truncated episode with a reward on its last row, then one that succeeds: the first
    # episode's G takes nothing from the second
    g = discounted_returns([0, 1, 0, 1], [0, 0, 0, 1], 0.5, episode_ends=[0, 1, 0, 1])
    np.testing.assert_allclose(g, [0.5, 1.0, 0.5, 1.0])


def test_discounted_returns_terminal_inside_an_episode_and_an_open_end():
    # a success that holds: terminal rows inside one episode each restart the sum
    g = discounted_returns([0, 1, 1], [0, 1, 1], 0.9, episode_ends=[0, 0, 1])
    np.testing.assert_allclose(g, [0.9, 1.0, 1.0])
    # non-terminal rewards add up: G = 1 + 0.9 * (0 + 0.9 * 1) = 1.81
    g = discounted_returns([1, 0, 1], [0, 0, 1], 0.9, episode_ends=[0, 0, 1])
    np.testing.assert_allclose(g, [1.81, 0.9, 1.0])
    # the last row not flagged as an end: nothing is counted beyond it (a lower bound)
    got = discounted_returns([0, 0], [0, 0], 0.9, episode_ends=[0, 0])
    np.testing.assert_allclose(got, [0.0, 0.0])
    out = discounted_returns(np.zeros(3), np.zeros(3), 0.99, episode_ends=np.ones(3, bool))
    assert out.dtype == np.float64  # the bias maths' precision; the buffer stores float32
    with pytest.raises(ValueError, match="one length"):
        discounted_returns([0, 1], [0, 1], 0.9, episode_ends=[1])
    with pytest.raises(ValueError, match="lengths"):
        episode_ends([2, 0])


def test_one_episode_is_the_same_with_or_without_its_end_marked():
    rng = np.random.default_rng(0)
    r, d = rng.random(50), (rng.random(50) < 0.1).astype(float)
    ends = np.zeros(50, bool)
    ends[-1] = True
    a, b = discounted_returns(r, d, 0.97), discounted_returns(r, d, 0.97, episode_ends=ends)
    np.testing.assert_array_equal(a, b)
