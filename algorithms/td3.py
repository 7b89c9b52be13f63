"""TD3, BTD3, UBTD3 and TD3+BC: one learner, four presets (read top to bottom).

TD3 (Fujimoto et al. 2018, Spinning Up's version): clipped double Q, target policy smoothing,
delayed policy updates, Polyak-averaged targets. The thesis' contribution is a few tagged lines:

- BTD3 clips the TD target to [0, 1], the range true Q-values have under a sparse 0/1 reward
  that is terminal on success (thesis, Theorem 5-1.3).
- UBTD3 adds a loss on random (s^, a^) drawn uniformly from the demonstrations' bounding box
  (scaled by k_state, k_action about its centre), target clip(min_i Q'_i(s^, a^), 0, 1): a
  deliberate underestimation outside the data (thesis, section 5-2).
- TD3+BC is the behaviour-cloning baseline (Fujimoto & Gu 2021) the thesis contrasts with.

`grep -n "BTD3[:]" algorithms/td3.py` prints the whole contribution, line by line, and nothing
else (tests/test_td3_math.py pins it).

The maths live in pure functions (`td_target`, `random_pair_target`, `critic_loss`,
`actor_loss`, `sample_box`) tested on hand-computed numbers; `TD3` wires them together. What
every critic learner shares (the ensemble, target pair, Polyak step, scaffolding, checkpoint
helpers) is in critics.py; the SAC family takes only the thesis' own pieces from here: BTD3's
clamp (`td_target`) and the box diagnostics (`random_pair_q`, on the tagged `sample_box`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import torch
from torch import nn

from algorithms.adam_step import adam_step, clear_grads
from algorithms.agent import Batch
from algorithms.critics import (
    CriticEnsemble,
    CriticLearner,
    check_critic_settings,
    ensemble_mse,
    learner_state,
    load_learner_state,
    polyak_update,
    target_pair,
)
from algorithms.host_forward import host_forward, policy_action
from algorithms.networks import eval_mode, mlp


@dataclass(frozen=True)
class TD3Config:
    """Learner settings; defaults are Spinning Up's TD3, on which the thesis built."""

    hidden: tuple[int, ...] = (256, 256)
    """Hidden layer widths of actor and critics (ReLU)."""
    pi_lr: float = 1e-3
    """Actor learning rate (Adam)."""
    q_lr: float = 1e-3
    """Critic learning rate (Adam)."""
    batch_size: int = 100
    """Transitions per gradient step."""
    gamma: float = 0.99
    """Discount factor."""
    polyak: float = 0.995
    """Target networks: theta' <- polyak * theta' + (1 - polyak) * theta."""
    act_noise: float = 0.1
    """Std of Gaussian exploration noise on actions (online episodes)."""
    target_noise: float = 0.2
    """Std of target policy smoothing noise."""
    noise_clip: float = 0.5
    """Target policy smoothing noise is clipped to [-noise_clip, noise_clip]."""
    policy_delay: int = 2
    """Actor and target updates happen every `policy_delay` critic updates."""
    target_bounds: tuple[float, float] | None = None  # BTD3: the bounds of the TD target
    """Clip TD targets to [low, high] (BTD3; the thesis uses (0, 1)). None = no clipping."""
    random_pairs: bool = False  # UBTD3: the random-pair loss switch
    """Add the random-pair underestimation loss on every critic update (UBTD3)."""
    n_random: int = 0
    """Random pairs per update (UBTD3); 0 means batch_size (the thesis' N)."""
    random_weight: float = 1.0
    """Weight of the random-pair loss term (UBTD3)."""
    k_state: float = 1.0
    """Bounding-box scale for states about the box centre (UBTD3's K_bbm,s)."""
    k_action: float = 1.0
    """Bounding-box scale for actions about the box centre (UBTD3's K_bbm,a)."""
    box_from: Literal["demos", "replay"] = "demos"
    """Where the box comes from: the demonstrations (thesis) or the whole replay buffer."""
    bc_alpha: float | None = None
    """TD3+BC: actor loss -lambda * Q + (pi(s) - a)^2 with lambda = alpha / mean|Q|; None = off."""
    diag_pairs: int = 1000
    """Random box pairs used for the random-pair Q diagnostics (all algorithms)."""
    n_critics: int = 2
    """Critics in the ensemble (TD3: 2). Above 2 the target takes the min over a random pair of
    them, drawn per update (REDQ's M = 2; IBRL's num_k 2)."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer of every critic (IBRL's and RLPD's critics)."""
    actor_dropout: float = 0.0
    """Dropout rate after each hidden layer of the actor while it trains and in the target
    policy; never when acting (IBRL's state actor: 0.5)."""
    actor_q: Literal["q1", "min"] = "q1"
    """The actor maximises Q_1 (TD3) or the min over all critics (IBRL)."""
    updates_per_step: float | None = None
    """Gradient steps per online env step this learner asks of the loop (the cell's
    updates_per_step, where the cell leaves it unset); None = the loop's 1."""

    def __post_init__(self) -> None:
        if self.batch_size < 1 or self.policy_delay < 1:
            raise ValueError("batch_size and policy_delay must be >= 1")
        check_critic_settings(self)
        if self.k_state <= 0 or self.k_action <= 0:
            raise ValueError("k_state and k_action must be > 0")
        if (
            min(self.act_noise, self.target_noise, self.noise_clip, self.random_weight) < 0
            or self.n_random < 0
            or self.diag_pairs < 1
        ):
            raise ValueError(
                "act_noise, target_noise, noise_clip, random_weight and n_random must be >= 0, "
                "diag_pairs >= 1"
            )
        if not 0.0 <= self.actor_dropout < 1.0:
            raise ValueError(f"actor_dropout must be in [0, 1), got {self.actor_dropout}")
        if self.bc_alpha is not None and self.bc_alpha <= 0:
            raise ValueError(f"bc_alpha must be > 0 (or null for no BC term), got {self.bc_alpha}")


