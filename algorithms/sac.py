"""SAC (Haarnoja et al. 2018, the "Algorithms and Applications" version with a learned
temperature) behind the harness' Agent interface, a peer for the TD3 presets (read td3.py first).

A tanh-squashed Gaussian actor with the change-of-variables correction on its log-prob, the
twin critics of critics.py (CriticEnsemble, one batched module) with Polyak targets, and the
temperature alpha learned towards a target entropy of -|A|. Defaults are stable-baselines3's
SAC, so the issue's side-by-side check against SB3 runs both with one set of numbers: SB3 learns
alpha, while Spinning Up's SAC keeps it fixed at 0.2, so Spinning Up's numbers (lr 1e-3, batch
100) are not a learned-temperature SAC.

The thesis' bound is a switch here as on TD3: `target_bounds` clips the TD target after the min
over critics and the entropy term, before the loss, with BTD3's own clamp (td3.td_target);
`grep -n "bound[:]" algorithms/sac.py` prints where.

Reward units (`reward_units`; `grep -n "units[:]"` prints every line that maps them): a
method's authors may learn from an affine image of the binary reward. RLPD's code learns on
r - 1 (ikostrikov/rlpd train_finetuning.py: `batch["rewards"] -= 1` on AntMaze, whose 0/1 reward
is terminal at the goal as lift's is on success; Adroit's sparse reward is {-1, 0} already),
Cal-QL's on 10 r - 5 (calql.py). On the 0/1 reward, terminal on success, r' = scale r + bias
makes every value Q' = A Q + B exactly (value_units; no entropy in the target): the same Bellman
equation, learned differently. The critics start near Q' = 0, which under RLPD's shift is Q = 1
in the task's units (optimistic); Adam's steps have the same size in either units, so read in
the task's the critic moves about 1/A as fast; the actor's entropy term weighs alpha / A
against Q; a loss term in units of Q (CQL's) weighs differently. The critics learn in those
units; every Q that leaves the learner (metrics, q_value, diagnostics), target_bounds and the
mc_return floor are in the task's.

Maths in pure functions (`tanh_log_det`, `squashed_gaussian`, `temperature_loss`,
`soft_value`, `soft_td_target`, `sac_actor_loss`) tested on hand numbers in
tests/test_sac_math.py. The learner's `_next_value` and `_critic_loss` are the two places
calql.py changes.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from algorithms.adam_step import adam_step, clear_grads
from algorithms.agent import Batch, Box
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
from algorithms.networks import mlp
from algorithms.td3 import random_pair_q, td_target  # the thesis' clamp and box diagnostics

CriticLoss = tuple[torch.Tensor, torch.Tensor, dict]
"""(loss, Q(s, a_data) of shape (2, B), extra metrics) from a learner's _critic_loss."""
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
"""The actor's log std is clamped to this range (SB3's and the Cal-QL code's bounds)."""


