"""The thesis' maths on hand-computed numbers."""

import numpy as np
import pytest
import torch
from torch import nn

from algorithms.critics import CriticEnsemble, polyak_update
from algorithms.td3 import (
    PRESETS,
    TD3,
    TD3Config,
    actor_loss,
    critic_loss,
    preset,
    random_pair_target,
    sample_box,
    td_target,
)

T = lambda *x: torch.tensor(x, dtype=torch.float32)  # noqa: E731


def test_td_target_min_over_critics_and_terminal_masking():
    y, raw = td_target(T(0, 1, 0), T(0, 1, 0), T(0.5, 2.0, 1.5), T(0.7, 1.0, -0.2), gamma=0.9)
    # min = (0.5, 1.0, -0.2); r + 0.9 * (1 - d) * min = (0.45, 1.0, -0.18)
    torch.testing.assert_close(y, T(0.45, 1.0, -0.18))
    torch.testing.assert_close(raw, y)


def test_btd3_clips_target_at_both_ends():
    y, raw = td_target(
        T(0, 0, 1, 0),
        T(0, 0, 0, 0),
        T(2.0, -3.0, 0.5, 0.5),
        T(3.0, -1.0, 0.9, 0.6),
        gamma=0.9,
        bounds=(0.0, 1.0),
    )
    # raw: 0.9*2 = 1.8 ; 0.9*-3 = -2.7 ; 1 + 0.9*0.5 = 1.45 ; 0.45
    torch.testing.assert_close(raw, T(1.8, -2.7, 1.45, 0.45))
    torch.testing.assert_close(y, T(1.0, 0.0, 1.0, 0.45))


def test_random_pair_target_is_clipped_min_without_reward():
    torch.testing.assert_close(
        random_pair_target(T(-0.5, 0.3, 1.7), T(0.2, 0.1, 1.2), (0.0, 1.0)), T(0.0, 0.1, 1.0)
    )
    torch.testing.assert_close(random_pair_target(T(-0.5, 0.3), T(0.2, 0.1)), T(-0.5, 0.1))


def test_critic_loss_sums_critics_and_weights_random_term():
    q = torch.tensor([[1.0, 2.0], [0.0, 0.0]])
    y = T(0.0, 1.0)
    # critic 1: (1 + 1) / 2 = 1 ; critic 2: (0 + 1) / 2 = 0.5
    torch.testing.assert_close(critic_loss(q, y), torch.tensor(1.5))
    q_hat, y_hat = torch.tensor([[1.0], [3.0]]), T(0.0)
    # + 2 * (1 + 9) = 20
    torch.testing.assert_close(critic_loss(q, y, q_hat, y_hat, weight=2.0), torch.tensor(21.5))


def test_actor_loss_td3_and_td3bc():
    q_pi = T(1.0, 3.0)
    torch.testing.assert_close(actor_loss(q_pi), torch.tensor(-2.0))
    pi, a = torch.tensor([[0.5], [0.0]]), torch.tensor([[0.0], [1.0]])
    # lambda = 2.5 / mean|Q| = 1.25 ; -1.25 * 2 + mean((0.25, 1)) = -2.5 + 0.625
    torch.testing.assert_close(actor_loss(q_pi, pi, a, bc_alpha=2.5), torch.tensor(-1.875))


@pytest.mark.parametrize(
    "k, lo, hi",
    [
        (1.0, (0.0, -1.0), (2.0, 1.0)),
        (2.0, (-1.0, -2.0), (3.0, 2.0)),
        (0.5, (0.5, -0.5), (1.5, 0.5)),
    ],
)
def test_box_sampling_range_scales_about_the_centre(k, lo, hi):
    g = torch.Generator().manual_seed(0)
    x = sample_box(T(0.0, -1.0), T(2.0, 1.0), k, 20_000, g)
    assert (x.min(0).values >= T(*lo)).all() and (x.max(0).values <= T(*hi)).all()
    torch.testing.assert_close(x.min(0).values, T(*lo), atol=0.01 * k, rtol=0)
    torch.testing.assert_close(x.max(0).values, T(*hi), atol=0.01 * k, rtol=0)
    torch.testing.assert_close(x.mean(0), T(1.0, 0.0), atol=0.03 * k, rtol=0)


