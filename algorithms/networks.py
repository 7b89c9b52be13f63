"""The actor-side building blocks every learner here shares: the MLP and the eval-mode guard
(TD3's and BC's actors, SAC's Gaussian head)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from torch import nn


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