@dataclass(frozen=True)
class SACConfig:
    """SAC settings; defaults are stable-baselines3's SAC (sb3 2.x `SAC.__init__`)."""

    hidden: tuple[int, ...] = (256, 256)
    """Hidden layer widths of actor and critics (ReLU); SB3's net_arch [256, 256]."""
    pi_lr: float = 3e-4
    """Actor learning rate (Adam), also the temperature's; SB3's learning_rate 3e-4."""
    q_lr: float = 3e-4
    """Critic learning rate (Adam); SB3's learning_rate 3e-4."""
    batch_size: int = 256
    """Transitions per gradient step; SB3's batch_size 256."""
    gamma: float = 0.99
    """Discount factor; SB3's 0.99."""
    polyak: float = 0.995
    """Target critics: theta' <- polyak * theta' + (1 - polyak) * theta; SB3's tau 0.005."""
    target_bounds: tuple[float, float] | None = None  # bound: the bounds of the TD target
    """Clip TD targets to [low, high] as BTD3 does (the thesis' (0, 1)). None = no clipping."""
    backup_entropy: bool = True
    """Subtract alpha * log pi(a'|s') in the target (SAC's soft backup)."""
    log_std_offset: float = 0.0
    """Added to the actor's raw log std before clamping (0: SB3)."""
    orthogonal_init: bool = False
    """Orthogonal weights (gain sqrt 2, last layer 1e-2), zero biases; False: PyTorch's (SB3)."""
    diag_pairs: int = 1000
    """Random box pairs used for the random-pair Q diagnostics (as TD3Config.diag_pairs)."""
    n_critics: int = 2
    """Critics in the ensemble (SAC: 2). Above 2 the target takes the min over a random pair of
    them, drawn per update (REDQ's M = 2, RLPD's num_min_qs 2)."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer of every critic (RLPD's critic_layer_norm)."""
    actor_q: Literal["min", "mean"] = "min"
    """The actor maximises the min over critics (SAC) or their mean (RLPD: qs.mean(axis=0))."""
    target_entropy_per_dim: float = -1.0
    """Target entropy = this x |A|: SB3's -|A|; RLPD's -|A| / 2."""
    policy_delay: int = 1
    """Temperature and actor step once every this many critic steps (RLPD: once per env step,
    after its utd_ratio critic steps)."""
    demo_fraction: float | None = None
    """Share of each online batch drawn from the demonstrations, the rest from online rows (RLPD's
    offline_ratio, Cal-QL's mixing_ratio); None = uniform over one buffer. The loop honours it."""
    updates_per_step: float | None = None
    """Gradient steps per online env step this learner asks of the loop (the cell's
    updates_per_step, where the cell leaves it unset); None = the loop's 1."""
    reward_units: tuple[float, float] | None = None  # units: the reward the critics learn from
    """(scale, bias): the critics learn from r' = scale r + bias. None: the harness fills it from
    the task (for_task): binary_reward_units on a 0/1 reward terminal on success (lift, can),
    else (1, 0); a learner built directly reads None as (1, 0). Other than (1, 0) it needs that
    0/1 reward, where Q' = A Q + B holds exactly (value_units)."""
    binary_reward_units: tuple[float, float] = (1.0, 0.0)
    """The method's own (scale, bias) for the 0/1 reward, terminal on success, that for_task
    fills in: SAC's (1, 0); RLPD's (1, -1), its code's `rewards -= 1` on AntMaze."""

    @property
    def soft_value(self) -> bool:
        """The critic learns a soft value: the entropy backup adds alpha * (entropy to come) to
        every target, so the return's interval (harness/value_range.py) does not hold for it:
        at temperature alpha and policy entropy H a state's soft value lies about
        alpha * H / (1 - gamma) off its return (on lift-mg after 4,000 pretraining updates
        0.31 x 2.0 / 0.01 = 62). A bound on the target clips it back into the interval."""
        return self.backup_entropy and self.target_bounds is None

    def __post_init__(self) -> None:
        if self.batch_size < 1 or self.diag_pairs < 1 or self.policy_delay < 1:
            raise ValueError("batch_size, diag_pairs and policy_delay must be >= 1")
        check_critic_settings(self)
        if self.demo_fraction is not None and not 0.0 <= self.demo_fraction <= 1.0:
            raise ValueError(f"demo_fraction must be in [0, 1] or null, got {self.demo_fraction}")
        for name in ("reward_units", "binary_reward_units"):
            units = getattr(self, name)
            if units is None:
                continue
            if len(units) != 2:
                raise ValueError(f"{name} is [scale, bias], got {list(units)}")
            if name == "reward_units" and self.backup_entropy and tuple(units) != TASK_UNITS:
                raise ValueError("reward_units other than [1, 0] need backup_entropy false")
            if value_units(units[0], units[1], self.gamma)[0] <= 0:
                raise ValueError(
                    f"{name} {list(units)} make a success worth less than never succeeding "
                    f"on the 0/1 reward (need scale > bias gamma / (1 - gamma))"
                )

    @property
    def needs_task_reward(self) -> bool:
        """for_task reads the task's reward only where the units may differ from the task's (a
        Gymnasium env is built to tell it)."""
        units = self.binary_reward_units if self.reward_units is None else self.reward_units
        return tuple(units) != TASK_UNITS

    def for_task(self, rewards: tuple[float, float, bool] | None) -> SACConfig:
        """reward_units filled for the task's reward (r_min, r_max, every positive reward
        terminal; None: unknown), as the harness resolves a cell."""
        binary = rewards == (0.0, 1.0, True)
        if self.reward_units is None:
            units = self.binary_reward_units if binary else TASK_UNITS
            if self.backup_entropy and tuple(units) != TASK_UNITS:  # a soft value: not A Q + B
                raise ValueError(
                    f"binary_reward_units {list(units)} need backup_entropy false; set it, or "
                    f"binary_reward_units: [1, 0]"
                )
            return replace(self, reward_units=units)
        if not binary and tuple(self.reward_units) != TASK_UNITS:
            known = "unknown" if rewards is None else f"[{rewards[0]:g}, {rewards[1]:g}]"
            raise ValueError(
                f"reward_units {list(self.reward_units)} needs the 0/1 reward, terminal on "
                f"success (this task's reward range: {known}); set reward_units: [1, 0]"
            )
        return self