def test_polyak_update():
    targ, src = [torch.zeros(2)], [torch.ones(2)]
    polyak_update(targ, src, polyak=0.995)
    torch.testing.assert_close(targ[0], torch.full((2,), 0.005))


def test_polyak_update_records_no_graph_and_is_lerp_bit_for_bit():
    """A source that requires grad (an online parameter) leaves the target a plain tensor: the
    update once chained an autograd node onto every target at every call."""
    torch.manual_seed(0)
    src = [torch.randn(5, 4, requires_grad=True), torch.randn(4, requires_grad=True)]
    targ = [torch.randn(5, 4), torch.randn(4)]
    expected = [t.clone() for t in targ]
    for _ in range(3):
        polyak_update(targ, src, polyak=0.995)
        expected = [torch.lerp(e, s.detach(), 0.005) for e, s in zip(expected, src)]
    for t, e in zip(targ, expected):
        assert t.grad_fn is None and not t.requires_grad
        assert torch.equal(t, e)


@pytest.mark.parametrize("name", list(PRESETS))
def test_target_networks_stay_out_of_autograd_after_updates(name):
    box = (-np.ones(3), np.ones(3), -np.ones(2), np.ones(2))
    agent = TD3(preset(name, hidden=(8,), batch_size=64), 3, 2, box=box, seed=0)
    for i in range(4):
        agent.update(_batch(seed=i))
    targets = [*agent.actor_targ.parameters(), *agent.critic_targ.parameters()]
    assert agent.updates == 4 and targets
    assert all(p.grad_fn is None and not p.requires_grad for p in targets)


def test_twin_critic_equals_two_separate_mlps():
    torch.manual_seed(0)
    twin = CriticEnsemble(5, (8, 8))
    obs, act = torch.randn(4, 3), torch.randn(4, 2)
    out = twin(obs, act)
    for i in range(2):
        layers = []
        for j, (w, b) in enumerate(zip(twin.weights, twin.biases)):
            lin = nn.Linear(w.shape[1], w.shape[2])
            lin.weight.data, lin.bias.data = w[i].T.clone(), b[i, 0].clone()
            layers += [lin] + ([nn.ReLU()] if j < len(twin.weights) - 1 else [])
        ref = nn.Sequential(*layers)(torch.cat([obs, act], -1)).squeeze(-1)
        torch.testing.assert_close(out[i], ref)
    torch.testing.assert_close(twin.q1(obs, act), out[0])


def test_actor_gradient_does_not_touch_critic():
    twin = CriticEnsemble(5, (8,))
    act = torch.randn(4, 2, requires_grad=True)
    twin.q1(torch.randn(4, 3), act).sum().backward()
    assert act.grad is not None and all(w.grad is None for w in twin.weights)


def test_presets_are_small_deltas():
    assert PRESETS["btd3"] == {"target_bounds": (0.0, 1.0)}
    assert preset("ubtd3").random_pairs and preset("ubtd3").target_bounds == (0.0, 1.0)
    assert preset("td3") == TD3Config() and preset("td3bc").bc_alpha == 2.5


def _batch(n=64, obs_dim=3, act_dim=2, seed=0):
    from algorithms.agent import Batch

    g = torch.Generator().manual_seed(seed)
    return Batch(
        torch.randn(n, obs_dim, generator=g),
        torch.rand(n, act_dim, generator=g) * 2 - 1,
        (torch.rand(n, generator=g) > 0.8).float(),
        torch.randn(n, obs_dim, generator=g),
        (torch.rand(n, generator=g) > 0.8).float(),
    )


@pytest.mark.parametrize("name", list(PRESETS))
def test_same_seed_same_updates_and_state_dict_round_trip(name):
    cfg = preset(name, hidden=(16, 16), batch_size=64)
    box = (np.full(3, -2.0), np.full(3, 2.0), np.full(2, -1.0), np.full(2, 1.0))
    a, b = TD3(cfg, 3, 2, box=box, seed=3), TD3(cfg, 3, 2, box=box, seed=3)
    for i in range(5):
        ma, mb = a.update(_batch(seed=i), True), b.update(_batch(seed=i), True)
        assert all(torch.equal(ma[k], mb[k]) for k in ma)
    c = TD3(cfg, 3, 2, box=box, seed=99)
    c.load_state_dict(a.state_dict())
    for i in range(5, 9):
        ma, mc = a.update(_batch(seed=i), True), c.update(_batch(seed=i), True)
        assert all(torch.equal(ma[k], mc[k]) for k in ma), name
    obs = np.zeros(3, np.float32)
    np.testing.assert_array_equal(a.act(obs, explore=True), c.act(obs, explore=True))
    assert {k: v.item() for k, v in a.diagnostics().items()} == {
        k: v.item() for k, v in c.diagnostics().items()
    }


