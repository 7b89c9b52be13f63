"""Metric names and their meaning (the one place they are documented), and the crash-safe
writer. The run folder's `metrics.csv` is tidy: one row per (step, metric), with the phase,
gradient step, env step and episode at which it was measured. Rows are appended and flushed at
every log interval, so a killed run keeps all it logged; on resume the file is cut back to the
checkpoint's offset so a resumed run's metrics equal an uninterrupted run's.
"""

from __future__ import annotations

import math
from pathlib import Path

from harness import store
from harness.errors import HarnessError
from harness.store import METRIC_COLUMNS

COLUMNS, PHASES = METRIC_COLUMNS, store.PHASES  # the run store's format (harness/store.py)

# name -> meaning. Q values are the critics' outputs on normalised observations.
METRICS: dict[str, str] = {
    # On replay batches: the q* values reduce over every update since the previous log (as the
    # thesis' figures, Spinning Up's epoch statistics, do; algorithms/q_window.py); the rest are
    # the logged update's own batch. Pretraining batches are all demonstrations; online ones are
    # uniform over the buffer, or a learner's demo_fraction of demonstrations (cql, calql, rlpd:
    # half). An ensemble (rlpd: 10 critics, ibrl: 5) reports its first two critics as 1 and 2.
    "q1_min": (
        "min of critic 1's Q(s, a) over the batches of every update since the last log "
        "(thesis Fig. 7-1)"
    ),
    "q1_max": "max of critic 1's Q(s, a) over those batches (Fig. 7-1)",
    "q1_mean": "mean of critic 1's batch-mean Q(s, a) over those updates (Fig. 7-2)",
    "q2_min": "as q1_min, critic 2",
    "q2_max": "as q1_max, critic 2",
    "q2_mean": "as q1_mean, critic 2",
    "critic_loss": (
        "the critic loss minimised at this step "
        "(sum over both critics; UBTD3 includes the random-pair term)"
    ),
    "actor_loss": "the latest actor loss (-mean Q1(s, pi(s)); TD3+BC adds the BC term)",
    "target_min": (
        "min over the logged update's batch of the TD target "
        "r + gamma (1 - d) min_i Q'_i(s', a~), before clipping"
    ),
    "target_max": "max of the TD target before clipping",
    "target_clip_frac": "fraction of the batch's TD targets changed by BTD3's clipping (0 for td3)",
    "random_loss": "UBTD3 only: sum over critics of MSE(y^, Q_i(s^, a^)) on the random pairs",
    # SAC and its presets (sac, rlpd, cql, calql: algorithms/sac.py, calql.py). Their critic_loss,
    # actor_loss (mean of alpha log pi(a|s) - min_i Q_i(s, a)) and target_* are as above, the
    # target being r + gamma (1 - d) V(s') with V SAC's soft value (cql, calql: the max over
    # n_actions a' ~ pi(s') of min_i Q'_i, no entropy term); their critic_loss includes the CQL
    # term. They learn in their authors' reward units (learner.reward_units: Q' = A Q + B; on
    # lift and can A = 505 for cql and calql, 100 for rlpd, 1 for sac): their Q metrics are
    # mapped back to the task's units, while
    # critic_loss and cql_loss stay in the critic's own (the TD part A^2 times the task's),
    # actor_loss too (-Q' + alpha log pi), and alpha weighs the entropy against Q' (alpha / A
    # against Q in the task's units).
    "alpha": "SAC's temperature used in the logged update (before its own step on log alpha)",
    "entropy": "-mean log pi(a|s) over the batch for a ~ pi(s): the policy's entropy estimate",
    "cql_loss": (
        "cql, calql: the conservative term added to the critic loss, cql_alpha x the sum over "
        "critics of mean_s [logsumexp_j (Q(s, a_j) - log mu(a_j)) - Q(s, a_data)]"
    ),
    "calql_floor_frac": (
        "calql: fraction of the CQL term's policy-action values Q(s, a), a ~ pi(.|s) and "
        "pi(.|s'), below the row's mc_return, i.e. raised to it by Cal-QL's floor "
        "(the authors' bound_rate)"
    ),
    # IBRL (algorithms/ibrl.py): TD3's metrics online, with these.
    "bc_loss": "ibrl, pretraining: MSE of the behaviour-cloning reference actor mu on the batch",
    "ibrl_target_mu": (
        "ibrl: share of the logged update's TD-target rows whose a' is mu(s') rather than "
        "pi'(s'), the critic's pick (the authors' bootstrap_bc)"
    ),
    "ibrl_act_mu": (
        "ibrl: share of the exploring env steps since the last log that took mu's action "
        "(the authors' bc_act)"
    ),
    # On random pairs drawn uniformly from the demonstrations' box itself (K = 1, whatever the
    # cell's k_state/k_action, so every cell is measured on the same box; every algorithm,
    # Fig. 7-3).
    "rand_q1_min": "min of critic 1's Q on diag_pairs fresh random box pairs",
    "rand_q1_max": "max of critic 1's Q on random box pairs",
    "rand_q1_mean": "mean of critic 1's Q on random box pairs",
    "rand_q2_min": "as rand_q1_min, critic 2",
    "rand_q2_max": "as rand_q1_max, critic 2",
    "rand_q2_mean": "as rand_q1_mean, critic 2",
    # Training episodes (phase online, logged at each episode's end).
    "train_return": "return of the training episode (exploration noise on); counted as eval_return",
    "train_success": "1 if the training episode ended by holding success for hold_steps",
    "train_length": "steps in the training episode",
    # Evaluation (phase eval: after pretraining, every eval_every training episodes and/or every
    # eval_every_steps online env steps).
    "eval_return": (
        "mean return over eval_episodes deterministic episodes (Fig. 7-4): "
        "the number of success steps, so hold_steps for an episode that lifts and holds at once; "
        "an interrupted hold (success, a drop, success again) counts every success step "
        "and can exceed hold_steps, up to horizon"
    ),
    "eval_success": "fraction of evaluation episodes that held success for hold_steps",
    "eval_length": "mean evaluation episode length",
    "bias_mean": (
        "mean over evaluation steps of Q1(s_t, pi(s_t)) - G_t, "
        "G_t the realised discounted return (terminal on success, 0 past a truncation)"
    ),
    "bias_std": "std of that estimation bias over evaluation steps",
    # Speed (phase online, logged at episode ends).
    "env_steps_per_s": (
        "env steps per wall-clock second since the last episode end (updates included)"
    ),
}


