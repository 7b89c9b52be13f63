"""Behaviour cloning: a deterministic MLP policy regressed on the demonstrations (MSE). Online
it only collects (learns_online False): a baseline for what pretraining alone is worth, and
proof that a learner which is not a TD3 preset runs with no change to the training loop."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from algorithms.agent import Batch, Box, check_sizes
from algorithms.host_forward import host_forward, policy_action
from algorithms.networks import eval_mode, mlp


@dataclass(frozen=True)
class BCConfig:
    """Behaviour cloning settings."""

    hidden: tuple[int, ...] = (256, 256)
    """Hidden layer widths of the policy (ReLU)."""
    lr: float = 1e-3
    """Adam learning rate."""
    batch_size: int = 100
    """Transitions per gradient step."""
    act_noise: float = 0.1
    """Std of Gaussian noise on actions in online (collecting) episodes."""
    gamma: float = 0.99
    """Only so the harness can discount test returns alike for every learner."""
    dropout: float = 0.0
    """Dropout after each hidden layer while training, never when acting (IBRL's BC: 0.5)."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")
        if self.lr <= 0 or self.batch_size < 1 or self.act_noise < 0:
            raise ValueError("need lr > 0, batch_size >= 1 and act_noise >= 0")
        check_sizes(self)


class BC:
    """pi(s) -> a by least squares on (s, a) batches; no critic."""

    has_critic = False
    learns_online = False
    box_from_replay = False
    demo_fraction: float | None = None  # batches uniform over the buffer
    needs_mc_return = False

    def __init__(
        self,
        config: BCConfig,
        obs_dim: int,
        act_dim: int,
        obs_mean=None,
        obs_std=None,
        box: Box | None = None,
        seed: int = 0,
        device: str = "cpu",
    ):
        self.cfg, self.device, self.act_dim = config, torch.device(device), act_dim
        self.batch_size, self.gamma = config.batch_size, config.gamma
        torch.manual_seed(seed)
        self.actor = mlp([obs_dim, *config.hidden, act_dim], torch.nn.Tanh(), config.dropout)
        self.actor = self.actor.to(self.device)
        self._host_actor = host_forward(self.actor)  # acting on one row: numpy, same weights
        self.opt = torch.optim.Adam(self.actor.parameters(), lr=config.lr)
        t = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)  # noqa: E731
        self.obs_mean = t(np.zeros(obs_dim) if obs_mean is None else obs_mean)
        self.obs_std = t(np.ones(obs_dim) if obs_std is None else obs_std)
        self.np_rng = np.random.default_rng([seed, 1])

    def set_box(self, obs_min, obs_max, act_min, act_max) -> None:
        """BC draws no random pairs: nothing to keep."""

    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs - self.obs_mean) / self.obs_std

    @torch.no_grad()
    def policy(self, obs: torch.Tensor) -> torch.Tensor:
        """pi(s) for rows of normalised observations, without dropout (IBRL's proposal)."""
        with eval_mode(self.actor) as actor:
            return actor(obs)

    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        a = policy_action(self._host_actor, self.policy, obs, self.obs_mean, self.obs_std)
        if explore:
            a = a + self.cfg.act_noise * self.np_rng.standard_normal(self.act_dim)
        return np.clip(a, -1.0, 1.0)

    def q_value(self, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
        raise NotImplementedError("behaviour cloning has no critic (has_critic is False)")

    def update(self, batch: Batch, want_metrics: bool = False) -> dict[str, torch.Tensor] | None:
        pi = self.actor(self.normalize(batch.obs))
        loss = ((pi - batch.act) ** 2).mean()
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        return {"actor_loss": loss.detach()} if want_metrics else None

    def pretrain_update(
        self, batch: Batch, want_metrics: bool = False
    ) -> dict[str, torch.Tensor] | None:
        return self.update(batch, want_metrics)

    def diagnostics(self) -> dict[str, torch.Tensor]:
        return {}

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "opt": self.opt.state_dict(),
            "obs_mean": self.obs_mean.cpu(),
            "obs_std": self.obs_std.cpu(),
            "np_rng": self.np_rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.opt.load_state_dict(copy.deepcopy(state["opt"]))
        self.obs_mean, self.obs_std = (
            state["obs_mean"].to(self.device),
            state["obs_std"].to(self.device),
        )
        self.np_rng.bit_generator.state = state["np_rng"]
