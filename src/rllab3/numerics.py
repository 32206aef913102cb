"""Numerical guards: a NaN or inf in a loss or in the parameters stops the run, naming where.

A non-finite number is never trained on: the run ends as ``failed`` with the episode it
happened in, rather than writing rows and models of NaN.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch


class NumericalError(RuntimeError):
    """A NaN or inf in a loss or in the parameters."""


def guard_finite(value: float, what: str, where: str) -> None:
    if not math.isfinite(value):
        raise NumericalError(f"{what} became {value} at {where}; the run was stopped")


def guard_finite_params(module: torch.nn.Module, where: str) -> None:
    import torch

    for name, p in module.named_parameters():
        if not torch.isfinite(p).all():
            raise NumericalError(f"parameter {name} holds NaN/inf at {where}; the run was stopped")
