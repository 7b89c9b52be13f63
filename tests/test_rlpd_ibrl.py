"""RLPD (an sac.py preset) and IBRL (algorithms/ibrl.py), and the options they brought: the critic
ensemble with LayerNorm, the target's random pair, actor dropout, fractional updates per step.
Hand numbers where the maths is new; exact resume and the thesis' bound on both."""

import math

import numpy as np
import pytest
import torch
from torch.nn import functional as F

import algorithms.ibrl as ibrl_module
import algorithms.sac as sac_module
import algorithms.td3 as td3_module
from algorithms.agent import Batch
from algorithms.critics import CriticEnsemble, target_pair
from algorithms.ibrl import IBRL, IBRLConfig, takes_reference
from algorithms.registry import LEARNERS
from algorithms.sac import SAC
from algorithms.sac import preset as sac_preset
from harness.errors import HarnessError
from harness.train.cell_config import TrainConfig, resolve_updates_per_step
from harness.train.update_schedule import block_updates, due_updates

T = lambda *x: torch.tensor(x, dtype=torch.float32)  # noqa: E731
OBS, ACT = 5, 2


def batch(seed=0, n=16, rew=None):
    g = torch.Generator().manual_seed(seed)
    r = (torch.rand(n, generator=g) > 0.7).float() if rew is None else rew
    return Batch(
        torch.randn(n, OBS, generator=g),
        torch.rand(n, ACT, generator=g) * 2 - 1,
        r,
        torch.randn(n, OBS, generator=g),
        (torch.rand(n, generator=g) > 0.8).float(),
    )


def small_rlpd(**kw):
    cfg = sac_preset("rlpd", hidden=(16, 16), batch_size=16, n_critics=4, policy_delay=2, **kw)
    return SAC(cfg, OBS, ACT, seed=1)


def small_ibrl(**kw):
    cfg = IBRLConfig(hidden=(16, 16), bc_hidden=(16, 16), batch_size=16, n_critics=3, **kw)
    return IBRL(cfg, OBS, ACT, seed=1)


# -- the ensemble ---------------------------------------------------------------------------------
def test_the_target_pair_is_none_for_a_twin_and_two_distinct_members_otherwise():
    g = torch.Generator().manual_seed(0)
    state = g.get_state()
    assert target_pair(2, g) is None
    assert torch.equal(g.get_state(), state)  # a twin draws nothing: its RNG streams stay
    pairs = {tuple(target_pair(5, g).tolist()) for _ in range(200)}
    assert all(len(set(p)) == 2 and set(p) <= set(range(5)) for p in pairs)
    assert len({frozenset(p) for p in pairs}) == 10  # every pair of 5 turns up


def test_layer_norm_critics_match_per_critic_layer_norm_and_members_select_rows():
    torch.manual_seed(0)
    ens = CriticEnsemble(OBS + ACT, (8, 8), n=3, layer_norm=True)
    with torch.no_grad():
        for g, b in zip(ens.ln_gains, ens.ln_biases):
            g.uniform_(0.5, 1.5)
            b.uniform_(-0.5, 0.5)
    obs, act = torch.randn(4, OBS), torch.rand(4, ACT)
    out = ens(obs, act)
    for k in range(3):  # critic k by hand: Linear -> LayerNorm(own gain, bias) -> ReLU
        x = torch.cat([obs, act], -1)
        for i, (w, b) in enumerate(zip(ens.weights, ens.biases)):
            x = x @ w[k] + b[k]
            if i < 2:
                g, c = ens.ln_gains[i][k, 0], ens.ln_biases[i][k, 0]
                x = torch.relu(F.layer_norm(x, (x.shape[-1],), g, c))
        torch.testing.assert_close(out[k], x.squeeze(-1))
    torch.testing.assert_close(ens.q1(obs, act), out[0])
    torch.testing.assert_close(ens(obs, act, torch.tensor([2, 0])), out[[2, 0]])


