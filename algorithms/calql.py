"""CQL(H) and Cal-QL: one learner over SAC, two presets (read sac.py first).

CQL (Kumar et al. 2020) adds to SAC's critic loss, per critic, alpha_cql * mean_s [logsumexp_j
(Q(s, a_j) - log mu(a_j)) - Q(s, a_data)] over N actions from U([-1, 1]^|A|), N from pi(.|s)
and N from pi(.|s'), all scored at s and importance-weighted by their own densities mu: it
pushes Q down on the policy's and random actions and up on the data's. Cal-QL (Nakamoto et al.,
NeurIPS 2023) floors the policy actions' Q in that logsumexp at the data's discounted
Monte-Carlo return mc_return(s): the push stops once Q_pi is as low as what the data earned, so
values stay calibrated for online fine-tuning. As in the authors' code (nakamotoo/Cal-QL,
JaxCQL/conservative_sac.py, `enable_calql`), the floor is the only difference: `cql` and
`calql` are presets of one learner here too, and the same learner runs online (calibration on).

Why a file of its own rather than inside sac.py: sac.py stays plain SAC (what the SB3
comparison checks), and `grep -n "CQL[:]" algorithms/calql.py` prints CQL's whole contribution
over SAC, `grep -n "CalQL[:]"` Cal-QL's over CQL, and nothing else (tests/test_calql_math.py
pins both). Defaults are the authors' Adroit (manipulation) settings, field by field with the
source; CORL's algorithms/finetune/cal_ql.py and configs/finetune/cal_ql/*/cloned_v1.yaml agree
on each unless a field says otherwise. Left out: the Lagrange form (AntMaze only), the CQL
temperature (1 in both) and the diff clip (none in the authors' code).

The authors' reward units (`binary_reward_units`; sac.py maps them, `grep -n "units[:]"` in both
files): both of their scripts turn the binary reward into {-5, +5} before anything learns from
it, and the CQL term is in units of Q,
so the units set its weight against the TD error. On the 0/1 reward, terminal on success (lift,
can; AntMaze's reward too), r' = 10 r - 5 makes every value Q' = A Q + B = 505 Q - 500 exactly
(value_units; no entropy in the target): the same Bellman equation, while the CQL term, read in
the task's units, becomes (alpha / A) [logsumexp_j (A Q_j - log mu_j) / A - Q_data]: 1/505 of
the weight, at a log-sum-exp temperature of 1/505 (near a hard max over the sampled actions).
The critics learn in those units; every Q that leaves the learner (metrics, q_value,
diagnostics), target_bounds and the mc_return floor are in the task's. One departure: a row
after a demo's last success (the fixed-length generated demos) gets the floor A G + B = B, the
value of never succeeding, where the authors' code sums the scaled rewards up to the
trajectory's end (-5 (1 - gamma^k) / (1 - gamma) for k rows left, not a lower bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import torch

from algorithms.agent import Batch, Box
from algorithms.critics import ensemble_mse, target_pair
from algorithms.sac import SAC, CriticLoss, SACConfig


@dataclass(frozen=True)
class CQLConfig(SACConfig):
    """SAC's settings with the Cal-QL authors' Adroit values, and CQL's own."""

    pi_lr: float = 1e-4
    """Actor and temperature learning rate: the authors' policy_lr 1e-4 (CORL's Adroit: 1e-4)."""
    backup_entropy: bool = False
    """No entropy term in the target: the authors' backup_entropy False (CORL: False)."""
    log_std_offset: float = -1.0
    """The authors' policy_log_std_offset -1 (the code also learns a scalar scale and offset on
    the log std; the head's own weights and bias span the same, so they are left out)."""
    orthogonal_init: bool = True
    """The authors' orthogonal_init True (CORL: True)."""
    cql_alpha: float = 1.0  # CQL: the weight of the conservative term
    """Weight of the CQL term: scripts/run_adroit.sh's cql_min_q_weight 1.0 (5.0 is AntMaze's);
    CORL's Adroit cql_alpha 1.0; the same offline and online, as in both."""
    n_actions: int = 10  # CQL: actions per state and source
    """Actions sampled per state from each of U, pi(.|s), pi(.|s'): cql_n_actions 10 (CORL: 10)."""
    max_target_backup: bool = True
    """Target from the best of n_actions a' ~ pi(s') (max over them of min_i Q'_i): the authors'
    cql_max_target_backup True (CORL's Adroit configs: true)."""
    calibrated: bool = False  # CalQL: the switch
    """Floor the policy actions' Q in the CQL term at Batch.mc_return (Cal-QL's enable_calql)."""
    demo_fraction: float | None = 0.5
    """Share of each batch from the demonstrations once online, the rest from online data:
    run_adroit.sh's mixing_ratio 0.5 (CORL: 0.5), for cql too (the authors' one script switches
    only the floor). The harness loop honours it; None = uniform."""
    binary_reward_units: tuple[float, float] = (10.0, -5.0)  # units: the authors' scale, bias
    """The authors' (reward_scale, reward_bias) for the 0/1 reward, terminal on success, that
    for_task fills into reward_units (sac.py): run_antmaze.sh's 10 and -5 on AntMaze's {0, 1}
    (run_adroit.sh's 10 and +5 on Adroit's {-1, 0}: both make the binary reward {-5, +5})."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.cql_alpha < 0 or self.n_actions < 1:
            got = f"{self.cql_alpha}, {self.n_actions}"
            raise ValueError(f"need cql_alpha >= 0 and n_actions >= 1, got {got}")
        if self.max_target_backup and self.backup_entropy:
            raise ValueError("max_target_backup takes no entropy term: set backup_entropy false")


PRESETS: dict[str, dict] = {
    "cql": {},
    "calql": {"calibrated": True},  # CalQL: CQL with the floor on
}


def preset(name: str, **overrides) -> CQLConfig:
    return replace(CQLConfig(**PRESETS[name]), **overrides)


# ---------------------------------------------------------------------------------------------
# The maths, as pure functions.
# ---------------------------------------------------------------------------------------------
def max_backup_value(q_targ):
    """max_j min_i Q'_i(s', a'_j) over N sampled a'_j; q_targ is (2, B, N)."""
    return torch.min(q_targ[0], q_targ[1]).max(dim=-1).values  # CQL: the max backup


def cql_penalty(q_data, q_rand, q_cur, log_pi_cur, q_next, log_pi_next, act_dim: int):
    """Per critic, mean_s [logsumexp_j (Q(s, a_j) - log mu(a_j)) - Q(s, a_data)], shape (2,).
    q_data (2, B); q_rand, q_cur, q_next (2, B, N), all at s, for a_j from U([-1, 1]^|A|)
    (log mu = |A| log 0.5), pi(.|s) and pi(.|s'); log_pi_cur, log_pi_next (B, N) their log mu."""
    log_uniform = act_dim * math.log(0.5)
    scores = [q_rand - log_uniform, q_cur - log_pi_cur, q_next - log_pi_next]  # CQL: weighted
    return (torch.logsumexp(torch.cat(scores, -1), -1) - q_data).mean(-1)  # CQL: minus Q(s, a_data)


def calibrate(q_pi, mc_return):
    """max(Q(s, a_pi), mc_return(s)): Cal-QL's floor; q_pi (2, B, N), mc_return (B,)."""
    return torch.maximum(q_pi, mc_return.unsqueeze(-1))  # CalQL: the floor at the MC return


# ---------------------------------------------------------------------------------------------
# The learner.
# ---------------------------------------------------------------------------------------------
class CQL(SAC):
    """SAC with CQL's critic term and max backup; Cal-QL where config.calibrated."""

    def __init__(
        self,
        config: CQLConfig,
        obs_dim: int,
        act_dim: int,
        obs_mean=None,
        obs_std=None,
        box: Box | None = None,
        seed: int = 0,
        device: str = "cpu",
    ):
        super().__init__(config, obs_dim, act_dim, obs_mean, obs_std, box, seed=seed, device=device)
        self.cfg: CQLConfig = config
        self.needs_mc_return = config.calibrated  # CalQL: batches must carry mc_return

    def _next_value(self, next_obs: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
        if not self.cfg.max_target_backup:
            return super()._next_value(next_obs, alpha)
        b, n = next_obs.shape[0], self.cfg.n_actions
        a2, _ = self.actor.sample(next_obs, self._noise(b, n, self.act_dim))  # CQL: N a' ~ pi(s')
        pair = target_pair(self.cfg.n_critics, self.gen)
        q = self.critic_targ(next_obs.repeat_interleave(n, dim=0), a2.reshape(b * n, -1), pair)
        return max_backup_value(q.view(2, b, n))  # CQL: the best of them

    def _critic_loss(self, obs, next_obs, batch: Batch, y) -> CriticLoss:
        """One batched critic pass over (s, a_data) and the 3N sampled actions at each s."""
        cfg, (b, n, a_dim) = self.cfg, (obs.shape[0], self.cfg.n_actions, self.act_dim)
        with torch.no_grad():  # the CQL term trains the critics only (as in both codes)
            u = torch.rand((b, n, a_dim), generator=self.gen, device=self.device)
            a_rand = 2 * u - 1  # CQL: uniform actions
            a_cur, log_pi_cur = self.actor.sample(obs, self._noise(b, n, a_dim))  # CQL: pi(.|s)
            a_next, log_pi_next = self.actor.sample(next_obs, self._noise(b, n, a_dim))  # CQL: s'
        sampled = torch.stack([a_rand, a_cur, a_next], dim=1).reshape(b * 3 * n, a_dim)
        obs_all = torch.cat([obs, obs.repeat_interleave(3 * n, dim=0)])
        q_all = self.critic(obs_all, torch.cat([batch.act, sampled]))
        k = q_all.shape[0]  # critics
        q, (q_rand, q_cur, q_next) = q_all[:, :b], q_all[:, b:].view(k, b, 3, n).unbind(dim=2)
        extra = {}
        if cfg.calibrated:
            if batch.mc_return is None:
                raise ValueError("calql needs Batch.mc_return (the data's discounted returns)")
            mc = batch.mc_return
            below = torch.cat([q_cur, q_next], -1).detach() < mc.unsqueeze(-1)
            extra["calql_floor_frac"] = below.float().mean()  # the authors' bound_rate
            q_cur, q_next = calibrate(q_cur, mc), calibrate(q_next, mc)  # CalQL: floored
        penalty = cql_penalty(q, q_rand, q_cur, log_pi_cur, q_next, log_pi_next, a_dim)  # CQL:
        conservative = cfg.cql_alpha * penalty.sum()  # CQL: summed over critics
        extra["cql_loss"] = conservative.detach()
        return ensemble_mse(q, y) + conservative, q, extra  # CQL: added to the TD loss
