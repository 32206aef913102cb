"""``torch.optim.Adam.step()`` for REINFORCE's tiny per-episode updates, without its overhead.

A REINFORCE update is a handful of small tensors, so ``Optimizer.step()``'s own Python (the
profiler hook, grad-mode guards, the per-group state look-ups and the per-tensor loop of the
default CPU path) costs more than the arithmetic. :func:`adam_step` runs the same update as
torch's ``foreach`` implementation (``torch.optim.adam._multi_tensor_adam``), kernel for
kernel: the same values, bit for bit, as ``Adam.step()`` (``tests/test_optim.py`` compares
them over thousands of steps), and the moments and step count stay in the optimiser's own
``state``, so its ``state_dict()`` (the checkpoint) is unchanged.

Only Adam's plain settings take this path (no weight decay, amsgrad, maximize, capturable or
differentiable, a float ``lr``); anything else, and the first step (which creates the state),
goes through ``optimizer.step()`` itself.
"""

from __future__ import annotations

import torch

_PLAIN = {
    "weight_decay": 0,
    "amsgrad": False,
    "maximize": False,
    "capturable": False,
    "differentiable": False,
    "decoupled_weight_decay": False,
}
_ONE = torch.tensor(1.0)


def _plain(optimizer: torch.optim.Optimizer) -> bool:
    if type(optimizer) is not torch.optim.Adam or len(optimizer.param_groups) != 1:
        return False
    group = optimizer.param_groups[0]
    if not isinstance(group["lr"], float) or any(
        group.get(key, value) != value for key, value in _PLAIN.items()
    ):
        return False
    params = group["params"]
    return all(p.device.type == "cpu" and p.dtype == torch.float32 for p in params)


def adam_step(optimizer: torch.optim.Optimizer) -> None:
    """``optimizer.step()``, the same bits, for the parameters' current ``.grad``."""
    params = optimizer.param_groups[0]["params"]
    states = [optimizer.state.get(p) for p in params]
    if not (_plain(optimizer) and all(states)):
        optimizer.step()
        return
    group = optimizer.param_groups[0]
    lr, (beta1, beta2), eps = group["lr"], group["betas"], group["eps"]
    grads = [p.grad for p in params]
    exp_avgs = [s["exp_avg"] for s in states]
    exp_avg_sqs = [s["exp_avg_sq"] for s in states]
    steps = [s["step"] for s in states]
    with torch.no_grad():
        # _multi_tensor_adam, the branches of the plain settings
        torch._foreach_add_(steps, _ONE, alpha=1.0)
        torch._foreach_lerp_(exp_avgs, grads, 1 - beta1)
        torch._foreach_mul_(exp_avg_sqs, beta2)
        torch._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
        bias_corrections1 = [1 - beta1 ** s.item() for s in steps]
        bias_corrections2 = [1 - beta2 ** s.item() for s in steps]
        step_sizes = [(lr / bc) * -1 for bc in bias_corrections1]
        denom = torch._foreach_sqrt(exp_avg_sqs)
        torch._foreach_div_(denom, [bc**0.5 for bc in bias_corrections2])
        torch._foreach_add_(denom, eps)
        torch._foreach_addcdiv_(params, exp_avgs, denom, step_sizes)
