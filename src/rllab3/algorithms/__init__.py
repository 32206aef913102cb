"""The algorithm registry: what ``algo=<name>`` dispatches to.

Each entry names the config schema (``rllab3.config``), the trainer, and what the algorithm
accepts. A trainer is ``train(run: RunConfig, rundir: RunDir) -> dict`` and returns the
summary fields it measured; the CLI does the rest.

To add a Stable-Baselines3 algorithm: ``conf/algo/<name>.yaml`` (its constructor arguments
written out) and one :func:`sb3_algorithm` line below; its schema comes from the SB3 class's
signature. Any other algorithm: the YAML, its dataclass in ``config.py`` (or next to its
trainer), the trainer, and one line here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from rllab3.algorithms.sb3_config import SB3Spec, check_sb3, positive_above_one, sb3_schema
from rllab3.config import ReinforceConfig


@dataclass(frozen=True)
class Algorithm:
    schema_source: Any  # the config dataclass, or a function that builds it (SB3's: lazily)
    trainer: str  # "module:function", imported lazily so `algo=reinforce` never imports SB3
    actor_loader: str  # "module:function": (run, rundir, "best"|"final", trust) -> actor
    uses_baseline: bool
    discrete_actions: bool
    continuous_actions: bool = True
    extra_check: Callable[[Any], None] | None = None

    @property
    def schema(self) -> type:
        """The config dataclass of ``algo=<name>`` (an SB3 algorithm's imports SB3)."""
        source = self.schema_source
        return source if isinstance(source, type) else source()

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


def sb3_algorithm(
    sb3: str,
    sbx: str | None = None,
    discrete_actions: bool = True,
    continuous_actions: bool = True,
    checks: Mapping[str, Any] | None = None,
    sbx_fixed: Mapping[str, Any] | None = None,
) -> Algorithm:
    """An SB3 algorithm: ``sb3`` (and sbx's port ``sbx``) by dotted class name, named by the
    class in lower case (``stable_baselines3.TD3``: ``algo=td3``, ``conf/algo/td3.yaml``); see
    :class:`rllab3.algorithms.sb3_config.SB3Spec` for ``checks`` and ``sbx_fixed``."""
    spec = SB3Spec(
        sb3.rsplit(".", 1)[-1].lower(),
        sb3,
        sbx,
        checks=tuple((checks or {}).items()),
        sbx_fixed=tuple((sbx_fixed or {}).items()),
    )
    return Algorithm(
        schema_source=lambda: sb3_schema(spec),
        trainer="rllab3.algorithms.sb3:train",
        actor_loader="rllab3.algorithms.sb3:load_actor",
        uses_baseline=False,
        discrete_actions=discrete_actions,
        continuous_actions=continuous_actions,
        extra_check=check_sb3,
    )


ALGORITHMS: dict[str, Algorithm] = {
    "reinforce": Algorithm(
        schema_source=ReinforceConfig,
        trainer="rllab3.algorithms.reinforce:train",
        actor_loader="rllab3.algorithms.reinforce:load_actor",
        uses_baseline=True,
        discrete_actions=True,
    ),
    # PPO asserts batch_size > 1 and n_steps * n_envs > 1: refused by key, not by SB3.
    "ppo": sb3_algorithm(
        "stable_baselines3.PPO",
        sbx="sbx.PPO",
        checks={"batch_size": positive_above_one(), "n_steps": positive_above_one()},
        sbx_fixed={"use_sde": False},
    ),
    "sac": sb3_algorithm(
        "stable_baselines3.SAC",
        sbx="sbx.SAC",
        discrete_actions=False,
        sbx_fixed={"use_sde": False},
    ),
    "a2c": sb3_algorithm("stable_baselines3.A2C"),
    "ddpg": sb3_algorithm("stable_baselines3.DDPG", sbx="sbx.DDPG", discrete_actions=False),
    "dqn": sb3_algorithm(
        "stable_baselines3.DQN",
        sbx="sbx.DQN",
        continuous_actions=False,
        sbx_fixed={"max_grad_norm": float("inf")},  # sbx's DQN does not clip gradients
    ),
    "td3": sb3_algorithm("stable_baselines3.TD3", sbx="sbx.TD3", discrete_actions=False),
}
