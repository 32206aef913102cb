"""REINFORCE's config schema (``conf/algo/reinforce.yaml``): the registry's ``algo=reinforce``.

Its baselines' schemas stay in :mod:`rllab3.config`: the ``baseline`` group is part of every
run's config (``baseline=none`` for the SB3 algorithms) and is validated with it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from rllab3.config import in_unit_interval, positive


class Squash(enum.StrEnum):
    none = "none"
    tanh = "tanh"


class Init(enum.StrEnum):
    normal = "normal"
    default = "default"


class ReinforceUpdate(enum.StrEnum):
    """The backend of a Normal policy's update (a softmax policy's is always autograd)."""

    compiled = "compiled"  # numba kernels (reinforce_compiled.py): the default
    autograd = "autograd"  # torch's loss.backward() in reinforce.py: the reference


@dataclass
class PolicyConfig:
    hidden_size: int = field(default=64, metadata=positive("integer"))
    init: Init = Init.normal
    std: float = field(default=5.0, metadata=positive())
    squash: Squash = Squash.none


@dataclass
class ReinforceConfig:
    name: str = "reinforce"
    episodes: int = field(default=10000, metadata=positive("integer"))
    lr: float = field(default=5e-3, metadata=positive())
    gamma: float = field(default=0.98, metadata=in_unit_interval())
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    update: ReinforceUpdate = ReinforceUpdate.compiled
    log_every: int = field(default=100, metadata=positive("integer"))