def test_state_dict_loads_with_weights_only(tmp_path):
    from harness.checkpoint import load_checkpoint, save_checkpoint

    agent = TD3(preset("ubtd3", hidden=(8,), box_from="replay"), 3, 2, seed=0)
    agent.update(_batch(n=100))
    save_checkpoint(tmp_path / "c.pt", {"agent": agent.state_dict()})
    other = TD3(preset("ubtd3", hidden=(8,), box_from="replay"), 3, 2, seed=1)
    other.load_state_dict(load_checkpoint(tmp_path / "c.pt")["agent"])
    assert torch.equal(other.actor[0].weight, agent.actor[0].weight)


def test_ubtd3_pulls_random_pair_values_down_where_td3_does_not():
    """A toy check of the mechanism: all-success data (y = 1) and random pairs far off it."""
    from algorithms.agent import Batch

    n = 128
    g = torch.Generator().manual_seed(0)
    data = Batch(
        torch.rand(n, 2, generator=g) * 0.2,
        torch.rand(n, 1, generator=g) * 0.2,
        torch.ones(n),
        torch.rand(n, 2, generator=g) * 0.2,
        torch.ones(n),
    )
    box = (np.full(2, -3.0), np.full(2, 3.0), np.full(1, -1.0), np.full(1, 1.0))
    results = {}
    for name in ("td3", "ubtd3"):
        agent = TD3(preset(name, hidden=(32, 32), batch_size=n), 2, 1, box=box, seed=0)
        for _ in range(300):
            agent.update(data)
        results[name] = agent.diagnostics()["rand_q1_mean"].item()
    assert results["ubtd3"] < 0.25 < results["td3"], results


def test_random_pair_diagnostics_use_the_k1_box_whatever_the_cells_k():
    """A k_state/k_action sweep must be compared on one box: the diagnostics ignore the cell's K."""
    box = (np.zeros(3), np.ones(3), -np.ones(2), np.ones(2))
    wide = TD3(
        TD3Config(**{**PRESETS["ubtd3"], "k_state": 3.0, "k_action": 0.5}), 3, 2, box=box, seed=5
    )
    unit = TD3(TD3Config(**PRESETS["ubtd3"]), 3, 2, box=box, seed=5)
    unit.load_state_dict(wide.state_dict())
    assert {k: v.item() for k, v in wide.diagnostics().items()} == {
        k: v.item() for k, v in unit.diagnostics().items()
    }


def test_the_thesis_contribution_is_exactly_the_tagged_lines():
    """`grep "BTD3:" algorithms/td3.py` prints the whole contribution and nothing else: every
    tag ends a code line (none in docstrings), and the code so tagged is pinned here."""
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "algorithms" / "td3.py"
    tagged = [ln for ln in src.read_text().splitlines() if "BTD3:" in ln]
    code = [ln.split("#")[0].strip() for ln in tagged]
    assert all("# BTD3:" in ln or "# UBTD3:" in ln for ln in tagged), tagged
    assert code == [
        "target_bounds: tuple[float, float] | None = None",
        "random_pairs: bool = False",
        '"btd3": {"target_bounds": (0.0, 1.0)},',
        '"ubtd3": {"target_bounds": (0.0, 1.0), "random_pairs": True},',
        "return backup.clamp(bounds[0], bounds[1]), backup",
        "y_hat = torch.min(q1_targ, q2_targ)",
        "return y_hat if bounds is None else y_hat.clamp(*bounds)",
        "loss = loss + weight * ((q_hat - y_hat) ** 2).mean(-1).sum()",
        "return u * (k * (high - low)) + (high + low) / 2",
        "s_hat, a_hat = self._random_pairs(self._n_random, self.gen, *k)",
        "y_hat = random_pair_target(h1, h2, cfg.target_bounds)",
        "y, y_raw = td_target(r, d, t1, t2, cfg.gamma, cfg.target_bounds)",
        "loss_q = critic_loss(q, y, q_hat, y_hat, cfg.random_weight)",
    ]
