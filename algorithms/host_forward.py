"""The actor's forward on one observation in numpy, for acting.

A cell acts one observation at a time, twice or more per training env step (the training step
and the test episodes'). At one row torch pays tens of microseconds of dispatch per layer
(`nn.Linear` on a 1 x 256 input ~16-40 us here, MKL's sgemm path), numpy's matrix-vector product
on the same weights a few: a thesis actor's action (noise and clip included) costs 3.3x fewer
microseconds than torch's, side by side (`make bench`, test_acting_numpy_forward_vs_torch).

The arrays are views of the module's parameters, never copies, so the forward follows every
optimiser step and `load_state_dict` (both write in place). A parameter replaced by a new
tensor (reassignment, `load_state_dict(..., assign=True)`) is noticed on the next call and the
views are taken again.
The numbers equal torch's to float32 round-off (another summation order), not bit for bit.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

_ELEMENTWISE = {nn.ReLU: lambda x: np.maximum(x, np.float32(0.0)), nn.Tanh: np.tanh}


class HostForward:
    """y = module(x) for one float32 row x, module an nn.Sequential of Linear, ReLU, Tanh and
    Dropout (skipped: acting is eval mode) on the CPU; build with `host_forward`."""

    def __init__(self, module: nn.Sequential):
        self.module = module
        self.linears = [layer for layer in module if isinstance(layer, nn.Linear)]
        self._take_views()

    def _stale(self) -> bool:
        """A parameter replaced since the views were taken (a new tensor, or new storage)."""
        return any(
            lin._parameters[name] is not p or p.data_ptr() != ptr
            for lin, name, p, ptr in self._held
        )

    def _take_views(self) -> None:
        self._held = []
        for lin in self.linears:
            for name in ("weight", "bias"):
                p = lin._parameters[name]
                assert p is not None  # host_forward takes no Linear without a bias
                self._held.append((lin, name, p, p.data_ptr()))
        self.layers: list = []
        for layer in self.module:
            if isinstance(layer, nn.Linear):
                w, b = layer.weight.detach().numpy(), layer.bias.detach().numpy()
                self.layers.append((w, b))
            elif type(layer) in _ELEMENTWISE:
                self.layers.append(_ELEMENTWISE[type(layer)])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self._stale():
            self._take_views()
        for layer in self.layers:
            if isinstance(layer, tuple):
                w, b = layer
                x = w @ x + b
            else:
                x = layer(x)
        return x


def host_forward(module: nn.Module) -> HostForward | None:
    """A HostForward for the module, or None where it cannot be one (another layer type, a
    parameter off the CPU or not float32, a Linear without bias): the caller keeps torch."""
    if not isinstance(module, nn.Sequential):
        return None
    for layer in module:
        if isinstance(layer, nn.Linear):
            if layer.bias is None:
                return None
        elif type(layer) not in _ELEMENTWISE and not isinstance(layer, nn.Dropout):
            return None
    if any(p.device.type != "cpu" or p.dtype != torch.float32 for p in module.parameters()):
        return None
    return HostForward(module)


def policy_action(
    host: HostForward | None,
    policy,
    obs: np.ndarray,
    obs_mean: torch.Tensor,
    obs_std: torch.Tensor,
) -> np.ndarray:
    """pi(s) for one raw observation, as float64: `host` where there is one, else `policy` (torch,
    normalised rows in, no grad); normalised alike in float32 either way."""
    if host is not None:
        o = (np.asarray(obs, np.float32) - obs_mean.numpy()) / obs_std.numpy()
        return host(o).astype(np.float64)
    o = torch.as_tensor(obs, dtype=torch.float32, device=obs_mean.device).unsqueeze(0)
    with torch.no_grad():
        return policy((o - obs_mean) / obs_std)[0].cpu().numpy().astype(np.float64)
