"""The small interface between the harness and a learner (rlpd's lesson: keep it tiny).

A learner never sees loggers, files or subprocesses: the harness feeds it batches and
observations, and reads back actions, metric tensors and a state dict.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
import torch


class Batch(NamedTuple):
    """A minibatch of transitions as float32 tensors; `done` is 1 where s' is terminal."""

    obs: torch.Tensor
    act: torch.Tensor
    rew: torch.Tensor
    next_obs: torch.Tensor
    done: torch.Tensor
    mc_return: torch.Tensor | None = None
    """Discounted Monte-Carlo return from s on, per row (algorithms/returns.py's
    discounted_returns); only a learner whose `needs_mc_return` is True reads it (Cal-QL)."""


class Box(NamedTuple):
    """Per-dimension bounding box of the data's raw observations and actions (UBTD3's random
    pairs, the random-pair diagnostics); a tuple, so `set_box(*box)` takes it as it is."""

    obs_min: np.ndarray
    obs_max: np.ndarray
    act_min: np.ndarray
    act_max: np.ndarray


MAX_WIDTH = 65_536
"""Widest layer a config may ask for (a 65,536-wide pair of layers is 4.3e9 weights, 17 GB)."""
MAX_COUNT = 2**24
"""Most samples per batch or per set of random pairs a config may ask for (16,777,216)."""
MAX_CRITICS = 1024
"""Most critics an ensemble may have (REDQ's 10 and the like are far below; 1e9 is a typo that
would allocate a billion networks at the first update)."""


def check_sizes(cfg) -> None:
    """The ceilings every learner config shares, so that a typo like `batch_size: 1e30` is
    refused with its key when the config loads, not met as an allocator's error mid-run."""
    for name in ("hidden", "bc_hidden"):
        widths = getattr(cfg, name, None)
        if widths is not None and (not widths or not 1 <= min(widths) <= max(widths) <= MAX_WIDTH):
            raise ValueError(
                f"{name} must list layer widths in [1, {MAX_WIDTH:,}], got {list(widths)}"
            )
    for name in ("batch_size", "n_random", "diag_pairs"):
        value = getattr(cfg, name, None)
        if value is not None and value > MAX_COUNT:
            raise ValueError(f"{name} must be <= {MAX_COUNT:,}, got {value:,}")
    n_critics = getattr(cfg, "n_critics", None)
    if n_critics is not None and n_critics > MAX_CRITICS:
        raise ValueError(f"n_critics must be <= {MAX_CRITICS:,}, got {n_critics:,}")


class Agent(Protocol):
    """What the training loop relies on, and all it relies on (harness/train/training.py types
    against this; algorithms/registry.py builds learners by name)."""

    batch_size: int
    """Transitions per update: the harness samples batches of this size."""
    gamma: float
    """Discount: the harness' estimation bias compares Q with returns discounted by it."""
    has_critic: bool
    """False for a learner with no Q (behaviour cloning): no bias or Q metrics are measured."""
    learns_online: bool
    """False: the learner only trains on the demonstrations; online it only collects."""
    box_from_replay: bool
    """True: the harness hands it the replay buffer's box (set_box) after every episode."""
    demo_fraction: float | None
    """Where its batches come from: None = uniform over the whole buffer (demonstrations and
    online rows alike); f = round(f * batch_size) rows from the demonstrations and the rest from
    online rows (all from the demonstrations while there is no online row yet, all online
    without demonstrations). Cal-QL's mixing_ratio."""
    needs_mc_return: bool
    """True: every batch must carry Batch.mc_return, the discounted Monte-Carlo return of each
    row under this learner's gamma (the harness computes it per demonstration and per online
    episode at its end)."""

    def set_box(
        self, obs_min: np.ndarray, obs_max: np.ndarray, act_min: np.ndarray, act_max: np.ndarray
    ) -> None:
        """The data's bounding box in raw observation and action space."""

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """Action in [-1, 1] for one raw observation; `explore` adds exploration noise."""

    def update(self, batch: Batch, want_metrics: bool = False) -> dict[str, torch.Tensor] | None:
        """One gradient step. Metrics come back as 0-d tensors (no host sync in the hot path)."""

    def pretrain_update(
        self, batch: Batch, want_metrics: bool = False
    ) -> dict[str, torch.Tensor] | None:
        """One gradient step of pretraining on the demonstrations: update() for most learners;
        IBRL trains its behaviour-cloning reference actor here and its RL networks online."""

    def q_value(self, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
        """The critic's estimate Q(s, a) for rows of raw observations and actions."""

    def diagnostics(self) -> dict[str, torch.Tensor]:
        """Metrics that need no batch (e.g. Q on random pairs from the demonstration box)."""

    def state_dict(self) -> dict:
        """Everything needed to continue exactly: networks, optimisers, RNG states."""

    def load_state_dict(self, state: dict) -> None:
        """Restore what state_dict returned."""