def _constant_critics(critic, values):
    """Critic i outputs values[i] everywhere: a zero last layer with bias values[i]."""
    with torch.no_grad():
        critic.weights[-1].zero_()
        critic.biases[-1].copy_(torch.tensor(values).view(-1, 1, 1))


def test_rlpd_target_is_the_min_over_its_drawn_pair_on_hand_numbers(monkeypatch):
    """Q'_i = (0.5, 0.2, 0.9, 0.4); no entropy in the target (backup_entropy False); r = 0,
    d = 0, gamma 0.99: y = 0.99 min(Q'_pair) for the pair the update drew."""
    agent = small_rlpd()
    _constant_critics(agent.critic_targ, [0.5, 0.2, 0.9, 0.4])
    drawn = []

    def spy(n, gen):
        drawn.append(target_pair(n, gen))
        return drawn[-1]

    monkeypatch.setattr(sac_module, "target_pair", spy)
    for seed in range(6):
        _constant_critics(agent.critic_targ, [0.5, 0.2, 0.9, 0.4])  # again: Polyak moved them
        b = batch(seed, rew=torch.zeros(16))
        b = b._replace(done=torch.zeros(16))
        m = agent.update(b, want_metrics=True)
        want = 0.99 * min([0.5, 0.2, 0.9, 0.4][i] for i in drawn[-1].tolist())
        assert m["target_min"].item() == pytest.approx(want) == m["target_max"].item()
    assert len({tuple(sorted(p.tolist())) for p in drawn}) > 1  # a fresh pair per update


def test_rlpd_actor_maximises_the_ensemble_mean_and_steps_every_policy_delay_updates():
    """sac_actor_loss on hand numbers with reduce mean; the actor moves only on every 2nd update."""
    q_pi = T(1.0, 3.0, 2.0, 0.0).view(4, 1).expand(4, 2)
    loss = sac_module.sac_actor_loss(q_pi, T(-1.0, 1.0), 0.5, reduce="mean")
    assert loss.item() == pytest.approx(((0.5 * -1 - 1.5) + (0.5 * 1 - 1.5)) / 2)
    agent = small_rlpd()
    before = [p.clone() for p in agent.actor.parameters()]
    agent.update(batch(0))
    assert all(torch.equal(a, b) for a, b in zip(before, agent.actor.parameters()))
    agent.update(batch(1))
    assert not all(torch.equal(a, b) for a, b in zip(before, agent.actor.parameters()))
    assert agent.target_entropy == -0.5 * ACT and agent.demo_fraction == 0.5