# A paper's change is a small config delta.
PRESETS: dict[str, dict] = {
    "td3": {},
    "btd3": {"target_bounds": (0.0, 1.0)},  # BTD3: TD3 with its targets clipped to [0, 1]
    "ubtd3": {"target_bounds": (0.0, 1.0), "random_pairs": True},  # UBTD3: BTD3 + random pairs
    "td3bc": {"bc_alpha": 2.5},
}


def preset(name: str, **overrides) -> TD3Config:
    return replace(TD3Config(**PRESETS[name]), **overrides)


# ---------------------------------------------------------------------------------------------
# The maths, as pure functions.
# ---------------------------------------------------------------------------------------------
def td_target(rew, done, q1_targ, q2_targ, gamma: float, bounds=None):
    """(y, y before clipping): y = r + gamma * (1 - d) * min_i Q'_i(s', a~)."""
    backup = rew + gamma * (1.0 - done) * torch.min(q1_targ, q2_targ)
    if bounds is None:
        return backup, backup
    return backup.clamp(bounds[0], bounds[1]), backup  # BTD3: y <- min(max(y, 0), 1)


def random_pair_target(q1_targ, q2_targ, bounds=None):
    """UBTD3's target on random pairs: no reward, no bootstrap, so it pulls values down."""
    y_hat = torch.min(q1_targ, q2_targ)  # UBTD3: y^ = min_i Q'_i(s^, a^) ...
    return y_hat if bounds is None else y_hat.clamp(*bounds)  # UBTD3: ... clipped to [0, 1]


def critic_loss(q, y, q_hat=None, y_hat=None, weight: float = 1.0):
    """Sum over critics i of MSE(y, Q_i(s, a)) [+ weight * MSE(y^, Q_i(s^, a^))]; q is (2, N)."""
    loss = ensemble_mse(q, y)
    if q_hat is not None:
        loss = loss + weight * ((q_hat - y_hat) ** 2).mean(-1).sum()  # UBTD3: + random-pair MSE
    return loss


def actor_loss(q_pi, pi=None, act=None, bc_alpha: float | None = None):
    """-mean Q_1(s, pi(s)); TD3+BC: -lambda * mean Q + mean (pi(s) - a)^2, with
    lambda = alpha / mean|Q|."""
    if bc_alpha is None:
        return -q_pi.mean()
    lmbda = bc_alpha / q_pi.abs().mean().detach()  # TD3+BC
    return -lmbda * q_pi.mean() + ((pi - act) ** 2).mean()


def sample_box(low, high, k: float, n: int, generator=None):
    """x^ ~ U([-0.5, 0.5]) * k * (high - low) + (high + low) / 2, independently per dimension."""
    u = torch.rand(n, low.shape[-1], generator=generator, device=low.device, dtype=low.dtype) - 0.5
    return u * (k * (high - low)) + (high + low) / 2  # UBTD3: uniform in the K-scaled box


