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


class Agent(Protocol):
    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """Action in [-1, 1] for one raw observation; `explore` adds exploration noise."""

    def update(self, batch: Batch, want_metrics: bool = False) -> dict[str, torch.Tensor] | None:
        """One gradient step. Metrics come back as 0-d tensors (no host sync in the hot path)."""

    def q_value(self, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
        """The critic's estimate Q(s, a) for rows of raw observations and actions."""

    def diagnostics(self) -> dict[str, torch.Tensor]:
        """Metrics that need no batch (e.g. Q on random pairs from the demonstration box)."""

    def state_dict(self) -> dict: ...

    def load_state_dict(self, state: dict) -> None: ...
