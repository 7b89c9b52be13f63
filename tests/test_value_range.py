"""The true-Q interval, the divergence bound and the report's two critic rules, on hand numbers."""

import math

import numpy as np
import pandas as pd
import pytest
import torch

from algorithms.agent import Batch
from algorithms.q_window import QWindow
from algorithms.td3 import TD3, preset
from harness.env.tasks import TaskConfig
from harness.value_range import default_q_bound, outside, q_interval, widened
from reports.tables import critic_rules


def test_q_interval_for_terminal_and_non_terminal_rewards():
    # 0/1 reward at gamma 0.99: sum gamma^t <= 1 / (1 - 0.99) = 100; terminal on success: at most 1.
    assert q_interval(0.0, 1.0, 0.99, terminal_on_reward=False) == pytest.approx((0.0, 100.0))
    assert q_interval(0.0, 1.0, 0.99, terminal_on_reward=True) == (0.0, 1.0)
    # Pendulum-like rewards in [-16.27, 0] at gamma 0.9: [-162.7, 0].
    assert q_interval(-16.27, 0.0, 0.9, terminal_on_reward=False) == pytest.approx((-162.7, 0.0))
    # a positive floor still includes 0 (an episode can end before any reward).
    assert q_interval(2.0, 3.0, 0.5, terminal_on_reward=False) == pytest.approx((0.0, 6.0))
    with pytest.raises(ValueError):
        q_interval(0.0, 1.0, 1.0, terminal_on_reward=False)


def test_default_q_bound_is_a_hundred_times_the_largest_true_q():
    assert default_q_bound((0.0, 1.0)) == 100.0
    assert default_q_bound((-162.7, 0.0)) == pytest.approx(16_270.0)
    assert default_q_bound(None) == 1e4
    assert default_q_bound((0.0, 0.0)) == 1e4


def test_widened_and_outside():
    assert widened((0.0, 1.0), 0.5) == (-0.5, 1.5)
    assert widened((0.0, 1.0), 1.0) == (-1.0, 2.0)
    assert not outside(-0.5, 1.5, (0.0, 1.0), 0.5)  # on the edge is inside
    assert outside(-0.51, 1.0, (0.0, 1.0), 0.5) and outside(0.0, 1.51, (0.0, 1.0), 0.5)
    assert outside(math.nan, 1.0, (0.0, 1.0), 0.5)


def test_resolved_configs_carry_the_interval_and_bound():
    from harness.train.cell_config import TrainConfig, resolve

    lift = resolve(TrainConfig(dataset="lift-ph"))
    assert lift.q_range == (0.0, 1.0) and lift.q_bound == 100.0 and lift.q_bound <= 1000
    mine = resolve(TrainConfig(dataset="lift-ph", q_bound=5.0))
    assert mine.q_bound == 5.0  # a cell's own bound wins
    pendulum = resolve(TrainConfig(dataset=None, task=TaskConfig(name="Pendulum-v1")))
    assert pendulum.q_range is None and pendulum.q_bound == 1e4  # Gymnasium 1.x: no reward_range


@pytest.mark.parametrize(
    "algorithm, learner, soft",
    [
        ("sac", {}, True),  # the entropy backup: a soft value, not a return
        ("sac", {"target_bounds": [0.0, 1.0]}, False),  # the bound clips it back
        ("sac", {"backup_entropy": False}, False),
        ("rlpd", {}, False),  # no entropy in RLPD's backup
        ("calql", {}, False),
        ("td3", {}, False),
    ],
)
def test_a_soft_value_gets_no_interval_and_the_unknown_bound(algorithm, learner, soft):
    from harness.train.cell_config import TrainConfig, resolve

    cell = resolve(TrainConfig(dataset="lift-ph", algorithm=algorithm, learner=learner))
    if soft:
        assert cell.q_range is None and cell.q_bound == 1e4
    else:
        assert cell.q_range == (0.0, 1.0) and cell.q_bound == 100.0


def test_q_window_reduces_over_every_update_since_the_last_read():
    w = QWindow()
    w.add(torch.tensor([[0.0, 2.0], [1.0, 1.0]]))
    w.add(torch.tensor([[-1.0, 0.5], [3.0, 0.0]]))
    out = {k: float(v) for k, v in w.read().items()}
    # critic 1: min -1, max 2, mean of the batch means (1 + -0.25) / 2;
    # critic 2: 0, 3, (1 + 1.5) / 2
    assert out == {
        "q1_min": -1.0,
        "q1_max": 2.0,
        "q1_mean": 0.375,
        "q2_min": 0.0,
        "q2_max": 3.0,
        "q2_mean": 1.25,
    }
    assert w.read() == {}  # emptied when read
    w.add(torch.tensor([[5.0], [6.0]]))
    assert float(w.read()["q1_min"]) == 5.0


def _batches(n, seed=0):
    g = np.random.default_rng(seed)
    f = lambda *s: torch.as_tensor(g.standard_normal(s), dtype=torch.float32)  # noqa: E731
    return [
        Batch(f(32, 5), f(32, 2).clamp(-1, 1), (f(32) > 1).float(), f(32, 5), (f(32) > 1).float())
        for _ in range(n)
    ]


