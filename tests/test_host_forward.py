"""The numpy forward that acts (algorithms/host_forward.py) against torch's on the same weights."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from torch import nn

from algorithms.agent import Batch
from algorithms.bc import BC, BCConfig
from algorithms.host_forward import host_forward, policy_action
from algorithms.networks import mlp
from algorithms.td3 import TD3, preset

OBS, ACT = 42, 7  # the thesis' Lift observation and the OSC action


def _agent(**overrides) -> TD3:
    rng = np.random.default_rng(0)
    mean, std = rng.normal(size=OBS), rng.uniform(0.5, 2.0, OBS)
    return TD3(preset("btd3", **overrides), OBS, ACT, obs_mean=mean, obs_std=std, seed=3)


def _observations(n: int = 50) -> np.ndarray:
    return np.random.default_rng(1).normal(size=(n, OBS)) * 2.0


def _torch_actions(agent: TD3, observations: np.ndarray) -> np.ndarray:
    return np.stack(
        [policy_action(None, agent._policy, o, agent.obs_mean, agent.obs_std) for o in observations]
    )


def _host_actions(agent, observations: np.ndarray) -> np.ndarray:
    return np.stack([agent.act(o, explore=False) for o in observations])


def _batch(n: int = 100) -> Batch:
    g = torch.Generator().manual_seed(0)
    return Batch(
        obs=torch.randn(n, OBS, generator=g),
        act=torch.rand(n, ACT, generator=g) * 2 - 1,
        rew=(torch.rand(n, generator=g) < 0.2).float(),
        next_obs=torch.randn(n, OBS, generator=g),
        done=(torch.rand(n, generator=g) < 0.1).float(),
    )


def test_acting_equals_torchs_forward_to_float32_round_off():
    agent = _agent()
    assert agent._host_actor is not None
    obs = _observations()
    host, ref = _host_actions(agent, obs), _torch_actions(agent, obs)
    np.testing.assert_allclose(host, np.clip(ref, -1, 1), atol=2e-6, rtol=0)
    assert host.dtype == np.float64 and host.shape == (len(obs), ACT)


def test_acting_follows_every_optimiser_step_without_copies():
    agent = _agent()
    obs = _observations()
    before = _host_actions(agent, obs)
    batch = _batch()
    for _ in range(10):  # 5 actor steps at policy_delay 2
        agent.update(batch)
    after = _host_actions(agent, obs)
    assert np.abs(after - before).max() > 1e-3  # the weights moved, and acting saw it
    np.testing.assert_allclose(after, np.clip(_torch_actions(agent, obs), -1, 1), atol=2e-6)


def test_acting_follows_load_state_dict_and_a_replaced_parameter():
    agent, other = _agent(), _agent()
    for _ in range(10):
        other.update(_batch())
    obs = _observations()
    agent.load_state_dict(copy.deepcopy(other.state_dict()))
    np.testing.assert_allclose(_host_actions(agent, obs), _host_actions(other, obs), atol=2e-6)
    first = agent.actor[0]
    first.weight = nn.Parameter(torch.randn_like(first.weight))  # a new tensor, not in place
    np.testing.assert_allclose(
        _host_actions(agent, obs), np.clip(_torch_actions(agent, obs), -1, 1), atol=2e-6
    )
    with torch.no_grad():
        first.bias.data = torch.randn_like(first.bias)  # the same parameter, new storage
    np.testing.assert_allclose(
        _host_actions(agent, obs), np.clip(_torch_actions(agent, obs), -1, 1), atol=2e-6
    )


def test_exploration_noise_is_the_same_draw_on_either_path():
    host, ref = _agent(), _agent()
    ref._host_actor = None  # the torch path, same seed
    for o in _observations(20):
        np.testing.assert_allclose(host.act(o, explore=True), ref.act(o, explore=True), atol=2e-6)


def test_an_actor_with_dropout_acts_without_it_on_either_path():
    agent = _agent(actor_dropout=0.5)
    assert agent._host_actor is not None and agent.actor.training
    obs = _observations(10)
    np.testing.assert_array_equal(_host_actions(agent, obs), _host_actions(agent, obs))
    np.testing.assert_allclose(
        _host_actions(agent, obs), np.clip(_torch_actions(agent, obs), -1, 1), atol=2e-6
    )


def test_behaviour_cloning_acts_with_it_too():
    agent = BC(BCConfig(), OBS, ACT, seed=1)
    assert agent._host_actor is not None
    obs = _observations(10)
    ref = [policy_action(None, agent.policy, o, agent.obs_mean, agent.obs_std) for o in obs]
    np.testing.assert_allclose(_host_actions(agent, obs), np.clip(ref, -1, 1), atol=2e-6)


@pytest.mark.parametrize(
    "module",
    [
        nn.Sequential(nn.Linear(4, 8), nn.LayerNorm(8), nn.Linear(8, 2)),
        nn.Sequential(nn.Linear(4, 8, bias=False), nn.ReLU(), nn.Linear(8, 2)),
        mlp([4, 8, 2]).double(),
        nn.Linear(4, 2),
    ],
    ids=["layer_norm", "no_bias", "float64", "not_sequential"],
)
def test_a_module_it_cannot_run_keeps_torch(module):
    assert host_forward(module) is None


def test_sac_acts_through_numpy_as_torch_does():
    """SAC (and RLPD, CQL, Cal-QL over it) acts on the numpy forward: tanh(mean) and the squashed
    Gaussian sample equal torch's path (host None) to float32 round-off, on the same noise draw."""
    from algorithms.registry import LEARNERS

    spec = LEARNERS["calql"]
    make = lambda: spec.make(spec.config(**spec.preset), OBS, ACT, None, None, None, seed=4)  # noqa: E731
    host, ref = make(), make()
    assert host._host_net is not None
    ref._host_net = None  # torch's forward
    for o in _observations(20):
        for explore in (False, True):
            np.testing.assert_allclose(host.act(o, explore), ref.act(o, explore), atol=2e-6)
    # the sample itself, by hand: tanh(mean + exp(clamped log_std) * eps) on the agent's next draw
    o = _observations(1)[0]
    eps = copy.deepcopy(host.np_rng).standard_normal(ACT)
    mean, log_std = host.actor(torch.as_tensor(o, dtype=torch.float32).unsqueeze(0))
    want = torch.tanh(mean + log_std.exp() * torch.as_tensor(eps, dtype=torch.float32))[0]
    np.testing.assert_allclose(host.act(o, True), want.detach().numpy(), atol=2e-6)
