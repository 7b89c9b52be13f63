"""SAC's maths on hand-computed numbers, and what every peer learner (sac, cql, calql) owes the
harness: seeds, exact resumes, bounded targets, the Q window and the random-pair diagnostics."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch

import algorithms.sac as sac_module
from algorithms.agent import Batch
from algorithms.registry import LEARNERS
from algorithms.sac import (
    SAC,
    SACConfig,
    sac_actor_loss,
    soft_td_target,
    soft_value,
    squashed_gaussian,
    tanh_log_det,
    temperature_loss,
)

T = lambda *x: torch.tensor(x, dtype=torch.float32)  # noqa: E731
PEERS = ["sac", "cql", "calql"]
BOX = (np.full(3, -2.0), np.full(3, 2.0), np.full(2, -1.0), np.full(2, 1.0))


def test_tanh_log_det_on_hand_numbers():
    # log(1 - tanh(1)^2) = -2 log cosh(1) = -0.8675617, twice; 0 at u = 0
    torch.testing.assert_close(tanh_log_det(T(0.0, 1.0, -1.0)), torch.tensor(-1.7351233))
    # u = 20: tanh(u) is 1 in float32, yet 2 (log 2 - 20 - softplus(-40)) = -38.613706 stays finite
    torch.testing.assert_close(tanh_log_det(T(20.0)), torch.tensor(-38.613706))


def test_squashed_gaussian_on_hand_numbers():
    # dim 1: u = 0 + 1 * 1 = 1: log N = -0.5 - 0.9189385 = -1.4189385; + 0.8675617 = -0.5513769
    # dim 2: u = 0.5 + 2 * -0.25 = 0: log N = -0.03125 - log 2 - 0.9189385 = -1.6433357, no
    # correction at u = 0
    a, log_pi = squashed_gaussian(T(0.0, 0.5), T(0.0, math.log(2.0)), T(1.0, -0.25))
    torch.testing.assert_close(a, T(0.7615942, 0.0))
    torch.testing.assert_close(log_pi, torch.tensor(-0.5513769 - 1.6433357))


def test_squashed_gaussian_matches_torch_distributions():
    from torch.distributions import Normal, TanhTransform, TransformedDistribution

    g = torch.Generator().manual_seed(0)
    mean, log_std, eps = (torch.randn(50, 3, generator=g, dtype=torch.float64) for _ in range(3))
    log_std = 0.3 * log_std  # |u| < 6 or so: float64's atanh(tanh(u)) gives u back
    a, log_pi = squashed_gaussian(mean, log_std, eps)
    dist = TransformedDistribution(Normal(mean, log_std.exp()), TanhTransform())
    torch.testing.assert_close(a, torch.tanh(mean + log_std.exp() * eps))
    torch.testing.assert_close(log_pi, dist.log_prob(a).sum(-1))


def test_temperature_loss_and_its_direction():
    log_alpha = torch.tensor(0.5, requires_grad=True)
    # log pi + target = (-1, -5), mean -3: loss = -0.5 * -3 = 1.5
    loss = temperature_loss(log_alpha, T(1.0, -3.0), target_entropy=-2.0)
    torch.testing.assert_close(loss, torch.tensor(1.5))
    loss.backward()  # entropy -log pi = 1 above the target -2: descent lowers alpha
    assert log_alpha.grad is not None and log_alpha.grad.item() == pytest.approx(3.0)
    log_alpha.grad = None
    temperature_loss(log_alpha, T(3.0, 3.0), target_entropy=-2.0).backward()  # entropy -3 < -2
    assert log_alpha.grad.item() == pytest.approx(-1.0)  # descent raises alpha


def test_soft_value_is_min_over_critics_minus_entropy():
    # min = (0.8, 0.5); - 0.5 * (-1, 2) = (1.3, -0.5)
    q_targ = torch.tensor([[1.0, 0.5], [0.8, 2.0]])
    torch.testing.assert_close(soft_value(q_targ, T(-1.0, 2.0), 0.5), T(1.3, -0.5))


def test_soft_td_target_with_and_without_bounds():
    rew, done, v = T(0.0, 1.0, 0.5), T(0.0, 1.0, 0.0), T(1.3, -0.5, -2.0)
    y, raw = soft_td_target(rew, done, v, gamma=0.9)
    # 0.9 * 1.3 = 1.17 ; terminal: 1 ; 0.5 + 0.9 * -2 = -1.3
    torch.testing.assert_close(raw, T(1.17, 1.0, -1.3))
    torch.testing.assert_close(y, raw)
    y, raw = soft_td_target(rew, done, v, gamma=0.9, bounds=(0.0, 1.0))
    torch.testing.assert_close(raw, T(1.17, 1.0, -1.3))
    torch.testing.assert_close(y, T(1.0, 1.0, 0.0))


def test_sac_actor_loss():
    # min over critics = (0, 2); alpha log pi = (-0.5, 0.5); mean(-0.5, -1.5) = -1
    q_pi = torch.tensor([[1.0, 2.0], [0.0, 3.0]])
    torch.testing.assert_close(sac_actor_loss(q_pi, T(-1.0, 1.0), 0.5), torch.tensor(-1.0))


def test_the_bound_is_tagged_where_btd3_applies_it():
    src = (Path(__file__).resolve().parents[1] / "algorithms" / "sac.py").read_text()
    code = [ln.split("#")[0].strip() for ln in src.splitlines() if "# bound:" in ln]
    assert code == [
        "target_bounds: tuple[float, float] | None = None",
        "return td_target(rew, done, v_next, v_next, gamma, bounds)",
        "y, y_raw = soft_td_target(rew, done, v, cfg.gamma, bounds)",
    ]


# ---------------------------------------------------------------------------------------------
# Every peer learner.
# ---------------------------------------------------------------------------------------------
def make(name: str, seed: int = 3, **overrides):
    spec = LEARNERS[name]
    small = {"hidden": (16, 16), "batch_size": 64}
    if name != "sac":
        small["n_actions"] = 3
    cfg = spec.config(**{**spec.preset, **small, **overrides})
    return spec.make(cfg, 3, 2, None, None, BOX, seed=seed)


def batch(n=64, seed=0, rew=None):
    g = torch.Generator().manual_seed(seed)
    r = (torch.rand(n, generator=g) > 0.8).float() if rew is None else rew
    return Batch(
        torch.randn(n, 3, generator=g),
        torch.rand(n, 2, generator=g) * 2 - 1,
        r,
        torch.randn(n, 3, generator=g),
        (torch.rand(n, generator=g) > 0.8).float(),
        torch.rand(n, generator=g),
    )


def params(agent) -> list[torch.Tensor]:
    nets = [agent.actor, agent.critic, agent.critic_targ]
    weights = [p for net in nets for p in net.parameters()] + [agent.log_alpha]
    return [p.detach().clone() for p in weights]


def same(ma: dict, mb: dict) -> bool:
    return ma.keys() == mb.keys() and all(torch.equal(ma[k], mb[k]) for k in ma)


def test_the_peers_are_registered():
    assert {"sac", "cql", "calql"} <= set(LEARNERS)
    assert LEARNERS["sac"].config is SACConfig and LEARNERS["sac"].make is SAC


@pytest.mark.parametrize("name", PEERS)
def test_same_seed_same_parameters_after_updates(name):
    a, b, c = make(name), make(name), make(name, seed=4)
    for i in range(4):
        a.update(batch(seed=i))
        b.update(batch(seed=i))
        c.update(batch(seed=i))
    assert all(torch.equal(x, y) for x, y in zip(params(a), params(b)))
    assert not all(torch.equal(x, y) for x, y in zip(params(a), params(c)))


@pytest.mark.parametrize("name", PEERS)
def test_state_dict_round_trip_gives_identical_next_updates(name):
    a = make(name)
    for i in range(3):
        a.update(batch(seed=i), want_metrics=i == 1)
    a.update(batch(seed=3))  # the Q window holds one update at the checkpoint
    c = make(name, seed=99)
    c.load_state_dict(a.state_dict())
    for i in range(4, 8):
        assert same(a.update(batch(seed=i), True), c.update(batch(seed=i), True)), name
    assert all(torch.equal(x, y) for x, y in zip(params(a), params(c)))
    obs = np.zeros(3, np.float32)
    np.testing.assert_array_equal(a.act(obs, explore=True), c.act(obs, explore=True))
    assert same(a.diagnostics(), c.diagnostics())


@pytest.mark.parametrize("name", PEERS)
def test_state_dict_loads_with_weights_only(tmp_path, name):
    from harness.checkpoint import load_checkpoint, save_checkpoint

    a = make(name)
    a.update(batch())
    save_checkpoint(tmp_path / "c.pt", {"agent": a.state_dict()})
    c = make(name, seed=1)
    c.load_state_dict(load_checkpoint(tmp_path / "c.pt")["agent"])
    assert same(a.update(batch(seed=1), True), c.update(batch(seed=1), True))


@pytest.mark.parametrize("name", PEERS)
def test_target_bounds_keep_every_target_inside(name, monkeypatch):
    """Rewards of +-5 push raw targets far outside [0, 1]: the metrics see them before the clip,
    the loss only after it."""
    seen = []
    real = sac_module.soft_td_target
    spy = lambda *a, **k: seen.append(real(*a, **k)) or seen[-1]  # noqa: E731
    monkeypatch.setattr(sac_module, "soft_td_target", spy)
    rew = torch.where(torch.arange(64) % 2 == 0, 5.0, -5.0)
    m = make(name, target_bounds=(0.0, 1.0)).update(batch(rew=rew), want_metrics=True)
    y, y_raw = seen[-1]
    assert m["target_clip_frac"].item() > 0.9
    assert m["target_min"].item() == y_raw.min().item() < 0.0
    assert m["target_max"].item() == y_raw.max().item() > 1.0
    assert y.min().item() >= 0.0 and y.max().item() <= 1.0
    m = make(name).update(batch(rew=rew), want_metrics=True)
    assert m["target_clip_frac"].item() == 0.0 and m["target_max"].item() > 1.0


@pytest.mark.parametrize("name", PEERS)
def test_target_critics_stay_out_of_autograd_after_updates(name):
    """The polyak step once left every target parameter with an autograd node chained onto the
    last one, a little more memory at every update."""
    a = make(name)
    for i in range(3):
        a.update(batch(seed=i))
    targets = list(a.critic_targ.parameters())
    assert targets and all(p.grad_fn is None and not p.requires_grad for p in targets)


@pytest.mark.parametrize("name", PEERS)
def test_q_window_spans_every_update_since_the_last_log(name):
    a = make(name)
    keys = {f"q{i}_{s}" for i in (1, 2) for s in ("min", "max", "mean")}
    for i in range(3):
        a.update(batch(seed=i))
    assert a.q_window.count == 3
    m = a.update(batch(seed=3), want_metrics=True)
    assert keys | {"critic_loss", "actor_loss", "alpha", "entropy", "target_clip_frac"} <= set(m)
    assert m["q1_min"] <= m["q1_mean"] <= m["q1_max"] and a.q_window.count == 0
    assert all(v.dim() == 0 for v in m.values())


@pytest.mark.parametrize("name", PEERS)
def test_diagnostics_are_random_box_pairs_on_their_own_rng(name):
    a, b = make(name), make(name)
    d = a.diagnostics()
    assert set(d) == {f"rand_q{i}_{s}" for i in (1, 2) for s in ("min", "max", "mean")}
    assert not same(d, a.diagnostics())  # fresh pairs each call
    assert same(a.update(batch(), True), b.update(batch(), True))  # measuring changed nothing


@pytest.mark.parametrize("name", PEERS)
def test_deterministic_act_is_tanh_of_the_mean(name):
    a = make(name)
    obs = np.array([0.3, -1.0, 2.0], np.float32)
    mean, _ = a.actor(torch.as_tensor(obs).unsqueeze(0))
    want = torch.tanh(mean)[0].detach().numpy()
    np.testing.assert_allclose(a.act(obs, explore=False), want, rtol=1e-6)
    noisy = np.stack([a.act(obs, explore=True) for _ in range(20)])
    assert noisy.std(0).min() > 1e-3 and np.abs(noisy).max() <= 1.0


def test_sac_finds_the_best_action_of_a_bandit():
    """A one-step task (terminal at once), reward 1 - (a - 0.5)^2 per dimension: the policy's
    mean action heads for 0.5 (a check that actor, critic and temperature pull together)."""
    a = SAC(SACConfig(hidden=(32, 32), batch_size=128, pi_lr=3e-3, q_lr=3e-3), 3, 2, seed=0)
    g = torch.Generator().manual_seed(0)
    for _ in range(400):
        obs, act = torch.randn(128, 3, generator=g), torch.rand(128, 2, generator=g) * 2 - 1
        rew = (1 - (act - 0.5) ** 2).sum(-1)
        a.update(Batch(obs, act, rew, obs, torch.ones(128)))
    states = np.random.default_rng(0).standard_normal((20, 3))
    acts = np.stack([a.act(s, explore=False) for s in states])
    np.testing.assert_allclose(acts.mean(0), [0.5, 0.5], atol=0.15)