def format_value(x: float) -> str:
    """repr keeps every bit of a float64, so resumed and straight runs compare exactly."""
    return (
        repr(float(x))
        if math.isfinite(x)
        else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))
    )


class MetricsWriter:
    """Appends tidy rows to a CSV, flushed at every `flush()`."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._fh = open(self.path, "a", buffering=1 << 16)  # noqa: SIM115 (kept open for the run)
        if new:
            self._fh.write(",".join(COLUMNS) + "\n")
            self._fh.flush()
        self._rows: list[str] = []
        self.header_length = len(",".join(COLUMNS)) + 1

    def log(
        self, phase: str, grad_step: int, env_step: int, episode: int, values: dict[str, float]
    ) -> None:
        for name, value in values.items():
            self._rows.append(
                f"{phase},{grad_step},{env_step},{episode},{name},{format_value(value)}\n"
            )

    def flush(self) -> None:
        if self._rows:
            self._fh.write("".join(self._rows))
            self._rows.clear()
        self._fh.flush()

    def offset(self) -> int:
        """Byte length of what is on disk after a flush (stored in checkpoints)."""
        self.flush()
        return self._fh.tell()

    def check_covers(self, offset: int) -> None:
        """A checkpoint's offset must lie within the file, just after a whole row: a file cut
        shorter (or into a row) cannot be resumed from that checkpoint."""
        self.flush()
        size = self.path.stat().st_size
        if offset > size:
            raise HarnessError(f"{self.path}: {size} bytes, shorter than the checkpoint's {offset}")
        if offset > self.header_length:
            with open(self.path, "rb") as fh:
                fh.seek(offset - 1)
                if fh.read(1) != b"\n":
                    raise HarnessError(
                        f"{self.path}: the checkpoint's offset {offset} is not at a row's end"
                    )

    def restart(self) -> None:
        """Back to the header alone (a cell starting over), whatever the file held."""
        self.flush()
        self._fh.truncate(0)
        self._fh.seek(0)
        self._fh.write(",".join(COLUMNS) + "\n")
        self._fh.flush()

    def truncate(self, offset: int) -> None:
        """Cut the file back to `offset` (rows logged after the checkpoint being resumed)."""
        self.flush()
        self._fh.truncate(offset)
        self._fh.seek(offset)

    def close(self) -> None:
        self.flush()
        self._fh.close()