TASK_UNITS = (1.0, 0.0)
"""reward_units that leave the reward as the task gives it (Q' = Q)."""


PRESETS: dict[str, dict] = {
    "sac": {},
    # RLPD (Ball et al., ICML 2023), the authors' code (ikostrikov/rlpd): configs/rlpd_config.py
    # (num_qs 10, num_min_qs 2, critic_layer_norm), the README's Adroit binary command (the sparse
    # manipulation case: utd_ratio 20, backup_entropy False, hidden_dims (256, 256, 256)),
    # train_finetuning.py (offline_ratio 0.5), SACLearner.create (target_entropy -|A| / 2) and
    # update_actor (the ensemble's mean Q). lr 3e-4, batch 256, tau 0.005, init temperature 1 are
    # SAC's defaults here as there. Its start_training 5000 (random actions, no updates) is the
    # cell's start_steps / update_after; it pretrains nothing (budget.pretrain_steps 0).
    "rlpd": {
        "n_critics": 10,
        "layer_norm": True,
        "actor_q": "mean",
        "target_entropy_per_dim": -0.5,
        "backup_entropy": False,
        "hidden": (256, 256, 256),
        "demo_fraction": 0.5,
        "updates_per_step": 20,
        "policy_delay": 20,
        "binary_reward_units": (1.0, -1.0),  # units: train_finetuning.py's rewards -= 1
    },
}


def preset(name: str, **overrides) -> SACConfig:
    return replace(SACConfig(**PRESETS[name]), **overrides)


# ---------------------------------------------------------------------------------------------
# The maths, as pure functions.
# ---------------------------------------------------------------------------------------------
def tanh_log_det(u: torch.Tensor) -> torch.Tensor:
    """sum_j log(1 - tanh(u_j)^2) over the last dim, as 2 (log 2 - u - softplus(-2u)): exact,
    and finite where tanh(u) rounds to +-1 (Spinning Up's form; SB3 adds 1e-6 instead)."""
    return (2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))).sum(dim=-1)


def squashed_gaussian(mean, log_std, eps):
    """(a, log pi(a|s)) for a = tanh(u), u = mean + exp(log_std) * eps, eps ~ N(0, I):
    log pi(a|s) = log N(u; mean, std) - sum_j log(1 - tanh(u_j)^2)."""
    u = mean + log_std.exp() * eps
    log_normal = (-0.5 * eps**2 - log_std - 0.5 * math.log(2.0 * math.pi)).sum(dim=-1)
    return torch.tanh(u), log_normal - tanh_log_det(u)


def temperature_loss(log_alpha, log_pi, target_entropy: float):
    """-log alpha * mean(log pi + target entropy) (SB3's ent_coef_loss): alpha grows while the
    policy's entropy -log pi is below the target and shrinks above it."""
    return -(log_alpha * (log_pi.detach() + target_entropy)).mean()


def soft_value(q_targ, log_pi, alpha):
    """V(s') = min_i Q'_i(s', a') - alpha log pi(a'|s'), a' ~ pi(s'); q_targ is (critics, ...)."""
    return q_targ.min(dim=0).values - alpha * log_pi


def soft_td_target(rew, done, v_next, gamma: float, bounds=None):
    """(y, y before clipping): y = r + gamma (1 - d) V(s'), through td3.td_target with V as both
    critics' value (min(V, V) = V), so the bound is BTD3's own clamp, after min and entropy."""
    return td_target(rew, done, v_next, v_next, gamma, bounds)  # bound: BTD3's clamp on y


