"""What every critic learner here shares (TD3 and its presets, IBRL, SAC, RLPD, CQL, Cal-QL):
the critic ensemble, the target's random pair, the Polyak step, the sum of the critics' MSE, the
config checks, and the scaffolding around the networks (observation statistics, the box, the
RNG streams, the Q window) with what a checkpoint keeps of it. The thesis' maths stay in td3.py.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from algorithms.agent import Box, check_sizes
from algorithms.q_window import QWindow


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


def ensemble_mse(q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Sum over critics i of MSE(y, Q_i(s, a)); q is (critics, N)."""
    return ((q - y) ** 2).mean(dim=-1).sum()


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


class CriticLearner:
    """The scaffolding TD3 and SAC set up alike around their networks: observations are
    normalised by the data's statistics, the box is kept in the normalised space the critic sees,
    and three RNG streams keep exploration, updates and diagnostics apart (so measuring never
    changes training)."""

    device: torch.device

    def _set_up(
        self,
        obs_dim: int,
        act_dim: int,
        obs_mean: np.ndarray | None,
        obs_std: np.ndarray | None,
        box: Box | tuple[np.ndarray, ...] | None,
        seed: int,
    ) -> None:
        """Statistics (none: identity), box (none: [-1, 1] everywhere), update count, RNGs."""
        self.obs_mean = self._tensor(np.zeros(obs_dim) if obs_mean is None else obs_mean)
        self.obs_std = self._tensor(np.ones(obs_dim) if obs_std is None else obs_std)
        ones_o, ones_a = np.ones(obs_dim), np.ones(act_dim)
        self.set_box(*(box if box is not None else (-ones_o, ones_o, -ones_a, ones_a)))
        self.updates = 0
        self.np_rng = np.random.default_rng([seed, 1])  # exploration noise
        self.gen = torch.Generator(device=self.device).manual_seed(seed + 2)  # the updates' draws
        self.diag_gen = torch.Generator(device=self.device).manual_seed(seed + 3)  # diagnostics
        self.q_window = QWindow()  # batch Q extremes over every update since the last log

    def _tensor(self, x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)

    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs - self.obs_mean) / self.obs_std

    def set_box(self, obs_min, obs_max, act_min, act_max) -> None:
        """The demonstration box, given in raw observation space, kept in the normalised space the
        critic sees (normalisation is affine and increasing per dimension, so min/max map over)."""
        t = self._tensor
        self.box_obs = (self.normalize(t(obs_min)), self.normalize(t(obs_max)))
        self.box_act = (t(act_min), t(act_max))


def learner_state(agent: CriticLearner, nets: tuple[str, ...], optimisers: tuple[str, ...]) -> dict:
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
    agent: CriticLearner, state: dict, nets: tuple[str, ...], optimisers: tuple[str, ...]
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
