"""IBRL (Hu et al., RSS 2024): TD3 with a behaviour-cloning reference actor (read td3.py first).

A behaviour-cloning policy mu (algorithms/bc.py) is pretrained on the demonstrations and then
frozen; the RL actor pi (TD3, from scratch, the demonstrations in its replay buffer) and mu each
propose an action, and the critic picks between them, when acting and in the TD target:

    greedy: a* = argmax over {pi(s), mu(s)} of Q'(s, a)          (the authors' "ibrl")
    soft:   P(a* = mu(s)) = softmax(beta [Q'(s, pi(s)), Q'(s, mu(s))])_mu   ("ibrl_soft")

with Q' the min over a random pair of the target critics. `grep -n "IBRL[:]"
algorithms/ibrl.py` prints the whole contribution over TD3. The critic ensemble, LayerNorm,
actor dropout and the min-over-critics actor loss are TD3Config options (td3.py), so
`td3[n_critics=5,layer_norm=true]` is a variant like any other, and `ibrl[target_bounds=[0,1]]`
carries the thesis' bound.

Defaults: the authors' state-based robomimic settings (hengyuan-hu/ibrl, release/cfgs/
robomimic_rl/can_state_ibrl.yaml over rl/q_agent.py QAgentConfig, rl/critic.py MultiFcQConfig,
rl/actor.py FcActorConfig, train_rl.py MainConfig; the BC policy from robomimic_bc/
can_state.yaml), field by field below. Left out, and why: n-step returns (their nstep 3; every
learner here bootstraps one step), the 3-frame state stack (the harness' observation is the
task's), the exploration noise on the actor's own action in its loss (DrQ-v2's habit; TD3's
pi(s) here), and the 40 warm-up episodes from mu before learning (here mu acts until the first
RL update: with the cell's update_after steps that is the warm-up). Test episodes are
deterministic here as for every learner: the greedy choice on the min over all target critics
(the authors evaluate the soft choice and log the greedy one beside it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch

from algorithms.agent import Batch, Box
from algorithms.bc import BC, BCConfig
from algorithms.critics import target_pair
from algorithms.td3 import TD3, TD3Config


@dataclass(frozen=True)
class IBRLConfig(TD3Config):
    """TD3's settings with the IBRL authors' state-based robomimic values, and IBRL's own."""

    hidden: tuple[int, ...] = (1024, 1024, 1024)
    """Actor and critics: MultiFcQConfig / FcActorConfig num_layer 3, hidden_dim 1024."""
    pi_lr: float = 1e-4
    """QAgentConfig lr 1e-4 (actor and critic alike)."""
    q_lr: float = 1e-4
    """QAgentConfig lr 1e-4."""
    batch_size: int = 256
    """MainConfig batch_size 256."""
    polyak: float = 0.99
    """critic_target_tau 0.01, for the actor's target too."""
    act_noise: float = 0.1
    """stddev_max 0.1 (stddev_min is capped at it: a constant 0.1)."""
    target_noise: float = 0.1
    """The same stddev on the target actor's action."""
    noise_clip: float = 0.3
    """stddev_clip 0.3."""
    policy_delay: int = 5
    """The actor steps once per num_critic_update 5 critic steps."""
    n_critics: int = 5
    """state_critic num_q 5 (the target over a random pair: num_k 2)."""
    layer_norm: bool = True
    """state_critic layer_norm 1."""
    actor_dropout: float = 0.5
    """state_actor dropout 0.5."""
    actor_q: Literal["q1", "min"] = "min"
    """The actor maximises the min over all critics (_compute_actor_loss)."""
    updates_per_step: float | None = 2.5
    """num_critic_update 5 every update_freq 2 env steps."""
    choice: Literal["soft", "greedy"] = "soft"  # IBRL: how the critic picks
    """act_method ibrl_soft (the robomimic configs), or the greedy ibrl."""
    beta: float = 10.0
    """soft_ibrl_beta 10: the soft choice's inverse temperature."""
    bc_hidden: tuple[int, ...] = (1024, 1024, 1024)
    """The BC policy: robomimic_bc/can_state.yaml hidden_dim 1024, num_layer 3."""
    bc_dropout: float = 0.5
    """The BC policy's dropout 0.5 (can_state.yaml)."""
    bc_lr: float = 1e-4
    """The BC policy's Adam learning rate (as the RL agent's lr; train_bc.py's own not checked)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.beta <= 0:
            raise ValueError(f"beta must be > 0, got {self.beta}")


# ---------------------------------------------------------------------------------------------
# The maths, as a pure function.
# ---------------------------------------------------------------------------------------------
def takes_reference(q_rl, q_bc, beta: float | None = None, u=None):
    """Per row, True where mu's action is chosen: greedy (beta None) where Q(s, mu(s)) >
    Q(s, pi(s)) (a tie keeps pi, as argmax does); soft where u < sigmoid(beta (Q_mu - Q_pi)),
    which is softmax(beta [Q_pi, Q_mu])'s mu entry, for u ~ U[0, 1)."""
    if beta is None:
        return q_bc > q_rl  # IBRL: the greedy pick
    return u < torch.sigmoid(beta * (q_bc - q_rl))  # IBRL: the soft pick


