"""rllab3.optim.adam_step: torch.optim.Adam.step()'s update, bit for bit."""

from __future__ import annotations

import pytest
import torch

from rllab3.optim import adam_step

STEPS = 450  # each of the nine gradient scales 50 times, Adam's moments well past warm-up


def _twins(shapes, **kwargs):
    torch.manual_seed(0)
    a = [torch.randn(s, requires_grad=True) for s in shapes]
    b = [p.detach().clone().requires_grad_(True) for p in a]
    return a, torch.optim.Adam(a, **kwargs), b, torch.optim.Adam(b, **kwargs)


@pytest.mark.parametrize(
    "shapes",
    [
        [(64, 4), (64,), (1, 64), (1,)],  # the lab's policy (and critic)
        [(10, 64, 4), (10, 64), (10, 1, 64), (10, 1)],  # a group's stacked parameters
        [(7, 3), (5,)],  # sizes off the SIMD width
    ],
)
def test_adam_step_equals_torch_bit_for_bit(shapes):
    a, opt_a, b, opt_b = _twins(shapes, lr=5e-3)
    gen = torch.Generator().manual_seed(1)
    for i in range(STEPS):
        scale = 10.0 ** (i % 9 - 4)  # tiny to large gradients: every rounding regime
        for pa, pb in zip(a, b, strict=True):
            g = torch.randn(pa.shape, generator=gen) * scale
            pa.grad, pb.grad = g.clone(), g.clone()
        opt_a.step()
        adam_step(opt_b)
    for pa, pb in zip(a, b, strict=True):
        assert torch.equal(pa, pb)
        sa, sb = opt_a.state[pa], opt_b.state[pb]
        assert torch.equal(sa["step"], sb["step"]) and float(sb["step"]) == STEPS
        assert torch.equal(sa["exp_avg"], sb["exp_avg"])
        assert torch.equal(sa["exp_avg_sq"], sb["exp_avg_sq"])
    # the state dict (what a checkpoint holds) is the same
    sd_a, sd_b = opt_a.state_dict(), opt_b.state_dict()
    assert sd_a["param_groups"] == sd_b["param_groups"]
    for k in sd_a["state"]:
        assert all(torch.equal(sd_a["state"][k][n], sd_b["state"][k][n]) for n in sd_a["state"][k])


def test_other_settings_go_through_torch():
    a, opt_a, b, opt_b = _twins([(8, 3)], lr=1e-2, weight_decay=0.1, amsgrad=True)
    for _ in range(50):
        g = torch.randn(8, 3)
        a[0].grad, b[0].grad = g.clone(), g.clone()
        opt_a.step()
        adam_step(opt_b)
    assert torch.equal(a[0], b[0])
    assert "max_exp_avg_sq" in opt_b.state[b[0]]
