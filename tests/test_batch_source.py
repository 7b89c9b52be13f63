"""Where a learner's batches come from (harness/data/replay.py, as the loop calls it): uniform
over the buffer with today's exact draws, or a learner's demo_fraction of demonstrations and the
rest online; and the mc_return column (per demo, per online episode at its end, checkpointed)."""

import numpy as np
import pytest
import torch

from algorithms.returns import discounted_returns
from harness.data.replay import ReplayBuffer, demo_mc_returns


def numbered(n_demo: int, n_online: int, capacity: int | None = None, seed: int = 0):
    """A buffer whose row i holds obs = [i] (so a batch shows which rows it drew)."""
    cap = capacity if capacity is not None else n_demo + n_online + 10
    buf = ReplayBuffer(1, 1, cap, seed=seed)
    if n_demo:
        o = np.arange(n_demo, dtype=np.float32)[:, None]
        z = np.zeros(n_demo, np.float32)
        buf.load_demonstrations(o, o * 0, z, o, z)
    for i in range(n_demo, n_demo + n_online):
        buf.add([i], [0.0], 0.0, [i], 0.0)
    return buf


def rows_of(batch) -> np.ndarray:
    return batch.obs[:, 0].numpy().astype(np.int64)


# -- uniform batches: exactly today's draws ----------------------------------------------------
def todays_indices(seed: int, sizes: list[int], n: int) -> list[np.ndarray]:
    """A copy of ReplayBuffer.sample's draws before demo_fraction existed."""
    rng = np.random.default_rng([seed, 4])
    return [rng.integers(0, size, n) for size in sizes]


@pytest.mark.parametrize("with_mc_return", [False, True])
def test_uniform_batches_draw_exactly_todays_rows(with_mc_return):
    buf, n, sizes, got = numbered(300, 0, capacity=1000, seed=5), 64, [], []
    for step in range(200):  # a buffer that grows between batches, as online
        if step % 3 == 0:
            buf.add([buf.size], [0.0], 0.0, [buf.size], 0.0)
        sizes.append(buf.size)
        b = buf.sample(n, demo_fraction=None, with_mc_return=with_mc_return)
        assert (b.mc_return is not None) == with_mc_return
        got.append(rows_of(b))
    for g, want in zip(got, todays_indices(5, sizes, n)):
        np.testing.assert_array_equal(g, want)


def test_uniform_batches_match_indices_recorded_before_the_change():
    buf = numbered(600, 400, capacity=2000, seed=3)
    assert rows_of(buf.sample(10)).tolist() == [8, 898, 584, 455, 240, 117, 703, 103, 311, 510]
    assert rows_of(buf.sample(10)).tolist() == [64, 712, 721, 178, 807, 789, 729, 863, 293, 616]


# -- demo_fraction: exact proportions --------------------------------------------------------
@pytest.mark.parametrize("f", [0.0, 0.25, 0.3, 0.5, 0.9, 1.0])
@pytest.mark.parametrize("n", [1, 7, 64, 256])
def test_demo_fraction_takes_exactly_round_f_n_rows_from_the_demos(f, n):
    buf = numbered(500, 300)
    for _ in range(100):
        rows = rows_of(buf.sample(n, demo_fraction=f))
        assert len(rows) == n
        assert (rows < 500).sum() == round(f * n)  # demos first, then online rows
        assert (rows[: round(f * n)] < 500).all() and (rows[round(f * n) :] >= 500).all()
        assert rows.min() >= 0 and rows.max() < 800


def test_each_part_is_uniform_over_its_own_rows():
    buf = numbered(200, 100)
    rows = np.concatenate([rows_of(buf.sample(256, demo_fraction=0.5)) for _ in range(400)])
    demo, online = rows[rows < 200], rows[rows >= 200]
    assert len(demo) == len(online) == 400 * 128
    # every row drawn, and each count within 5 sd of its binomial mean
    for part, lo, hi in ((demo, 0, 200), (online, 200, 300)):
        counts = np.bincount(part - lo, minlength=hi - lo)
        p = 1 / (hi - lo)
        mean, sd = len(part) * p, np.sqrt(len(part) * p * (1 - p))
        assert len(counts) == hi - lo and np.abs(counts - mean).max() < 5 * sd


def test_all_from_the_demos_before_any_online_row_and_all_online_without_demos():
    before = numbered(50, 0)
    assert (rows_of(before.sample(64, demo_fraction=0.5)) < 50).all()
    online_only = numbered(0, 80)
    rows = rows_of(online_only.sample(64, demo_fraction=0.5))
    assert len(rows) == 64 and rows.max() < 80
    with pytest.raises(ValueError, match="empty"):
        numbered(0, 0).sample(4, demo_fraction=0.5)
    with pytest.raises(ValueError, match="demo_fraction"):
        before.sample(4, demo_fraction=1.5)