def value_units(scale: float, bias: float, gamma: float) -> tuple[float, float]:
    """(A, B) with Q' = A Q + B for rewards r' = scale r + bias, where r is 0 on every
    non-terminal step and 1 on the terminal one: a 0 stream that never ends is worth
    B = bias / (1 - gamma), a success r' = scale + bias = A + B. Then y' = A y + B for every TD
    target (no entropy term) and G' = A G + B for every return counted to a success or forever
    (a failed trajectory: B, Cal-QL's r_neg / (1 - gamma)), so the critic learns the same
    values in other units."""
    b = bias / (1.0 - gamma)
    return scale + bias - b, b  # units: Q' = A Q + B


Q_VALUED = re.compile(r"(rand_)?q\d+_(min|max|mean)|target_(min|max)")
"""Metric names whose values are Q values (harness/train/metrics.py), mapped back to the task's."""


def sac_actor_loss(q_pi, log_pi, alpha, reduce: str = "min"):
    """mean(alpha log pi(a|s) - min_i Q_i(s, a)), a ~ pi(s) reparameterised; q_pi is (critics, N).
    reduce "mean": the critics' mean Q instead of their min (RLPD)."""
    q = q_pi.min(dim=0).values if reduce == "min" else q_pi.mean(dim=0)
    return (alpha * log_pi - q).mean()


# ---------------------------------------------------------------------------------------------
# Networks.
# ---------------------------------------------------------------------------------------------
class TanhGaussianActor(nn.Module):
    """obs -> (mean, log std) of a Gaussian over pre-tanh actions, one MLP with 2|A| outputs."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], log_std_offset: float):
        super().__init__()
        self.net = mlp([obs_dim, *hidden, 2 * act_dim])
        self.log_std_offset = log_std_offset

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean, log_std = self.net(obs).chunk(2, dim=-1)
        return mean, (log_std + self.log_std_offset).clamp(LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """eps (B, A): one action per state; (B, N, A): N per state from one forward pass."""
        mean, log_std = self(obs)
        if eps.dim() > mean.dim():
            mean, log_std = mean.unsqueeze(-2), log_std.unsqueeze(-2)
        return squashed_gaussian(mean, log_std, eps)


def _orthogonal(rows: int, cols: int, gain: float) -> torch.Tensor:
    return nn.init.orthogonal_(torch.empty(rows, cols), gain=gain)


@torch.no_grad()
def orthogonal_init_(actor: TanhGaussianActor, critic: CriticEnsemble) -> None:
    """The Cal-QL code's init (JaxCQL/model.py): orthogonal weights of gain sqrt 2 on hidden
    layers and 1e-2 on the output, zero biases; per critic on CriticEnsemble's stacked weights."""
    linears = [m for m in actor.net if isinstance(m, nn.Linear)]
    for i, lin in enumerate(linears):
        gain = 1e-2 if i == len(linears) - 1 else math.sqrt(2.0)
        lin.weight.copy_(_orthogonal(lin.out_features, lin.in_features, gain))
        lin.bias.zero_()
    for i, (w, b) in enumerate(zip(critic.weights, critic.biases)):
        gain = 1e-2 if i == len(critic.weights) - 1 else math.sqrt(2.0)
        for k in range(w.shape[0]):  # w[k] is (in, out): nn.Linear's weight transposed
            w[k].copy_(_orthogonal(w.shape[2], w.shape[1], gain).T)
        b.zero_()


