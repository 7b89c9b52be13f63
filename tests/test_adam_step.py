"""adam_step and clear_grads (algorithms/adam_step.py) against torch.optim.Adam: bit for bit."""

from __future__ import annotations

import copy

import pytest
import torch

from algorithms.adam_step import adam_step, clear_grads
from algorithms.critics import CriticEnsemble


def _pair(**adam):
    torch.manual_seed(0)
    net = CriticEnsemble(9, (16, 16))
    twin = copy.deepcopy(net)
    opts = [torch.optim.Adam(m.parameters(), lr=1e-2, **adam) for m in (net, twin)]
    return (net, twin), opts


def _steps(net, opt, n: int, step, seed: int = 0) -> None:
    g = torch.Generator().manual_seed(seed)
    for _ in range(n):
        clear_grads(opt) if step is adam_step else opt.zero_grad(set_to_none=True)
        x, y = torch.randn(32, 9, generator=g), torch.randn(32, generator=g)
        ((net(x[:, :5], x[:, 5:]) - y) ** 2).mean().backward()
        step(opt)


def _same(a, b, opt_a, opt_b) -> bool:
    params = all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters()))
    sa, sb = opt_a.state_dict()["state"], opt_b.state_dict()["state"]
    state = all(torch.equal(sa[i][k], sb[i][k]) for i in sa for k in sa[i])
    return params and state and sa.keys() == sb.keys()


def test_equals_torch_adam_bit_for_bit():
    (a, b), (oa, ob) = _pair(fused=True)
    _steps(a, oa, 25, lambda o: o.step())
    torch_steps = []
    step = ob.step
    ob.step = lambda: torch_steps.append(1) or step()  # type: ignore[method-assign]
    _steps(b, ob, 25, adam_step)
    assert _same(a, b, oa, ob)
    assert len(torch_steps) == 1  # the first, which makes the state; then the kernel directly
    assert float(ob.state[next(b.parameters())]["step"]) == 25


def test_follows_load_state_dict_and_a_new_learning_rate():
    """The state tensors are read at every step: a loaded state (new tensors) and a changed lr
    are what the next step uses, as torch's step would."""
    (a, b), (oa, ob) = _pair(fused=True)
    _steps(a, oa, 5, lambda o: o.step())
    saved = copy.deepcopy((a.state_dict(), oa.state_dict()))
    _steps(b, ob, 3, adam_step, seed=7)  # somewhere else entirely
    b.load_state_dict(saved[0])
    ob.load_state_dict(saved[1])
    for o in (oa, ob):
        o.param_groups[0]["lr"] = 3e-3
    _steps(a, oa, 5, lambda o: o.step(), seed=1)
    _steps(b, ob, 5, adam_step, seed=1)
    assert _same(a, b, oa, ob)


@pytest.mark.parametrize("adam", [{}, {"fused": True, "weight_decay": 0.1}, {"amsgrad": True}])
def test_anything_but_the_plain_case_is_torchs_step(adam):
    (a, b), (oa, ob) = _pair(**adam)
    _steps(a, oa, 6, lambda o: o.step())
    _steps(b, ob, 6, adam_step)
    assert _same(a, b, oa, ob)


def test_a_missing_grad_is_torchs_step():
    """A parameter without a grad is skipped, as torch skips it (its state stays unmade)."""
    (a, b), (oa, ob) = _pair(fused=True)
    for net, opt, step in ((a, oa, lambda o: o.step()), (b, ob, adam_step)):
        for _ in range(3):
            clear_grads(opt)
            x = torch.randn(8, 9, generator=torch.Generator().manual_seed(2))
            net(x[:, :5], x[:, 5:]).sum().backward()
            net.biases[0].grad = None
            step(opt)
    assert _same(a, b, oa, ob) and net.biases[0] not in ob.state


def test_clear_grads_sets_every_grad_to_none():
    (a, _), (oa, _) = _pair(fused=True)
    _steps(a, oa, 1, adam_step)
    assert all(p.grad is not None for p in a.parameters())
    clear_grads(oa)
    assert all(p.grad is None for p in a.parameters())