def test_rlpd_learns_on_its_authors_shifted_reward_and_reports_the_tasks_values(
    monkeypatch, critics_in_units
):
    """RLPD's code learns on r - 1 (train_finetuning.py's rewards -= 1 on AntMaze's 0/1 reward):
    on lift's 0/1 reward, terminal on success, Q' = 100 Q - 100. Two learners whose critics agree
    up to that map see the same targets and report the same Q; a fresh one starts optimistic."""
    rlpd, sac = sac_preset("rlpd"), sac_preset("sac")
    assert rlpd.reward_units is None and rlpd.for_task((0.0, 1.0, True)).reward_units == (1, -1)
    assert rlpd.for_task(None).reward_units == (1.0, 0.0)  # another reward: the task's own
    assert sac.for_task((0.0, 1.0, True)).reward_units == (1.0, 0.0)  # SAC: as the task gives it
    assert sac_module.value_units(1.0, -1.0, 0.99) == pytest.approx((100.0, -100.0))
    soft = sac_preset("rlpd", backup_entropy=True)  # a soft value is not Q' = A Q + B
    assert soft.for_task(None).reward_units == (1.0, 0.0)  # fine where the units are the task's
    with pytest.raises(ValueError, match=r"binary_reward_units \[1.0, -1.0\] need backup_entropy"):
        soft.for_task((0.0, 1.0, True))
    seen, real = [], sac_module.soft_td_target

    def keep_targets(*args, **kw):  # (y, y before clipping) of each update
        seen.append(real(*args, **kw))
        return seen[-1]

    monkeypatch.setattr(sac_module, "soft_td_target", keep_targets)
    done = (torch.rand(16, generator=torch.Generator().manual_seed(3)) > 0.6).float()
    b = batch(0, rew=done)._replace(done=done)  # the reward is 1 exactly where the episode ends
    plain = small_rlpd(target_bounds=(0.0, 1.0))
    shifted = critics_in_units(small_rlpd(target_bounds=(0.0, 1.0), reward_units=(1.0, -1.0)))
    a, bias = shifted.q_affine
    assert shifted.target_bounds == pytest.approx((-100.0, 0.0))  # [0, 1] in the critic's units
    obs, act = b.obs.numpy(), b.act.numpy()
    np.testing.assert_allclose(shifted.q_value(obs, act), plain.q_value(obs, act), atol=1e-5)
    rand = plain.diagnostics(), shifted.diagnostics()
    for k in ("rand_q1_max", "rand_q2_min", "rand_q2_mean"):
        torch.testing.assert_close(rand[1][k], rand[0][k], atol=1e-5, rtol=0)
    m_plain, m_shifted = plain.update(b, True), shifted.update(b, True)
    (y, y_raw), (y_s, y_raw_s) = seen
    torch.testing.assert_close(y_raw_s, a * y_raw + bias, atol=1e-4, rtol=1e-5)
    torch.testing.assert_close(y_s, a * y + bias, atol=1e-4, rtol=1e-5)
    for k in ("q1_min", "q1_mean", "q2_max", "target_min", "target_max", "target_clip_frac"):
        torch.testing.assert_close(m_shifted[k], m_plain[k], atol=1e-5, rtol=1e-5)
    fresh = small_rlpd(reward_units=(1.0, -1.0)).q_value(obs, act)  # Q' near 0 at the start
    assert np.abs(fresh - 1.0).max() < 0.05, fresh  # is Q near 1 in the task's: optimistic


# -- IBRL -----------------------------------------------------------------------------------------
def test_the_critics_pick_on_hand_numbers():
    q_rl, q_bc = T(1.0, 2.0, 3.0), T(2.0, 2.0, 1.0)
    assert takes_reference(q_rl, q_bc).tolist() == [True, False, False]  # a tie keeps pi
    # softmax(10 [q_rl, q_bc])_mu = sigmoid(10 (q_bc - q_rl)) = (0.99995, 0.5, 2e-9)
    u = T(0.9, 0.4, 1e-3)
    assert takes_reference(q_rl, q_bc, 10.0, u).tolist() == [True, True, False]
    assert takes_reference(q_rl, q_bc, 10.0, T(0.99999, 0.6, 0.0)).tolist() == [False, False, True]


def test_ibrl_acts_with_mu_before_its_first_update_then_with_the_critics_pick(monkeypatch):
    agent = small_ibrl(choice="greedy")
    obs = np.linspace(-1, 1, OBS)
    mu = agent.reference.act(obs, explore=False)
    np.testing.assert_array_equal(agent.act(obs, explore=True), mu)
    agent.update(batch(0))
    pi = td3_module.TD3.act(agent, obs, explore=False)
    for q_rl, q_bc, want in ((0.0, 1.0, mu), (1.0, 0.0, pi)):
        picked = lambda *a, q_rl=q_rl, q_bc=q_bc: (T(q_rl), T(q_bc))  # noqa: E731
        monkeypatch.setattr(agent, "_q_pair_min", picked)
        np.testing.assert_allclose(agent.act(obs, explore=False), want, rtol=0, atol=1e-6)