# ---------------------------------------------------------------------------------------------
# The learner.
# ---------------------------------------------------------------------------------------------
class IBRL(TD3):
    """TD3 whose actions and targets choose between pi and a frozen BC reference mu."""

    def __init__(
        self,
        config: IBRLConfig,
        obs_dim: int,
        act_dim: int,
        obs_mean: np.ndarray | None = None,
        obs_std: np.ndarray | None = None,
        box: Box | None = None,
        seed: int = 0,
        device: str = "cpu",
    ):
        super().__init__(config, obs_dim, act_dim, obs_mean, obs_std, box, seed=seed, device=device)
        self.cfg: IBRLConfig = config
        bc = BCConfig(
            hidden=config.bc_hidden,
            lr=config.bc_lr,
            batch_size=config.batch_size,
            gamma=config.gamma,
            dropout=config.bc_dropout,
        )
        mu = BC(bc, obs_dim, act_dim, obs_mean, obs_std, box, seed=seed + 4, device=device)
        self.reference = mu  # IBRL: the behaviour-cloning reference actor
        self._bootstrap_bc = torch.zeros((), device=self.device)
        self._acts = [0, 0]  # explored actions since the last log: [all, mu's]

    def _q_pair_min(self, obs, a_rl, a_bc, pair) -> tuple[torch.Tensor, torch.Tensor]:
        """Q'(s, pi) and Q'(s, mu) per row: min over the target critics in `pair` (None: all)."""
        q = self.critic_targ(torch.cat([obs, obs]), torch.cat([a_rl, a_bc]), pair)
        q = q.min(dim=0).values
        return q[: obs.shape[0]], q[obs.shape[0] :]

    # -- interface ----------------------------------------------------------------------------
    def pretrain_update(
        self, batch: Batch, want_metrics: bool = False
    ) -> dict[str, torch.Tensor] | None:
        """Pretraining trains mu alone (MSE on the demonstrations); pi and Q start online."""
        m = self.reference.update(batch, want_metrics)  # IBRL: pretraining trains mu
        return None if m is None else {"bc_loss": m["actor_loss"]}

    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """Explore: pi(s) + noise against mu(s), the soft (or greedy) pick on a random target
        pair, its draws from the exploration RNG. Test: the greedy pick on the min over all
        target critics (no randomness). mu alone until the first RL update."""
        mu = self.reference.act(obs, explore=False)  # mu(s), no noise
        if self.updates == 0:
            return mu
        a_rl = super().act(obs, explore)  # TD3's pi(s) (+ its noise, clipped)
        o = self.normalize(torch.as_tensor(obs, dtype=torch.float32, device=self.device))[None]
        a_rl_t, a_bc = (
            torch.as_tensor(a, dtype=torch.float32, device=self.device)[None] for a in (a_rl, mu)
        )
        pair = None
        if explore and self.cfg.n_critics > 2:
            pair = torch.as_tensor(self.np_rng.permutation(self.cfg.n_critics)[:2])
        q_rl, q_bc = self._q_pair_min(o, a_rl_t, a_bc, pair)
        soft = explore and self.cfg.choice == "soft"
        u = torch.tensor([self.np_rng.random()], device=self.device) if soft else None
        pick = takes_reference(q_rl, q_bc, self.cfg.beta if soft else None, u)  # IBRL: acting
        if explore:
            self._acts[0] += 1
            self._acts[1] += int(pick[0])
        return mu if bool(pick[0]) else a_rl

    def _next_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        """The target's a' is the pick between TD3's smoothed pi'(s') and mu(s')."""
        a_rl = super()._next_action(next_obs)  # pi' in training mode: dropout on, as theirs
        a_bc = self.reference.policy(next_obs)
        pair = target_pair(self.cfg.n_critics, self.gen)
        q_rl, q_bc = self._q_pair_min(next_obs, a_rl, a_bc, pair)
        soft = self.cfg.choice == "soft"
        u = torch.rand(q_rl.shape, generator=self.gen, device=self.device) if soft else None
        pick = takes_reference(q_rl, q_bc, self.cfg.beta if soft else None, u)  # IBRL: target
        self._bootstrap_bc = pick.float().mean()
        return torch.where(pick[:, None], a_bc, a_rl)  # IBRL: a' = the picked action

    def update(self, batch: Batch, want_metrics: bool = False) -> dict[str, torch.Tensor] | None:
        m = super().update(batch, want_metrics)
        if m is None:
            return None
        all_acts, bc_acts = self._acts
        m["ibrl_target_mu"] = self._bootstrap_bc  # share of target rows bootstrapped from mu
        if all_acts:  # share of explored actions that were mu's since the last log
            m["ibrl_act_mu"] = torch.tensor(bc_acts / all_acts)
        self._acts = [0, 0]
        return m

    def state_dict(self) -> dict:
        """TD3's state, mu's, and the acting counts. Dropout draws from torch's global RNG,
        which the harness checkpoints beside the learner (training.py's torch_rng)."""
        return {
            **super().state_dict(),
            "reference": self.reference.state_dict(),
            "bootstrap_bc": self._bootstrap_bc.cpu(),
            "acts": list(self._acts),
        }

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.reference.load_state_dict(state["reference"])
        self._bootstrap_bc = state["bootstrap_bc"].to(self.device)
        self._acts = list(state["acts"])
