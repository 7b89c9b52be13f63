"""Batch Q extremes over every update since the last log, as the thesis' figures show them.

Spinning Up's logger (the thesis' code) stores Q of every update of an epoch and plots their
min, max and mean; one batch per log interval would miss the extremes in between. The window
keeps running reductions (a few 2-element tensor ops per update, no host sync) and is part of
the learner's state, so a resume mid-window logs what an uninterrupted run logs.
"""

from __future__ import annotations

import torch


class QWindow:
    """Running min, max and mean of each critic's batch Q, emptied when read."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self.low: torch.Tensor | None = None  # (n_critics,)
        self.high: torch.Tensor | None = None
        self.total: torch.Tensor | None = None  # sum of the batch means
        self.count = 0

    def add(self, q: torch.Tensor) -> None:
        """q: (n_critics, batch) of one update's Q(s, a) on its batch."""
        q = q.detach()
        low, high = torch.aminmax(q, dim=-1)
        mean = q.mean(dim=-1)
        if self.low is None or self.high is None or self.total is None:
            self.low, self.high, self.total = low, high, mean
        else:
            self.low, self.high, self.total = (
                torch.minimum(self.low, low),
                torch.maximum(self.high, high),
                self.total + mean,
            )
        self.count += 1

    def read(self) -> dict[str, torch.Tensor]:
        """q{i}_min, q{i}_max, q{i}_mean over the updates since the last read; then empty."""
        if self.low is None or self.high is None or self.total is None:
            return {}
        out = {}
        for i in range(self.low.shape[0]):
            out[f"q{i + 1}_min"], out[f"q{i + 1}_max"] = self.low[i], self.high[i]
            out[f"q{i + 1}_mean"] = self.total[i] / self.count
        self.clear()
        return out

    def state_dict(self) -> dict:
        return {"low": self.low, "high": self.high, "total": self.total, "count": self.count}

    def load_state_dict(self, state: dict | None, device: torch.device) -> None:
        """A checkpoint from before the window existed starts with an empty one."""
        state = state or {}
        to = lambda x: None if x is None else x.to(device)  # noqa: E731
        self.low, self.high, self.total = (
            to(state.get("low")),
            to(state.get("high")),
            to(state.get("total")),
        )
        self.count = int(state.get("count", 0))
