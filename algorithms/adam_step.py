"""Adam's step and the gradients' reset without torch.optim's per-call bookkeeping.

On a TD3 critic of 256x256 at batch 100 on one CPU thread, `torch.optim.Adam(fused=True).step()`
spends about as long in Python (profiler hooks, grouping tensors by device and dtype, checks, a
per-tensor fallback for the CPU step counters) as in its fused kernel, and `zero_grad` walks the
same machinery to set a handful of `.grad` to None. `adam_step` calls the very kernel,
`torch._fused_adam_`, on the optimiser's own state tensors, so `state_dict`, `load_state_dict`
and every number stay torch's, bit for bit (tests/test_adam_step.py); a BTD3 update is ~1.07x
faster for it (`make bench`, test_adam_step_vs_torch_optim). Anything outside the plain case
(not fused, several groups, a missing grad, weight decay, amsgrad, a state not yet made, a
tensor off the CPU or not float32) takes `opt.step()`.
"""

from __future__ import annotations

import torch


def _plain(opt: torch.optim.Optimizer) -> bool:
    """One group of fused, CPU float32 Adam at its plain settings, every grad there, every
    state made (the first step makes it: that one is torch's own)."""
    if type(opt) is not torch.optim.Adam or len(opt.param_groups) != 1:
        return False
    g = opt.param_groups[0]
    if not g["fused"] or g["amsgrad"] or g["weight_decay"] or g["maximize"]:
        return False
    if g["capturable"] or g["differentiable"] or g.get("decoupled_weight_decay", False):
        return False
    if not isinstance(g["lr"], float):
        return False
    for p in g["params"]:
        if p.grad is None or p.device.type != "cpu" or p.dtype != torch.float32:
            return False
        if "exp_avg" not in opt.state.get(p, {}):
            return False
    return True


@torch.no_grad()
def adam_step(opt: torch.optim.Optimizer) -> None:
    """opt.step() for a fused CPU Adam, through its kernel directly; else opt.step()."""
    if not _plain(opt):
        opt.step()
        return
    g = opt.param_groups[0]
    params = g["params"]
    states = [opt.state[p] for p in params]
    steps = [s["step"] for s in states]
    torch._foreach_add_(steps, 1)
    beta1, beta2 = g["betas"]
    torch._fused_adam_(
        params,
        [p.grad for p in params],
        [s["exp_avg"] for s in states],
        [s["exp_avg_sq"] for s in states],
        [],
        steps,
        amsgrad=False,
        lr=g["lr"],
        beta1=beta1,
        beta2=beta2,
        weight_decay=0.0,
        eps=g["eps"],
        maximize=False,
        grad_scale=None,
        found_inf=None,
    )


def clear_grads(opt: torch.optim.Optimizer) -> None:
    """opt.zero_grad(set_to_none=True), without the optimiser's machinery."""
    for group in opt.param_groups:
        for p in group["params"]:
            p.grad = None
