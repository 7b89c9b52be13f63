"""CQL's and Cal-QL's maths on hand-computed numbers, and the learner's contract with the harness
(mc_return in the batch, the declared demo_fraction). The shared learner checks (seeds, resume,
bounds, Q window) are in tests/test_sac_math.py."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch

import algorithms.calql as calql_module
import algorithms.sac as sac_module
from algorithms.agent import Batch
from algorithms.calql import (
    CQL,
    PRESETS,
    CQLConfig,
    calibrate,
    cql_penalty,
    max_backup_value,
    preset,
)
from algorithms.returns import discounted_returns
from algorithms.sac import SAC, SACConfig, value_units

T = lambda *x: torch.tensor(x, dtype=torch.float32)  # noqa: E731


def test_max_backup_is_max_over_actions_of_min_over_critics():
    q_targ = torch.tensor([[[1.0, 5.0, 2.0]], [[3.0, 0.0, 2.5]]])  # (2 critics, 1 state, 3 a')
    torch.testing.assert_close(max_backup_value(q_targ), T(2.0))  # min = (1, 0, 2), max 2


def test_cql_penalty_on_a_tiny_case():
    """|A| = 1, one state, N = 1: scores (Q_rand - log 0.5, Q_cur - log pi, Q_next - log pi')."""
    q_data = torch.tensor([[0.5], [0.0]])
    q_rand, q_cur = torch.tensor([[[0.0]], [[1.0]]]), torch.tensor([[[1.0]], [[0.0]]])
    q_next = torch.zeros(2, 1, 1)
    log_pi_cur, log_pi_next = torch.zeros(1, 1), torch.zeros(1, 1)
    # critic 1: log(e^{log 2} + e^1 + e^0) - 0.5 = log(2 + e + 1) - 0.5 = 1.2436684
    # critic 2: log(e^{1 + log 2} + e^0 + e^0) - 0 = log(2e + 2) = 2.0064089
    out = cql_penalty(q_data, q_rand, q_cur, log_pi_cur, q_next, log_pi_next, act_dim=1)
    torch.testing.assert_close(out, T(1.2436684, 2.0064089))
    # importance weighting: only Q - log pi counts, so raising both by log 2 changes nothing
    up = math.log(2.0)
    out = cql_penalty(q_data, q_rand, q_cur, log_pi_cur, q_next + up, log_pi_next + up, act_dim=1)
    torch.testing.assert_close(out, T(1.2436684, 2.0064089))


def test_cql_penalty_averages_over_states():
    q_data = torch.zeros(2, 2)
    z = torch.zeros(2, 2, 1)
    zl = torch.zeros(2, 1)
    q_rand = torch.tensor([[[0.0], [math.log(3.0) - math.log(2.0)]]] * 2)  # |A| = 1: + log 2
    # state 1: log(2 + 1 + 1) = log 4; state 2: log(3 + 1 + 1) = log 5; mean per critic
    out = cql_penalty(q_data, q_rand, z, zl, z, zl, act_dim=1)
    torch.testing.assert_close(out, torch.full((2,), (math.log(4.0) + math.log(5.0)) / 2))


def test_calibration_floors_policy_q_at_the_mc_return():
    q_pi = torch.tensor([[[0.1, 0.9], [0.5, 1.2]], [[-1.0, 0.2], [0.9, 0.7]]])  # (2, B=2, N=2)
    mc = T(0.3, 0.8)
    want = torch.tensor([[[0.3, 0.9], [0.8, 1.2]], [[0.3, 0.3], [0.9, 0.8]]])
    torch.testing.assert_close(calibrate(q_pi, mc), want)


def test_presets_and_their_sources():
    assert PRESETS == {"cql": {}, "calql": {"calibrated": True}}
    c = preset("calql")
    assert (c.cql_alpha, c.n_actions, c.max_target_backup) == (1.0, 10, True)
    assert (c.pi_lr, c.q_lr, c.batch_size, c.polyak) == (1e-4, 3e-4, 256, 0.995)
    assert (c.demo_fraction, c.backup_entropy, c.orthogonal_init) == (0.5, False, True)
    assert c.log_std_offset == -1.0
    assert c.reward_units is None  # the harness fills it from the task (for_task)
    assert c.for_task((0.0, 1.0, True)).reward_units == (10.0, -5.0)  # run_antmaze.sh's
    assert c.for_task(None).reward_units == (1.0, 0.0)
    with pytest.raises(ValueError, match="0/1 reward"):
        preset("calql", reward_units=(10.0, -5.0)).for_task((-1.0, 0.0, False))
    with pytest.raises(ValueError, match="backup_entropy"):
        CQLConfig(reward_units=(10.0, -5.0), max_target_backup=False, backup_entropy=True)
    with pytest.raises(ValueError, match="worth less"):
        CQLConfig(reward_units=(10.0, 5.0))  # Adroit's units on a 0/1 reward: success < failure
    assert preset("cql") == CQLConfig() and not preset("cql").calibrated
    with pytest.raises(ValueError, match="max_target_backup takes no entropy"):
        CQLConfig(backup_entropy=True)
    soft = CQLConfig(max_target_backup=False, backup_entropy=True)  # allowed in the task's units
    assert soft.for_task(None).reward_units == (1.0, 0.0)
    with pytest.raises(ValueError, match="need backup_entropy false"):
        soft.for_task((0.0, 1.0, True))
    with pytest.raises(ValueError, match="demo_fraction"):
        CQLConfig(demo_fraction=1.5)


def _batch(n=64, seed=0, mc=None):
    g = torch.Generator().manual_seed(seed)
    return Batch(
        torch.randn(n, 3, generator=g),
        torch.rand(n, 2, generator=g) * 2 - 1,
        (torch.rand(n, generator=g) > 0.8).float(),
        torch.randn(n, 3, generator=g),
        (torch.rand(n, generator=g) > 0.8).float(),
        mc,
    )


def _cql(name="cql", seed=0, **kw):
    return CQL(preset(name, hidden=(16, 16), batch_size=64, n_actions=3, **kw), 3, 2, seed=seed)


def test_the_learners_declare_what_the_harness_must_feed_them():
    assert SAC(SACConfig(hidden=(8,)), 3, 2).demo_fraction is None
    assert not SAC(SACConfig(hidden=(8,)), 3, 2).needs_mc_return
    assert _cql().demo_fraction == 0.5 and not _cql().needs_mc_return
    assert _cql("calql").needs_mc_return and _cql("calql", demo_fraction=None).demo_fraction is None


def test_calql_refuses_a_batch_without_mc_return():
    with pytest.raises(ValueError, match="mc_return"):
        _cql("calql").update(_batch())
    _cql("cql").update(_batch())  # cql has no use for it


def test_the_floor_is_the_only_difference_between_cql_and_calql():
    """A floor far below every Q changes nothing; one above every Q raises the CQL term."""
    low, high = torch.full((64,), -100.0), torch.full((64,), 100.0)
    m_cql = _cql("cql").update(_batch(mc=low), True)
    m_low = _cql("calql").update(_batch(mc=low), True)
    assert m_low.pop("calql_floor_frac").item() == 0.0
    assert m_low.keys() == m_cql.keys() and all(torch.equal(m_low[k], m_cql[k]) for k in m_cql)
    m_high = _cql("calql").update(_batch(mc=high), True)
    assert m_high["calql_floor_frac"].item() == 1.0
    assert m_high["cql_loss"].item() > m_cql["cql_loss"].item() + 50


def test_the_batched_critic_pass_equals_one_pass_per_action_source():
    """The learner's one critic pass over (s, a_data) and 3N sampled actions gives the CQL term
    of three separate passes, each sampled action scored at its own state."""
    agent, b = _cql("calql"), _batch(mc=torch.rand(64))
    obs, next_obs = agent.normalize(b.obs), agent.normalize(b.next_obs)
    state = agent.gen.get_state()
    loss, q, extra = agent._critic_loss(obs, next_obs, b, torch.zeros(64))
    agent.gen.set_state(state)  # the same draws, in the learner's order
    n, a_dim = 3, 2

    def at_s(a):  # (2, B, N): Q(s_i, a_ij), one action index j at a time
        return torch.stack([agent.critic(obs, a[:, j]) for j in range(n)], dim=-1)

    with torch.no_grad():
        a_rand = 2 * torch.rand((64, n, a_dim), generator=agent.gen) - 1
        a_cur, lp_cur = agent.actor.sample(obs, agent._noise(64, n, a_dim))
        a_next, lp_next = agent.actor.sample(next_obs, agent._noise(64, n, a_dim))
        mc, q_data = b.mc_return, agent.critic(obs, b.act)
        q_cur, q_next = calibrate(at_s(a_cur), mc), calibrate(at_s(a_next), mc)
        want = cql_penalty(q_data, at_s(a_rand), q_cur, lp_cur, q_next, lp_next, a_dim)
    torch.testing.assert_close(extra["cql_loss"], want.sum())  # cql_alpha 1
    torch.testing.assert_close(q.detach(), q_data)


def test_cql_pushes_values_of_unseen_actions_below_sacs():
    """Data actions near 0.8 only, success at once (Q = 1 on the data): CQL's Q on random box
    pairs (actions anywhere in [-1, 1]) ends well below plain SAC's."""
    n = 64
    g = torch.Generator().manual_seed(0)
    obs = torch.rand(n, 3, generator=g)
    data = Batch(obs, 0.8 + 0.05 * torch.rand(n, 2, generator=g), torch.ones(n), obs, torch.ones(n))
    box = (np.zeros(3), np.ones(3), -np.ones(2), np.ones(2))
    rand_q = {}
    for name, agent in {
        "sac": SAC(SACConfig(hidden=(32, 32), batch_size=n), 3, 2, box=box, seed=0),
        "cql": CQL(
            preset("cql", hidden=(32, 32), batch_size=n, n_actions=4, pi_lr=3e-4),
            3,
            2,
            box=box,
            seed=0,
        ),
    }.items():
        for _ in range(150):
            agent.update(data)
        rand_q[name] = agent.diagnostics()["rand_q1_mean"].item()
    assert rand_q["cql"] < rand_q["sac"] - 0.3, rand_q


def test_each_methods_contribution_is_exactly_its_tagged_lines():
    """`grep "CQL:"` / `grep "CalQL:"` on calql.py print the two contributions and nothing else:
    every tag ends a code line, and the code so tagged is pinned here."""
    src = (Path(__file__).resolve().parents[1] / "algorithms" / "calql.py").read_text().splitlines()
    tags = ("CQL", "CalQL")
    tagged = {tag: [ln.split("#")[0].strip() for ln in src if f"{tag}:" in ln] for tag in tags}
    assert all(f"# {tag}:" in ln for tag in tagged for ln in src if f"{tag}:" in ln)
    assert tagged["CQL"] == [
        "cql_alpha: float = 1.0",
        "n_actions: int = 10",
        "return torch.min(q_targ[0], q_targ[1]).max(dim=-1).values",
        "scores = [q_rand - log_uniform, q_cur - log_pi_cur, q_next - log_pi_next]",
        "return (torch.logsumexp(torch.cat(scores, -1), -1) - q_data).mean(-1)",
        "a2, _ = self.actor.sample(next_obs, self._noise(b, n, self.act_dim))",
        "return max_backup_value(q.view(2, b, n))",
        "a_rand = 2 * u - 1",
        "a_cur, log_pi_cur = self.actor.sample(obs, self._noise(b, n, a_dim))",
        "a_next, log_pi_next = self.actor.sample(next_obs, self._noise(b, n, a_dim))",
        "penalty = cql_penalty(q, q_rand, q_cur, log_pi_cur, q_next, log_pi_next, a_dim)",
        "conservative = cfg.cql_alpha * penalty.sum()",
        "return ensemble_mse(q, y) + conservative, q, extra",
    ]
    assert tagged["CalQL"] == [
        "calibrated: bool = False",
        '"calql": {"calibrated": True},',
        "return torch.maximum(q_pi, mc_return.unsqueeze(-1))",
        "self.needs_mc_return = config.calibrated",
        "q_cur, q_next = calibrate(q_cur, mc), calibrate(q_next, mc)",
    ]


def test_value_units_on_hand_numbers():
    """r' = 10 r - 5 at gamma 0.99: B = -5 / 0.01 = -500, A = 10 - 5 + 500 = 505."""
    a, b = value_units(10.0, -5.0, 0.99)
    assert a == pytest.approx(505.0) and b == pytest.approx(-500.0)
    assert value_units(1.0, 0.0, 0.99) == (1.0, 0.0)
    # a success after 3 steps, in both units: -5 - 4.95 + 4.9005 = -5.0495 = 505 x 0.9801 - 500
    rew = done = np.array([0.0, 0.0, 1.0])
    g = discounted_returns(rew, done, 0.99)  # 0.9801, 0.99, 1
    g_units = discounted_returns(10 * rew - 5, done, 0.99)
    np.testing.assert_allclose(g_units, a * g + b, rtol=1e-6)
    np.testing.assert_allclose(g_units, [-500 + 505 * 0.9801, -500 + 505 * 0.99, 5.0], rtol=1e-6)
    # a failed trajectory (all 0): G = 0, and A 0 + B = -500, the authors' r_neg / (1 - gamma)
    assert a * 0.0 + b == pytest.approx(-5.0 / (1 - 0.99))
    # every TD target maps the same way where r = d (0/1 reward, terminal on success)
    v, rd = torch.tensor([0.3, 0.9, 0.5]), torch.tensor([0.0, 0.0, 1.0])
    y, _ = sac_module.soft_td_target(rd, rd, v, 0.99)
    y_units, _ = sac_module.soft_td_target(10 * rd - 5, rd, a * v + b, 0.99)
    torch.testing.assert_close(y_units, a * y + b)


def test_the_authors_reward_units_learn_the_same_values_and_report_the_tasks(
    monkeypatch, critics_in_units
):
    """Two calql learners whose critics agree up to Q' = 505 Q - 500, one learning from r, one
    from 10 r - 5 (on the 0/1 reward, terminal on success): their bounded targets, floors and
    reported Q agree in the task's units; the CQL term (in units of Q) does not."""
    seen, floors = [], []
    real, real_floor = sac_module.soft_td_target, calql_module.calibrate
    spy = lambda *x, **k: seen.append(real(*x, **k)) or seen[-1]  # noqa: E731
    monkeypatch.setattr(sac_module, "soft_td_target", spy)
    spy_floor = lambda q, mc: floors.append(mc) or real_floor(q, mc)  # noqa: E731
    monkeypatch.setattr(calql_module, "calibrate", spy_floor)
    g = torch.Generator().manual_seed(0)
    done = (torch.rand(64, generator=g) > 0.7).float()
    mc = torch.where(done > 0, 1.0, 0.99 ** torch.randint(1, 60, (64,), generator=g).float())
    b = _batch(mc=mc)._replace(rew=done, done=done)
    kw = {"target_bounds": (0.0, 1.0)}
    plain = _cql("calql", **kw)
    units = critics_in_units(_cql("calql", reward_units=(10.0, -5.0), **kw))
    a, bias = units.q_affine
    obs, act = b.obs.numpy(), b.act.numpy()
    np.testing.assert_allclose(units.q_value(obs, act), plain.q_value(obs, act), atol=1e-5)
    d_plain, d_units = plain.diagnostics(), units.diagnostics()
    for k in ("rand_q1_min", "rand_q1_max", "rand_q2_mean"):
        torch.testing.assert_close(d_units[k], d_plain[k], atol=1e-5, rtol=1e-5)
    m_plain, m_units = plain.update(b, True), units.update(b, True)
    (y, y_raw), (y_u, y_raw_u) = seen
    torch.testing.assert_close(y_raw_u, a * y_raw + bias, atol=2e-3, rtol=1e-5)
    torch.testing.assert_close(y_u, a * y + bias, atol=2e-3, rtol=1e-5)
    assert y_u.min() >= bias - 1e-3 and y_u.max() <= a + bias + 1e-3  # [0, 1] in the task's
    for k in ("q1_min", "q1_max", "q2_mean", "target_min", "target_max"):
        torch.testing.assert_close(m_units[k], m_plain[k], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(floors[2], a * floors[0] + bias)  # the floor: A G + B
    assert m_units["calql_floor_frac"] == m_plain["calql_floor_frac"]
    assert m_units["target_clip_frac"] == m_plain["target_clip_frac"]
    # the CQL term's share of the critic loss: 0.94 in the task's units, 0.006 in the authors'
    share = [m["cql_loss"].item() / m["critic_loss"].item() for m in (m_plain, m_units)]
    assert share[1] < share[0] / 20, share