def test_logged_q_extremes_cover_every_batch_in_between():
    """Two identical learners on identical batches: one logs every update (its values are each
    batch's own), the other every 10th. The latter's extremes are the former's over the window,
    and logging never changes training."""
    every, tenth = (
        TD3(preset("td3", hidden=(16, 16), batch_size=32), 5, 2, seed=3) for _ in range(2)
    )
    single = []
    for i, b in enumerate(_batches(30)):
        single.append(every.update(b, want_metrics=True))
        m = tenth.update(b, want_metrics=(i + 1) % 10 == 0)
        if m is None:
            continue
        window = single[-10:]
        for c in ("q1", "q2"):
            lo = min(float(s[f"{c}_min"]) for s in window)
            hi = max(float(s[f"{c}_max"]) for s in window)
            mean = np.mean([float(s[f"{c}_mean"]) for s in window])
            assert float(m[f"{c}_min"]) == lo and float(m[f"{c}_max"]) == hi
            assert float(m[f"{c}_mean"]) == pytest.approx(mean, rel=1e-6)
            assert float(m[f"{c}_max"]) >= max(float(s[f"{c}_max"]) for s in window)
    for a, b in zip(every.critic.parameters(), tenth.critic.parameters()):
        assert torch.equal(a, b)


def test_q_window_survives_a_state_dict_round_trip_mid_window():
    a = TD3(preset("btd3", hidden=(16, 16), batch_size=32), 5, 2, seed=1)
    batches = _batches(10, seed=2)
    for b in batches[:4]:
        a.update(b)
    b_ = TD3(preset("btd3", hidden=(16, 16), batch_size=32), 5, 2, seed=9)
    b_.load_state_dict(a.state_dict())
    for b in batches[4:9]:
        a.update(b)
        b_.update(b)
    ma, mb = a.update(batches[9], want_metrics=True), b_.update(batches[9], want_metrics=True)
    assert {k: float(v) for k, v in ma.items()} == {k: float(v) for k, v in mb.items()}


def _cell_metrics(pre_q, onl_q):
    rows = []
    for step, (lo, hi) in pre_q:
        rows += [("pretrain", step, 0, "q1_min", lo), ("pretrain", step, 0, "q2_max", hi)]
    for step, (lo, hi) in onl_q:
        rows += [
            ("online", 1000 + step, step, "q1_min", lo),
            ("online", 1000 + step, step, "q2_max", hi),
        ]
    return pd.DataFrame(rows, columns=["phase", "grad_step", "env_step", "metric", "value"])


def _cell(status="done", q_range=(0.0, 1.0)):
    return pd.Series({"status": status, "q_range": q_range})


def test_critic_rules_on_hand_made_traces():
    # pretraining of 1000 updates: only the last 10% (steps 901-1000) count for the rule.
    early_bad = [(100, (-5.0, 9.0)), (900, (0.0, 1.0)), (1000, (-0.2, 1.4))]
    r = critic_rules(_cell(), _cell_metrics(early_bad, [(10, (-0.9, 1.9))]))
    assert r["not_pretrained"] == "no" and r["pretrain_tail_q_max"] == 1.4
    assert r["unstable_online"] == "no" and r["online_q_min"] == -0.9
    late_bad = [(100, (0.0, 1.0)), (950, (-0.6, 1.0)), (1000, (0.0, 1.0))]
    r = critic_rules(_cell(), _cell_metrics(late_bad, [(10, (0.0, 1.0)), (20, (0.0, 2.1))]))
    assert r["not_pretrained"] == "yes" and r["unstable_online"] == "yes"
    # diverged while pretraining (no online rows): could not be pretrained, online not read.
    r = critic_rules(_cell("diverged"), _cell_metrics([(1000, (0.0, 1.0))], []))
    assert r["not_pretrained"] == "yes" and r["unstable_online"] == ""
    # diverged online: pretrained fine, unstable online.
    r = critic_rules(_cell("diverged"), _cell_metrics([(1000, (0.0, 1.0))], [(10, (0.0, 1.0))]))
    assert r["not_pretrained"] == "no" and r["unstable_online"] == "yes"
    # no interval known: nothing read.
    r = critic_rules(_cell(q_range=None), _cell_metrics(late_bad, [(10, (0.0, 5.0))]))
    assert r["not_pretrained"] == "" and r["unstable_online"] == ""
    # still pretraining (a partial report): no verdict on a tail that does not exist yet; the
    # same trace read once the cell stopped there.
    for status, verdict in [("running", ""), ("interrupted", ""), ("budget_exceeded", "yes")]:
        r = critic_rules(_cell(status), _cell_metrics(late_bad, []))
        assert r["not_pretrained"] == verdict and r["pretrain_tail_q_min"] == -0.6
    # a learner that pretrains no critic (IBRL: its BC actor alone): no pretraining verdict.
    bc_only = _cell_metrics([], [(10, (0.0, 2.1))])
    bc_only.loc[len(bc_only)] = ("pretrain", 1000, 0, "bc_loss", 0.5)
    r = critic_rules(_cell(), bc_only)
    assert r["not_pretrained"] == "" and r["unstable_online"] == "yes"