# ---------------------------------------------------------------------------------------------
# The learner.
# ---------------------------------------------------------------------------------------------
class SAC(CriticLearner):
    """SAC behind the harness' Agent interface: a temperature, critic and actor step per update."""

    has_critic = True
    learns_online = True
    box_from_replay = False
    demo_fraction: float | None = None
    """Share of each batch drawn from the demonstrations; None = uniform over one buffer."""
    needs_mc_return = False
    """True: batches must carry Batch.mc_return (Cal-QL)."""

    def __init__(
        self,
        config: SACConfig,
        obs_dim: int,
        act_dim: int,
        obs_mean: np.ndarray | None = None,
        obs_std: np.ndarray | None = None,
        box: Box | None = None,
        seed: int = 0,
        device: str = "cpu",
    ):
        self.cfg = config
        self.batch_size, self.gamma = config.batch_size, config.gamma
        self.device = torch.device(device)
        self.obs_dim, self.act_dim = obs_dim, act_dim
        torch.manual_seed(seed)
        self.actor = TanhGaussianActor(obs_dim, act_dim, config.hidden, config.log_std_offset)
        self.critic = CriticEnsemble(
            obs_dim + act_dim, config.hidden, config.n_critics, config.layer_norm
        )
        if config.orthogonal_init:
            orthogonal_init_(self.actor, self.critic)
        self.actor, self.critic = self.actor.to(self.device), self.critic.to(self.device)
        self._host_net = host_forward(self.actor.net)  # acting on one row: numpy, same weights
        self.critic_targ = copy.deepcopy(self.critic).requires_grad_(False)
        # alpha = 1 at the start (log 0): SB3's ent_coef "auto" and the Cal-QL code's Scalar(0.0).
        self.log_alpha = torch.zeros((), device=self.device, requires_grad=True)
        self.target_entropy = config.target_entropy_per_dim * act_dim
        self.demo_fraction = config.demo_fraction
        scale, bias = config.reward_units or TASK_UNITS
        self.reward_units = (float(scale), float(bias))
        self.q_affine = value_units(scale, bias, config.gamma)
        self.target_bounds = config.target_bounds  # given in the task's units, used in the critic's
        if config.target_bounds is not None and self.reward_units != TASK_UNITS:
            a, b = self.q_affine
            low, high = config.target_bounds
            self.target_bounds = (a * low + b, a * high + b)  # units: the bounds in Q'

        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=config.pi_lr, fused=True)
        self.q_opt = torch.optim.Adam(self.critic.parameters(), lr=config.q_lr, fused=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=config.pi_lr, fused=True)
        self._online: list[torch.Tensor] = list(self.critic.parameters())
        self._targets: list[torch.Tensor] = list(self.critic_targ.parameters())
        self._set_up(obs_dim, act_dim, obs_mean, obs_std, box, seed)
        self._last_pi = (torch.zeros((), device=self.device), torch.zeros((), device=self.device))

    # -- helpers ------------------------------------------------------------------------------
    def _noise(self, *shape: int) -> torch.Tensor:
        return torch.randn(shape, generator=self.gen, device=self.device)

    def _next_value(self, next_obs: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
        """V(s') for the target, one a' ~ pi(s') per row (no grad)."""
        a2, log_pi2 = self.actor.sample(next_obs, self._noise(next_obs.shape[0], self.act_dim))
        entropy_alpha = alpha if self.cfg.backup_entropy else torch.zeros_like(alpha)
        q_targ = self.critic_targ(next_obs, a2, target_pair(self.cfg.n_critics, self.gen))
        return soft_value(q_targ, log_pi2, entropy_alpha)

    def _critic_loss(self, obs, next_obs, batch: Batch, y) -> CriticLoss:
        """(loss, Q(s, a) of shape (2, B), extra metrics): the sum over critics of MSE(y, Q_i)."""
        q = self.critic(obs, batch.act)
        return ensemble_mse(q, y), q, {}

    # -- interface ----------------------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """tanh(mean) when not exploring; a sample of the squashed Gaussian when exploring. The
        actor's net on one row in numpy where it can be (algorithms/host_forward.py)."""
        out = policy_action(self._host_net, self.actor.net, obs, self.obs_mean, self.obs_std)
        mean, log_std = np.split(out, 2)
        u = mean
        if explore:
            log_std = np.clip(log_std + self.actor.log_std_offset, LOG_STD_MIN, LOG_STD_MAX)
            u = mean + np.exp(log_std) * self.np_rng.standard_normal(self.act_dim)
        return np.clip(np.tanh(u), -1.0, 1.0)

    @torch.no_grad()
    def q_value(self, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
        q = self.critic.q1(self.normalize(self._tensor(obs)), self._tensor(act)).cpu().numpy()
        a, b = self.q_affine
        return q if self.reward_units == TASK_UNITS else (q - b) / a  # units: back to Q

    def _in_task_units(self, metrics: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        a, b = self.q_affine  # units: Q metrics back to the task's
        return {k: (v - b) / a if Q_VALUED.fullmatch(k) else v for k, v in metrics.items()}

    def update(self, batch: Batch, want_metrics: bool = False) -> dict[str, torch.Tensor] | None:
        """One update on the batch in the learner's reward units; its Q metrics back in the
        task's. critic_loss, actor_loss (and cql_loss) stay in the critic's units."""
        if self.reward_units == TASK_UNITS:
            return self._update(batch, want_metrics)
        (scale, bias), (a, b) = self.reward_units, self.q_affine
        mc = None if batch.mc_return is None else a * batch.mc_return + b
        batch = batch._replace(rew=scale * batch.rew + bias, mc_return=mc)  # units: r', G'
        metrics = self._update(batch, want_metrics)
        return None if metrics is None else self._in_task_units(metrics)

    def _update(self, batch: Batch, want_metrics: bool) -> dict[str, torch.Tensor] | None:
        """SB3's order: temperature, critics, actor (on the stepped critics), then targets; the
        temperature and actor steps only every policy_delay-th update."""
        cfg = self.cfg
        obs, next_obs = self.normalize(batch.obs), self.normalize(batch.next_obs)
        actor_step = (self.updates + 1) % cfg.policy_delay == 0
        alpha = self.log_alpha.detach().exp()  # this update's alpha, before its own step
        if actor_step:
            pi, log_pi = self.actor.sample(obs, self._noise(obs.shape[0], self.act_dim))
            loss_alpha = temperature_loss(self.log_alpha, log_pi, self.target_entropy)
            clear_grads(self.alpha_opt)
            loss_alpha.backward()
            adam_step(self.alpha_opt)

        with torch.no_grad():
            v = self._next_value(next_obs, alpha)
            rew, done, bounds = batch.rew, batch.done, self.target_bounds
            y, y_raw = soft_td_target(rew, done, v, cfg.gamma, bounds)  # bound: before the loss
        loss_q, q, extra = self._critic_loss(obs, next_obs, batch, y)
        clear_grads(self.q_opt)
        loss_q.backward()
        adam_step(self.q_opt)
        self.q_window.add(q[:2])  # q1_*, q2_*: the first two critics of an ensemble

        if actor_step:
            self.critic.requires_grad_(False)  # the actor's gradient reaches only its actions
            loss_pi = sac_actor_loss(self.critic(obs, pi), log_pi, alpha, cfg.actor_q)
            self.critic.requires_grad_(True)
            clear_grads(self.pi_opt)
            loss_pi.backward()
            adam_step(self.pi_opt)
            self._last_pi = (loss_pi.detach(), -log_pi.detach().mean())
        polyak_update(self._targets, self._online, cfg.polyak)
        self.updates += 1

        if not want_metrics:
            return None
        return {
            "critic_loss": loss_q.detach(),
            "actor_loss": self._last_pi[0],
            "target_min": y_raw.min(),
            "target_max": y_raw.max(),
            "target_clip_frac": (y != y_raw).float().mean(),
            "alpha": alpha,
            "entropy": self._last_pi[1],
            **extra,
            **self.q_window.read(),
        }

    def pretrain_update(
        self, batch: Batch, want_metrics: bool = False
    ) -> dict[str, torch.Tensor] | None:
        """Pretraining is the online update on demonstration batches (Cal-QL's offline phase)."""
        return self.update(batch, want_metrics)

    @torch.no_grad()
    def diagnostics(self) -> dict[str, torch.Tensor]:
        """rand_q* on fresh pairs from the K = 1 box, exactly as TD3's; its own RNG."""
        n = self.cfg.diag_pairs
        rand_q = random_pair_q(self.critic, self.box_obs, self.box_act, n, self.diag_gen)
        return rand_q if self.reward_units == TASK_UNITS else self._in_task_units(rand_q)

    _NETS = ("actor", "critic", "critic_targ")
    _OPTIMISERS = ("pi_opt", "q_opt", "alpha_opt")

    def state_dict(self) -> dict:
        """Networks, optimisers, alpha, statistics, box, RNGs, Q window (critics.learner_state)."""
        state = learner_state(self, self._NETS, self._OPTIMISERS)
        last_pi = [x.cpu() for x in self._last_pi]
        return {**state, "log_alpha": self.log_alpha.detach().cpu(), "last_pi": last_pi}

    def load_state_dict(self, state: dict) -> None:
        load_learner_state(self, state, self._NETS, self._OPTIMISERS)
        with torch.no_grad():  # in place: alpha_opt holds this very tensor
            self.log_alpha.copy_(state["log_alpha"])
        if "last_pi" in state:  # a checkpoint from before policy_delay logged a fresh step
            loss, entropy = (x.to(self.device) for x in state["last_pi"])
            self._last_pi = (loss, entropy)