def test_ibrl_target_bootstraps_from_the_picked_action(monkeypatch):
    """Rows where Q'(s', mu) > Q'(s', pi') take mu(s') as a', the rest TD3's smoothed pi'(s')."""
    agent = small_ibrl(choice="greedy")
    next_obs = torch.randn(6, OBS)
    mu_rows = torch.tensor([True, False, True, False, False, True])
    monkeypatch.setattr(
        agent, "_q_pair_min", lambda *a: (torch.zeros(6), torch.where(mu_rows, 1.0, -1.0))
    )
    a = agent._next_action(next_obs)
    mu = agent.reference.policy(next_obs)
    torch.testing.assert_close(a[mu_rows], mu[mu_rows])
    assert not torch.isclose(a[~mu_rows], mu[~mu_rows]).all()
    assert agent._bootstrap_bc.item() == pytest.approx(0.5)


def test_ibrl_pretraining_trains_mu_alone():
    agent = small_ibrl()
    rl = [p.clone() for p in (*agent.actor.parameters(), *agent.critic.parameters())]
    mu = [p.clone() for p in agent.reference.actor.parameters()]
    m = agent.pretrain_update(batch(0), want_metrics=True)
    assert set(m) == {"bc_loss"} and agent.updates == 0
    assert all(
        torch.equal(a, b)
        for a, b in zip(rl, (*agent.actor.parameters(), *agent.critic.parameters()))
    )
    assert not all(torch.equal(a, b) for a, b in zip(mu, agent.reference.actor.parameters()))


def test_actor_dropout_acts_without_dropout_and_trains_with_it():
    agent = small_ibrl(actor_dropout=0.5)
    o = torch.randn(64, OBS)
    with torch.no_grad():
        assert torch.equal(agent._policy(o), agent._policy(o))  # acting: no dropout
        assert agent.actor.training and not torch.equal(agent.actor(o), agent.actor(o))


# -- both: the bound and exact resume -------------------------------------------------------------
@pytest.mark.parametrize(
    "make,module,fn",
    [
        (small_rlpd, sac_module, "soft_td_target"),
        (small_ibrl, td3_module, "td_target"),
    ],
)
def test_target_bounds_keep_every_target_inside(monkeypatch, make, module, fn):
    agent = make(target_bounds=(0.0, 1.0))
    _constant_critics(agent.critic_targ, [3.0] * agent.cfg.n_critics)  # y = r + 0.99 * 3 > 1
    seen, real = [], getattr(module, fn)

    def spy(*args, **kw):
        y, raw = real(*args, **kw)
        seen.append((y, raw))
        return y, raw

    monkeypatch.setattr(module, fn, spy)
    for seed in range(3):
        _constant_critics(agent.critic_targ, [3.0] * agent.cfg.n_critics)
        m = agent.update(batch(seed), want_metrics=True)
    assert all(y.min() >= 0 and y.max() <= 1 for y, _ in seen)
    assert max(raw.max().item() for _, raw in seen) > 2.9 and m["target_clip_frac"].item() > 0.5


@pytest.mark.parametrize("make", [small_rlpd, small_ibrl])
def test_a_state_dict_round_trip_mid_run_continues_exactly(make):
    """Two learners on identical batches; one goes through state_dict into a fresh learner at
    update 5 (mid policy_delay window, after acting). torch's global RNG (IBRL's dropout) is
    checkpointed by the harness: both continue from the same global state."""
    a = make()
    for i in range(5):
        a.update(batch(i))
        a.act(np.ones(OBS), explore=True)
    b = make()
    b.load_state_dict(a.state_dict())
    out = []
    for agent in (a, b):
        torch.manual_seed(7)
        ms = [agent.update(batch(i), want_metrics=True) for i in range(5, 9)]
        acts = [agent.act(np.ones(OBS), explore=True) for _ in range(3)]
        out.append((ms, acts))
    (ma, aa), (mb, ab) = out
    for x, y in zip(ma, mb):
        assert x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)
    np.testing.assert_array_equal(np.array(aa), np.array(ab))


