"""The algorithm registry: what ``algo=<name>`` dispatches to.

Each entry names the config schema (``rllab3.config``), the trainer, and what the algorithm
accepts. A trainer is ``train(run: RunConfig, rundir: RunDir) -> dict`` and returns the
summary fields it measured; the CLI does the rest. ``discrete_actions`` and
``continuous_actions`` say which action spaces (Discrete, Box) it trains on: ``validate`` reads
the env's space and refuses the others. To add an algorithm: write
``conf/algo/<name>.yaml``, its dataclass in ``config.py`` (or next to its trainer), the trainer,
and one line here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rllab3.algorithms.sb3_config import PPOConfig, SACConfig, check_sb3
from rllab3.config import ReinforceConfig


@dataclass(frozen=True)
class Algorithm:
    schema: type
    trainer: str  # "module:function", imported lazily so `algo=reinforce` never imports SB3
    actor_loader: str  # "module:function": (run, rundir, "best"|"final", trust) -> actor
    uses_baseline: bool
    discrete_actions: bool  # takes a Discrete action space
    continuous_actions: bool = True  # takes a Box action space (any shape)
    extra_check: Callable[[Any], None] | None = None

    def load_trainer(self) -> Callable[..., dict[str, Any]]:
        return _resolve(self.trainer)

    def load_actor(
        self, run: Any, rundir: Any, which: str, trust: bool = False
    ) -> Callable[[Any], Any]:
        """The deterministic test-time policy of a run's saved ``which`` model (``run``: its
        validated config; ``trust``: allow the pickles of SB3's own loading)."""
        return _resolve(self.actor_loader)(run, rundir, which, trust=trust)


def _resolve(target: str) -> Any:
    module, func = target.split(":")
    return getattr(importlib.import_module(module), func)


ALGORITHMS: dict[str, Algorithm] = {
    "reinforce": Algorithm(
        schema=ReinforceConfig,
        trainer="rllab3.algorithms.reinforce:train",
        actor_loader="rllab3.algorithms.reinforce:load_actor",
        uses_baseline=True,
        discrete_actions=True,
    ),
    "ppo": Algorithm(
        schema=PPOConfig,
        trainer="rllab3.algorithms.sb3:train",
        actor_loader="rllab3.algorithms.sb3:load_actor",
        uses_baseline=False,
        discrete_actions=True,
        extra_check=check_sb3,
    ),
    "sac": Algorithm(
        schema=SACConfig,
        trainer="rllab3.algorithms.sb3:train",
        actor_loader="rllab3.algorithms.sb3:load_actor",
        uses_baseline=False,
        discrete_actions=False,
        extra_check=check_sb3,
    ),
}
