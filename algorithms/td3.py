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
`actor_loss`, `sample_box`) tested on hand-computed numbers; `TD3` wires them together.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from algorithms.adam_step import adam_step, clear_grads
from algorithms.agent import Batch, check_sizes
from algorithms.host_forward import host_forward, policy_action
from algorithms.q_window import QWindow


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


def check_critic_settings(cfg) -> None:
    """The checks every critic learner's config shares (TD3Config, sac.SACConfig)."""
    if cfg.n_critics < 2:
        raise ValueError(
            f"n_critics must be >= 2 (the target's min is over a pair), got {cfg.n_critics}"
        )
    if cfg.updates_per_step is not None and cfg.updates_per_step < 0:
        raise ValueError(f"updates_per_step must be >= 0 (or null), got {cfg.updates_per_step}")
    if not 0.0 <= cfg.polyak <= 1.0 or not 0.0 <= cfg.gamma < 1.0:
        raise ValueError("need 0 <= polyak <= 1 and 0 <= gamma < 1")
    if cfg.target_bounds is not None and (
        len(cfg.target_bounds) != 2 or cfg.target_bounds[0] > cfg.target_bounds[1]
    ):
        raise ValueError(
            f"target_bounds must be [low, high] with low <= high, got {cfg.target_bounds}"
        )
    check_sizes(cfg)
    if cfg.pi_lr <= 0 or cfg.q_lr <= 0:
        raise ValueError(f"pi_lr and q_lr must be > 0, got {cfg.pi_lr} and {cfg.q_lr}")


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
    loss = ((q - y) ** 2).mean(dim=-1).sum()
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


def learner_state(agent, nets: tuple[str, ...], optimisers: tuple[str, ...]) -> dict:
    """What every critic learner here checkpoints: its named networks and optimisers, the
    observation statistics, the box, the update count, all RNGs and the Q window."""
    return {
        **{name: getattr(agent, name).state_dict() for name in (*nets, *optimisers)},
        "obs_mean": agent.obs_mean.cpu(),
        "obs_std": agent.obs_std.cpu(),
        "box": [x.cpu() for x in (*agent.box_obs, *agent.box_act)],
        "updates": agent.updates,
        "np_rng": agent.np_rng.bit_generator.state,
        "gen": agent.gen.get_state(),
        "diag_gen": agent.diag_gen.get_state(),
        "q_window": agent.q_window.state_dict(),
    }


def load_learner_state(
    agent, state: dict, nets: tuple[str, ...], optimisers: tuple[str, ...]
) -> None:
    """Restore what learner_state saved, onto the agent's device."""
    for name in nets:
        getattr(agent, name).load_state_dict(state[name])
    for name in optimisers:  # an optimiser keeps the given tensors: copy, never share
        getattr(agent, name).load_state_dict(copy.deepcopy(state[name]))
    d = agent.device
    agent.obs_mean, agent.obs_std = state["obs_mean"].to(d), state["obs_std"].to(d)
    b = [x.to(d) for x in state["box"]]
    agent.box_obs, agent.box_act = (b[0], b[1]), (b[2], b[3])
    agent.updates = int(state["updates"])
    agent.np_rng.bit_generator.state = state["np_rng"]
    agent.gen.set_state(state["gen"])
    agent.diag_gen.set_state(state["diag_gen"])
    agent.q_window.load_state_dict(state.get("q_window"), d)


def target_pair(n: int, generator: torch.Generator) -> torch.Tensor | None:
    """The critics the target's min is over: None (all) for a twin, else a random pair of the n,
    one pair per update for the whole batch (REDQ; RLPD's subsample_ensemble, IBRL's forward_k)."""
    if n == 2:
        return None  # no draw: a twin's RNG streams stay what they were
    return torch.randperm(n, generator=generator, device=generator.device)[:2]


@torch.no_grad()
def polyak_update(targets: list[torch.Tensor], sources: list[torch.Tensor], polyak: float) -> None:
    """theta' <- polyak * theta' + (1 - polyak) * theta, in place, all tensors at once. Under
    no_grad: an in-place op with a source that requires grad would record itself on the target,
    each update chaining a node onto the last (~4 KB a BTD3 update, held to the end)."""
    torch._foreach_lerp_(targets, sources, 1.0 - polyak)