# -- the loop's options ---------------------------------------------------------------------------
def test_fractional_updates_per_step_spread_floor_n_u_over_n_steps():
    assert [due_updates(n, 2.5) for n in range(1, 7)] == [2, 3, 2, 3, 2, 3]
    assert [due_updates(n, 1) for n in range(1, 4)] == [1, 1, 1]
    assert [due_updates(n, 0.5) for n in range(1, 5)] == [0, 1, 0, 1]
    assert [due_updates(n, 20) for n in (1, 7)] == [20, 20]
    for u in (0.1, 0.3, 2.5, 0.7):
        assert sum(due_updates(n, u) for n in range(1, 101)) == math.floor(100 * u + 1e-9)


def test_a_block_of_update_every_steps_runs_the_updates_due_over_it_at_its_end():
    assert block_updates(50, 1, 50, 0) == 50  # Spinning Up: 50 updates every 50 steps
    assert block_updates(100, 1, 50, 0) == 50
    assert block_updates(50, 1, 50, 30) == 20  # only the steps past update_after
    assert block_updates(4, 2.5, 4, 0) == 10 and block_updates(6, 2.5, 3, 0) == 8  # 3 + 2 + 3
    assert block_updates(1, 20, 1, 0) == 20
    for u, every in ((1, 7), (2.5, 3), (0.3, 10)):  # a block schedule's total at a block end
        total = sum(block_updates(n, u, every, 5) for n in range(every, 211, every))
        assert total == sum(due_updates(n, u) for n in range(6, (210 // every) * every + 1))


def test_a_learner_declares_its_updates_per_step_and_the_cell_may_set_it_once():
    rlpd = LEARNERS["rlpd"]
    lc = TrainConfig(algorithm="rlpd").learner_config()
    assert resolve_updates_per_step(TrainConfig(algorithm="rlpd"), lc) == 20
    assert resolve_updates_per_step(TrainConfig(algorithm="ibrl"), IBRLConfig()) == 2.5
    assert resolve_updates_per_step(TrainConfig(algorithm="td3"), LEARNERS["td3"].config()) == 1
    cell = TrainConfig(algorithm="rlpd", updates_per_step=1)
    assert resolve_updates_per_step(cell, lc) == 1  # the cell's own wins over the default
    cheap = TrainConfig(algorithm="rlpd", learner={"updates_per_step": 1})
    assert resolve_updates_per_step(cheap, cheap.learner_config()) == 1  # rlpd[updates_per_step=1]
    both = TrainConfig(algorithm="rlpd", updates_per_step=2, learner={"updates_per_step": 1})
    with pytest.raises(HarnessError, match="updates_per_step is 2 for the cell but 1 in learner"):
        resolve_updates_per_step(both, both.learner_config())
    assert rlpd.preset["updates_per_step"] == 20


def test_ibrl_and_rlpd_are_small_config_deltas():
    """RLPD is a preset of sac.py; IBRL's class adds only the reference actor and the pick."""
    assert set(sac_module.PRESETS["rlpd"]) <= {f for f in sac_module.SACConfig.__dataclass_fields__}
    with open(ibrl_module.__file__) as fh:
        lines = [ln.strip() for ln in fh if "IBRL" + ":" in ln]
    assert [ln.split("  #")[0] for ln in lines] == [
        'choice: Literal["soft", "greedy"] = "soft"',
        "return q_bc > q_rl",
        "return u < torch.sigmoid(beta * (q_bc - q_rl))",
        "self.reference = mu",
        "m = self.reference.update(batch, want_metrics)",
        "pick = takes_reference(q_rl, q_bc, self.cfg.beta if soft else None, u)",
        "pick = takes_reference(q_rl, q_bc, self.cfg.beta if soft else None, u)",
        "return torch.where(pick[:, None], a_bc, a_rl)",
    ]