def test_online_rows_come_from_the_whole_ring_once_it_wraps():
    buf = numbered(10, 0, capacity=30)  # a ring of 20 online rows
    for i in range(45):  # wraps twice and a bit
        buf.add([100 + i], [0.0], 0.0, [100 + i], 0.0)
    rows = np.concatenate([rows_of(buf.sample(64, demo_fraction=0.25)) for _ in range(50)])
    assert set(rows[rows < 100]) == set(range(10))
    assert set(rows[rows >= 100]) == set(range(125, 145))  # the 20 newest online rows


# -- mc_return -------------------------------------------------------------------------------
GAMMA = 0.9


def test_mc_returns_of_two_demos_and_two_online_episodes():
    """Demo A succeeds at its 3rd step, demo B is cut with nothing; online, a truncated episode
    with a reward that did not end it, then one that ends in success."""
    rew = np.array([0, 0, 1, 0, 0], np.float32)
    done = np.array([0, 0, 1, 0, 0], np.float32)
    mc = demo_mc_returns(rew, done, np.array([3, 2]), GAMMA)
    np.testing.assert_allclose(mc, [0.81, 0.9, 1.0, 0.0, 0.0], rtol=1e-6)
    assert mc.dtype == np.float32
    buf = ReplayBuffer(1, 1, 20)
    o = np.arange(5, dtype=np.float32)[:, None]
    buf.load_demonstrations(o, o * 0, rew, o, done, np.array([3, 2]), GAMMA)
    np.testing.assert_array_equal(buf.mc_return[:5], mc)

    truncated = [(0.0, 0.0), (1.0, 0.0), (0.0, 0.0)]  # (r, d): a reward, then the horizon
    terminal = [(0.0, 0.0), (0.0, 0.0), (1.0, 1.0)]
    for episode in (truncated, terminal):
        for r, d in episode:
            buf.add([buf.size], [0.0], r, [buf.size], d)
            assert buf.mc_return[buf.size - 1] == 0.0  # 0 until the episode ends
        buf.write_episode_mc_returns(len(episode), GAMMA)
    # truncated: G = 0.9, 1, 0 (its tail counts 0); terminal: 0.81, 0.9, 1
    want = [0.81, 0.9, 1.0, 0.0, 0.0, 0.9, 1.0, 0.0, 0.81, 0.9, 1.0]
    np.testing.assert_allclose(buf.mc_return[: buf.size], want, rtol=1e-6)
    b = buf.sample(32, with_mc_return=True)
    rows = rows_of(b)
    np.testing.assert_allclose(b.mc_return.numpy(), np.asarray(want, np.float32)[rows])
    assert b.mc_return.dtype == torch.float32


def test_an_episode_through_the_rings_wrap_gets_its_own_rows():
    buf = numbered(2, 0, capacity=8)  # ring of 6
    for i in range(4):  # rows 2-5, a success on the last
        buf.add([i], [0.0], float(i == 3), [i], float(i == 3))
    buf.write_episode_mc_returns(4, GAMMA)
    episode = [(0.0, 0.0)] * 4 + [(1.0, 1.0)]  # rows 6, 7, then 2, 3, 4 after the wrap
    for r, d in episode:
        buf.add([0], [0.0], r, [0], d)
    buf.write_episode_mc_returns(5, GAMMA)
    np.testing.assert_array_equal(buf.last_rows(5), [6, 7, 2, 3, 4])
    want = discounted_returns([0, 0, 0, 0, 1], [0, 0, 0, 0, 1], GAMMA).astype(np.float32)
    np.testing.assert_array_equal(buf.mc_return[[6, 7, 2, 3, 4]], want)
    assert buf.mc_return[5] == 1.0  # the old episode's last row, not overwritten
    with pytest.raises(ValueError, match="online rows"):
        buf.last_rows(7)
    # an episode longer than the ring keeps the returns of the rows it still holds
    buf.set_last_mc_return(np.arange(9, dtype=np.float32))
    np.testing.assert_array_equal(buf.mc_return[buf.last_rows(6)], np.arange(3, 9))


def test_mc_return_survives_a_checkpoint_and_an_old_checkpoint_loads_with_zeros():
    buf = numbered(4, 6, seed=1)
    buf.set_last_mc_return(np.linspace(0.1, 0.6, 6))
    state = buf.state_dict()
    assert state["mc_return"].shape == (6,)  # online rows only
    other = numbered(4, 0, capacity=20, seed=1)
    other.load_state_dict(state)
    np.testing.assert_array_equal(other.mc_return, buf.mc_return)
    b1, b2 = buf.sample(16, 0.5, True), other.sample(16, 0.5, True)
    for x, y in zip(b1, b2):
        torch.testing.assert_close(x, y)
    from pathlib import Path

    from harness.train.resume import upgrade_checkpoint

    old = {k: v for k, v in buf.state_dict().items() if k != "mc_return"}  # schema 0's buffer
    again = numbered(4, 0, capacity=20, seed=1)
    again.mc_return[:] = 7.0  # whatever was there
    again.load_state_dict(
        upgrade_checkpoint(Path("c.pt"), {"counters": {}, "buffer": old})["buffer"]
    )
    assert (again.mc_return[4:10] == 0).all() and (again.mc_return[:4] == 7.0).all()