# ---------------------------------------------------------------------------------------------
# Networks.
# ---------------------------------------------------------------------------------------------
def mlp(sizes: list[int], out_act: nn.Module | None = None, dropout: float = 0.0) -> nn.Sequential:
    """Linear layers with ReLU between them; `dropout` > 0 adds nn.Dropout after each hidden ReLU
    (active only in the module's training mode)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


@contextlib.contextmanager
def eval_mode(module: nn.Module) -> Iterator[nn.Module]:
    """The module in eval mode for the block (no dropout while acting), then as it was. A module
    without dropout is left alone: switching modes walks every submodule (~0.1 ms an action)."""
    if not any(isinstance(m, nn.Dropout) for m in module.modules()):
        yield module
        return
    was_training = module.training
    module.eval()
    try:
        yield module
    finally:
        module.train(was_training)


class CriticEnsemble(nn.Module):
    """n critics in one module: weights stacked as (n, in, out) so one batched matmul serves all
    (TD3's twin: n = 2, about 1.2-1.4x faster than two modules on CPU, same numbers to fp32
    round-off). `layer_norm`: LayerNorm after each hidden layer, before the ReLU, with each
    critic's own gain and bias (RLPD's and IBRL's critics)."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...], n: int = 2, layer_norm: bool = False):
        super().__init__()
        sizes = [in_dim, *hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            bound = fan_in**-0.5  # nn.Linear's default init, per critic
            self.weights.append(
                nn.Parameter(torch.empty(n, fan_in, fan_out).uniform_(-bound, bound))
            )
            self.biases.append(nn.Parameter(torch.empty(n, 1, fan_out).uniform_(-bound, bound)))
        self.ln_gains = nn.ParameterList()
        self.ln_biases = nn.ParameterList()
        if layer_norm:
            for width in hidden:
                self.ln_gains.append(nn.Parameter(torch.ones(n, 1, width)))
                self.ln_biases.append(nn.Parameter(torch.zeros(n, 1, width)))

    def _hidden(self, x: torch.Tensor, i: int, members) -> torch.Tensor:
        """LayerNorm (if on) and ReLU after hidden layer i, for the critics in `members`."""
        if len(self.ln_gains):
            g, b = self.ln_gains[i], self.ln_biases[i]
            if members is not None:
                g, b = g[members], b[members]
            x = F.layer_norm(x, x.shape[-1:]) * g + b
        return torch.relu(x)

    def forward(
        self, obs: torch.Tensor, act: torch.Tensor, members: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Q_i(s, a) of every critic, shape (n, N); `members` (indices): only those critics."""
        n = self.weights[0].shape[0] if members is None else len(members)
        x = torch.cat([obs, act], dim=-1).unsqueeze(0).expand(n, -1, -1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if members is not None:
                w, b = w[members], b[members]
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = self._hidden(x, i, members)
        return x.squeeze(-1)

    def q1(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """Q_1(s, a) with the critic's weights detached: the actor's gradient reaches only `act`."""
        x = torch.cat([obs, act], dim=-1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.addmm(b[0].detach(), x, w[0].detach())
            if i < last:
                if len(self.ln_gains):
                    g, c = self.ln_gains[i][0].detach(), self.ln_biases[i][0].detach()
                    x = F.layer_norm(x, x.shape[-1:]) * g + c
                x = torch.relu(x)
        return x.squeeze(-1)


# ---------------------------------------------------------------------------------------------
# The learner.
# ---------------------------------------------------------------------------------------------
class TD3:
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
        t = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)  # noqa: E731
        self.obs_mean = t(np.zeros(obs_dim) if obs_mean is None else obs_mean)
        self.obs_std = t(np.ones(obs_dim) if obs_std is None else obs_std)
        self.set_box(
            *(
                box
                if box is not None
                else (-np.ones(obs_dim), np.ones(obs_dim), -np.ones(act_dim), np.ones(act_dim))
            )
        )
        self.updates = 0
        self.np_rng = np.random.default_rng([seed, 1])  # exploration noise
        self.gen = torch.Generator(device=self.device).manual_seed(
            seed + 2
        )  # target noise and random pairs
        self.diag_gen = torch.Generator(device=self.device).manual_seed(
            seed + 3
        )  # diagnostics only
        self._last_pi_loss = torch.zeros((), device=self.device)
        self._n_random = config.n_random or config.batch_size
        self.q_window = QWindow()  # batch Q extremes over every update since the last log

    # -- helpers ------------------------------------------------------------------------------
    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs - self.obs_mean) / self.obs_std

    def set_box(self, obs_min, obs_max, act_min, act_max) -> None:
        """The demonstration box, given in raw observation space, kept in the normalised space the
        critic sees (normalisation is affine and increasing per dimension, so min/max map over)."""
        t = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)  # noqa: E731
        self.box_obs = (self.normalize(t(obs_min)), self.normalize(t(obs_max)))
        self.box_act = (t(act_min), t(act_max))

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