def random_pair_q(
    critic: nn.Module,
    box_obs: tuple[torch.Tensor, torch.Tensor],
    box_act: tuple[torch.Tensor, torch.Tensor],
    n: int,
    generator: torch.Generator | None = None,
) -> dict[str, torch.Tensor]:
    """rand_q{i}_min/max/mean: each critic's Q on n fresh pairs drawn from the box itself (K = 1,
    thesis Fig. 7-3); shared by every critic learner so the numbers mean the same everywhere."""
    s_hat, a_hat = sample_box(*box_obs, 1.0, n, generator), sample_box(*box_act, 1.0, n, generator)
    q = critic(s_hat, a_hat)[:2]  # rand_q1_*, rand_q2_*: an ensemble's first two critics
    out = {}
    for i in range(q.shape[0]):
        out[f"rand_q{i + 1}_min"], out[f"rand_q{i + 1}_max"], out[f"rand_q{i + 1}_mean"] = (
            q[i].min(),
            q[i].max(),
            q[i].mean(),
        )
    return out


# ---------------------------------------------------------------------------------------------
# The learner.
# ---------------------------------------------------------------------------------------------
class TD3(CriticLearner):
    """TD3 and its presets behind the harness' Agent interface (act, update, state_dict)."""

    has_critic = True
    learns_online = True
    demo_fraction: float | None = None  # batches uniform over the buffer
    needs_mc_return = False

    def __init__(
        self,
        config: TD3Config,
        obs_dim: int,
        act_dim: int,
        obs_mean: np.ndarray | None = None,
        obs_std: np.ndarray | None = None,
        box: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
        seed: int = 0,
        device: str = "cpu",
    ):
        if box is None and config.random_pairs and config.box_from == "demos":
            raise ValueError(
                "ubtd3 without a dataset needs learner.box_from: replay "
                "(there is no demonstration box)"
            )
        self.cfg = config
        self.batch_size, self.gamma = config.batch_size, config.gamma
        self.box_from_replay = config.box_from == "replay"
        self.device = torch.device(device)
        self.obs_dim, self.act_dim = obs_dim, act_dim
        torch.manual_seed(seed)
        self.actor = mlp([obs_dim, *config.hidden, act_dim], nn.Tanh(), config.actor_dropout)
        self.actor = self.actor.to(self.device)
        self._host_actor = host_forward(self.actor)  # acting on one row: numpy, same weights
        n, ln = config.n_critics, config.layer_norm
        self.critic = CriticEnsemble(obs_dim + act_dim, config.hidden, n, ln).to(self.device)
        self.actor_targ = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_targ = copy.deepcopy(self.critic).requires_grad_(False)
        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=config.pi_lr, fused=True)
        self.q_opt = torch.optim.Adam(self.critic.parameters(), lr=config.q_lr, fused=True)
        self._online: list[torch.Tensor] = [*self.actor.parameters(), *self.critic.parameters()]
        self._targets: list[torch.Tensor] = [
            *self.actor_targ.parameters(),
            *self.critic_targ.parameters(),
        ]
        self._set_up(obs_dim, act_dim, obs_mean, obs_std, box, seed)
        self._last_pi_loss = torch.zeros((), device=self.device)
        self._n_random = config.n_random or config.batch_size

    # -- helpers ------------------------------------------------------------------------------
    def _random_pairs(
        self, n: int, generator, k_state: float, k_action: float
    ) -> tuple[torch.Tensor, torch.Tensor]:
        s_hat = sample_box(*self.box_obs, k_state, n, generator)
        a_hat = sample_box(*self.box_act, k_action, n, generator)
        return s_hat, a_hat

    def _next_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        """a~ = clip(pi'(s') + clip(eps, -c, c), -1, 1): TD3's target policy smoothing (no grad)."""
        cfg = self.cfg
        eps = (
            torch.randn((next_obs.shape[0], self.act_dim), generator=self.gen, device=self.device)
            * cfg.target_noise
        )
        return (self.actor_targ(next_obs) + eps.clamp(-cfg.noise_clip, cfg.noise_clip)).clamp(-1, 1)

    def _policy(self, obs: torch.Tensor) -> torch.Tensor:
        """pi(s) for acting: no dropout (the actor in eval mode while it acts)."""
        with eval_mode(self.actor) as actor:
            return actor(obs)

    # -- interface ----------------------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        a = policy_action(self._host_actor, self._policy, obs, self.obs_mean, self.obs_std)
        if explore:
            a = a + self.cfg.act_noise * self.np_rng.standard_normal(self.act_dim)
        return np.clip(a, -1.0, 1.0)

    @torch.no_grad()
    def q_value(self, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
        o = self.normalize(torch.as_tensor(obs, dtype=torch.float32, device=self.device))
        a = torch.as_tensor(act, dtype=torch.float32, device=self.device)
        return self.critic.q1(o, a).cpu().numpy()

    def update(self, batch: Batch, want_metrics: bool = False) -> dict[str, torch.Tensor] | None:
        cfg = self.cfg
        obs, next_obs = self.normalize(batch.obs), self.normalize(batch.next_obs)
        n = obs.shape[0]
        with torch.no_grad():
            a_tilde = self._next_action(next_obs)
            pair = target_pair(cfg.n_critics, self.gen)  # None: both critics of a twin
            if cfg.random_pairs:  # random pairs share the target critics' forward pass
                k = cfg.k_state, cfg.k_action
                s_hat, a_hat = self._random_pairs(self._n_random, self.gen, *k)  # UBTD3: (s^, a^)
                s_all, a_all = torch.cat([next_obs, s_hat]), torch.cat([a_tilde, a_hat])
                q_targ = self.critic_targ(s_all, a_all, pair)
                q_targ, q_hat_targ = q_targ[:, :n], q_targ[:, n:]
                h1, h2 = q_hat_targ
                y_hat = random_pair_target(h1, h2, cfg.target_bounds)  # UBTD3: their target
            else:
                q_targ = self.critic_targ(next_obs, a_tilde, pair)
            (r, d), (t1, t2) = (batch.rew, batch.done), q_targ
            y, y_raw = td_target(r, d, t1, t2, cfg.gamma, cfg.target_bounds)  # BTD3: bounds

        if cfg.random_pairs:
            q_all = self.critic(torch.cat([obs, s_hat]), torch.cat([batch.act, a_hat]))
            q, q_hat = q_all[:, :n], q_all[:, n:]
            loss_q = critic_loss(q, y, q_hat, y_hat, cfg.random_weight)  # UBTD3: + its loss term
        else:
            q = self.critic(obs, batch.act)
            loss_q = critic_loss(q, y)
        clear_grads(self.q_opt)
        loss_q.backward()
        adam_step(self.q_opt)
        self.updates += 1
        self.q_window.add(q[:2])  # q1_*, q2_*: the first two critics of an ensemble

        if self.updates % cfg.policy_delay == 0:
            pi = self.actor(obs)
            loss_pi = actor_loss(self._actor_q(obs, pi), pi, batch.act, cfg.bc_alpha)
            clear_grads(self.pi_opt)
            loss_pi.backward()
            adam_step(self.pi_opt)
            polyak_update(self._targets, self._online, cfg.polyak)
            self._last_pi_loss = loss_pi.detach()

        if not want_metrics:
            return None
        metrics = {
            "critic_loss": loss_q.detach(),
            "actor_loss": self._last_pi_loss,
            "target_min": y_raw.min(),
            "target_max": y_raw.max(),
            "target_clip_frac": (y != y_raw).float().mean(),
            **self.q_window.read(),
        }
        if cfg.random_pairs:
            metrics["random_loss"] = ((q_hat.detach() - y_hat) ** 2).mean(dim=-1).sum()
        return metrics

    def pretrain_update(
        self, batch: Batch, want_metrics: bool = False
    ) -> dict[str, torch.Tensor] | None:
        """Pretraining is the online update on demonstration batches (the thesis' TD3)."""
        return self.update(batch, want_metrics)

    def _actor_q(self, obs: torch.Tensor, pi: torch.Tensor) -> torch.Tensor:
        """The Q the actor maximises, its gradient reaching only pi: Q_1 or the min over all."""
        if self.cfg.actor_q == "q1":
            return self.critic.q1(obs, pi)
        self.critic.requires_grad_(False)
        try:
            return self.critic(obs, pi).min(dim=0).values
        finally:
            self.critic.requires_grad_(True)

    @torch.no_grad()
    def diagnostics(self) -> dict[str, torch.Tensor]:
        """Q on fresh random pairs from the demonstration box itself (K = 1 whatever the cell's
        k_state/k_action, so a K sweep is measured on one box), for every algorithm (thesis Fig.
        7-3); its own RNG, so measuring never changes training."""
        return random_pair_q(
            self.critic, self.box_obs, self.box_act, self.cfg.diag_pairs, self.diag_gen
        )

    _NETS = ("actor", "critic", "actor_targ", "critic_targ")
    _OPTIMISERS = ("pi_opt", "q_opt")

    def state_dict(self) -> dict:
        return {
            **learner_state(self, self._NETS, self._OPTIMISERS),
            "last_pi_loss": self._last_pi_loss.cpu(),
        }

    def load_state_dict(self, state: dict) -> None:
        load_learner_state(self, state, self._NETS, self._OPTIMISERS)
        self._last_pi_loss = state["last_pi_loss"].to(self.device)
