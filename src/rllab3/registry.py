"""The algorithm registry: what ``algo=<name>`` dispatches to, and the validation that needs it.

Each entry names the algorithm's config schema, its learner (a class behind
:class:`rllab3.runner.Runner`), how a saved model is loaded for testing, and what it accepts.
Targets are ``"module:name"`` strings resolved with Hydra's ``get_class``/``get_method`` when
used, so composing or validating a REINFORCE run never imports Stable-Baselines3.

To add a Stable-Baselines3 (or sb3-contrib) algorithm: ``conf/algo/<name>.yaml`` (rllab3's
keys and the arguments that differ from the class's defaults) and one :func:`sb3_algorithm`
line below; its schema comes from the class's signature. Any other algorithm: the YAML, its
schema dataclass, a learner class (the protocol :class:`rllab3.runner.Learner`) with a
``load_actor`` function, and one entry here
(docs/algorithms.md, "Adding an algorithm").
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from rllab3 import rundir as rd
from rllab3.algorithms.reinforce_config import ReinforceConfig
from rllab3.algorithms.sb3_config import SB3Spec, sb3_schema
from rllab3.config import (
    TRUST_FLAGS,
    ConfigError,
    HyperparamsConfig,
    PresetChoice,
    RunConfig,
    with_added_keys,
)
from rllab3.fields import check, non_negative, positive, positive_above_one
from rllab3.messages import shown
from rllab3.validation import check_actions, check_env, check_one_env, validate_run


def _target(name: str) -> str:
    return name.replace(":", ".")  # Hydra's dotted form of "module:attribute"


@dataclass(frozen=True)
class Algorithm:
    schema_source: Any  # the config dataclass, or a function that builds it (SB3's: lazily)
    learner: str  # "module:Class": Class(run) is the learner the Runner drives
    actor_loader: str  # "module:function": (run, rundir, "best"|"final", trust) -> actor
    uses_baseline: bool
    discrete_actions: bool  # takes a Discrete action space
    continuous_actions: bool = True  # takes a Box action space (any shape)
    check: str | None = None  # "module:function": check(run) raises ConfigError (optional)
    # "module:function": build_check(run) raises ConfigError for what the learner's constructor
    # refuses (optional): pre-flight's check of a sweep's setting; a single run's pre-flight
    # instead builds its learner's model (``learner.construct()``) and trains that one
    build_check: str | None = None
    # "module:Class": Class(learners).learn(ctxs, fail) trains runs that differ only in their
    # seed together in one process (hydra/launcher=vectorized); None: one run per process
    group_learner: str | None = None
    # trains on SB3's VecEnv: takes env.normalize (VecNormalize) and env.frame_stack
    vec_env: bool = False

    @property
    def schema(self) -> type:
        """The config dataclass of ``algo=<name>`` (an SB3 algorithm's imports SB3)."""
        source = self.schema_source
        return source if isinstance(source, type) else source()

    def make_learner(self, run: Any) -> Any:
        from hydra.utils import get_class

        return get_class(_target(self.learner))(run)

    def make_group(self, learners: list[Any]) -> Any:
        from hydra.utils import get_class

        assert self.group_learner is not None
        return get_class(_target(self.group_learner))(learners)

    def load_actor(
        self, run: Any, rundir: Any, which: str, trust: bool = False
    ) -> Callable[[Any], Any]:
        """The deterministic test-time policy of a run's saved ``which`` model (``run``: its
        validated config; ``trust``: allow the pickles of SB3's own loading)."""
        from hydra.utils import get_method

        return get_method(_target(self.actor_loader))(run, rundir, which, trust=trust)

    def extra_check(self, run: Any) -> None:
        if self.check is not None:
            from hydra.utils import get_method

            get_method(_target(self.check))(run)

    def check_build(self, run: Any) -> None:
        if self.build_check is not None:
            from hydra.utils import get_method

            get_method(_target(self.build_check))(run)


def sb3_algorithm(
    sb3: str,
    sbx: str | None = None,
    name: str | None = None,
    discrete_actions: bool = True,
    continuous_actions: bool = True,
    checks: Mapping[str, Any] | None = None,
    sbx_fixed: Mapping[str, Any] | None = None,
) -> Algorithm:
    """An SB3 algorithm: ``sb3`` (and sbx's port ``sbx``) by dotted class name, named ``name``
    or the class in lower case (``stable_baselines3.TD3``: ``algo=td3``, ``conf/algo/td3.yaml``);
    see
    :class:`rllab3.algorithms.sb3_config.SB3Spec` for ``checks`` and ``sbx_fixed``. Its schema
    is derived from the class's constructor signature when the algorithm is chosen."""
    spec = SB3Spec(
        name or sb3.rsplit(".", 1)[-1].lower(),
        sb3,
        sbx,
        checks=tuple((checks or {}).items()),
        sbx_fixed=tuple((sbx_fixed or {}).items()),
    )
    return Algorithm(
        schema_source=lambda: sb3_schema(spec),
        learner="rllab3.algorithms.sb3:SB3Learner",
        actor_loader="rllab3.algorithms.sb3:load_actor",
        uses_baseline=False,
        discrete_actions=discrete_actions,
        continuous_actions=continuous_actions,
        check="rllab3.algorithms.sb3:check_config",
        build_check="rllab3.algorithms.sb3:check_build",
        vec_env=True,
    )


ALGORITHMS: dict[str, Algorithm] = {
    "reinforce": Algorithm(
        schema_source=ReinforceConfig,
        learner="rllab3.algorithms.reinforce:Reinforce",
        actor_loader="rllab3.algorithms.reinforce:load_actor",
        uses_baseline=True,
        discrete_actions=True,
        group_learner="rllab3.algorithms.reinforce_compiled:ReinforceGroup",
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
    # sb3-contrib: built, trained and loaded as the SB3 ones (sb3 backend only); what three of
    # them need beyond that (action masks, an LSTM state, ARS's rollouts) is algorithms/contrib.py.
    "ars": sb3_algorithm(
        "sb3_contrib.ARS",
        checks={
            "n_delta": positive("integer"),
            "n_top": check(lambda v: v > 0, "a positive integer (or null: n_delta)"),
            "delta_std": positive(),
            "n_eval_episodes": positive("integer"),
        },
    ),
    "crossq": sb3_algorithm("sb3_contrib.CrossQ", discrete_actions=False),
    "maskable_ppo": sb3_algorithm(
        "sb3_contrib.MaskablePPO",
        name="maskable_ppo",
        continuous_actions=False,
        checks={"batch_size": positive_above_one(), "n_steps": positive_above_one()},
    ),
    "qrdqn": sb3_algorithm("sb3_contrib.QRDQN", continuous_actions=False),
    "recurrent_ppo": sb3_algorithm(
        "sb3_contrib.RecurrentPPO",
        name="recurrent_ppo",
        checks={"batch_size": positive_above_one(), "n_steps": positive_above_one()},
    ),
    "tqc": sb3_algorithm(
        "sb3_contrib.TQC",
        discrete_actions=False,
        checks={"top_quantiles_to_drop_per_net": non_negative()},
    ),
    "trpo": sb3_algorithm(
        "sb3_contrib.TRPO",
        checks={
            "cg_max_steps": positive("integer"),
            "cg_damping": non_negative("number"),
            "line_search_shrinking_factor": check(lambda v: 0 < v < 1, "a number in (0, 1)"),
            "line_search_max_iter": positive("integer"),
            "n_critic_updates": positive("integer"),
            "sub_sampling_factor": positive("integer"),
        },
    ),
}


def validate(cfg: DictConfig) -> RunConfig:
    """Check a composed config (without its ``hydra`` node) and return the typed run config;
    any problem is one :class:`ConfigError` naming the key and what it allows."""
    algo_cfg = cfg.get("algo")
    name = algo_cfg.get("name") if isinstance(algo_cfg, DictConfig) else None
    entry = ALGORITHMS.get(name)
    if entry is None and isinstance(algo_cfg, DictConfig):
        raise ConfigError("algo.name", f"expected one of {', '.join(ALGORITHMS)}")
    if entry is not None and not entry.vec_env:  # before the schema: env=atari sets algo.policy
        check_one_env(name, cfg.get("env"))
    run = validate_run(cfg, entry.schema if entry else ReinforceConfig)
    check_hyperparams(run.hyperparams)
    algo, baseline, env = run.algo, run.baseline, run.env
    action_space = check_env(env)
    if not entry.uses_baseline and baseline.name != "none":
        raise ConfigError(
            "baseline",
            f"got {baseline.name!r}, but algo={algo.name} takes no baseline (baselines"
            " are REINFORCE's); drop the baseline override or use algo=reinforce",
        )
    check_actions(algo.name, ALGORITHMS, env, action_space)
    entry.extra_check(run)
    return run


def check_hyperparams(section: HyperparamsConfig) -> None:
    """``hyperparams=zoo`` was applied (:mod:`rllab3.launch.presets`, as rllab3 composes a
    run): a config composed without it would run without the preset, silently."""
    if section.name is PresetChoice.none and section.env_id is not None:
        raise ConfigError(
            "hyperparams.env_id", f"got {shown(section.env_id)}; it chooses hyperparams=zoo's entry"
        )
    if section.name is PresetChoice.zoo and section.source is None:
        raise ConfigError(
            "hyperparams",
            "zoo is applied as rllab3 composes a run (python -m rllab3, or "
            "rllab3.launch.compose.run_config); this config was composed without it",
        )


def load_run_config(path: Path, trust: bool = False) -> RunConfig:
    """The validated config a run directory was started with (for resume and re-evaluation);
    one written before a key existed gets the key's old meaning (``with_added_keys``).

    Validating makes the env, which imports what ``env.id: module:EnvId`` names: code that
    may come with the directory itself. Unless the command trusts it (``trust``: ``--trust``,
    ``trust_pickles=true``), such a name is refused before anything is imported.
    """
    config = with_added_keys(rd.RunDir(path).read_config())
    check_code_names(config, Path(path) / rd.CONFIG, trust)
    return validate(OmegaConf.create(config))


_WARNED: set[tuple[Path, str]] = set()


def check_code_names(config: dict[str, Any], where: Path, trust: bool) -> None:
    """Refuse (``ConfigError``, one line) the names of Python code in a run directory's config
    (:func:`rllab3.envs.code_names`), or warn that a trusting command will import them."""
    from rllab3.envs import code_names

    for key, name in code_names(config.get("env")):
        module = name.rpartition(":")[0] or name
        if trust:
            if (where, key) in _WARNED:  # resume reads the config twice: one warning
                continue
            _WARNED.add((where, key))
            print(
                f"rllab3: warning: trusting {where}: {key} {shown(name)} imports {shown(module)}, "
                "which runs its code",
                file=sys.stderr,
                flush=True,
            )
            continue
        raise ConfigError(
            key,
            f"{shown(name)} would import {shown(module)}, Python code that may come with the "
            f"run directory; load it only if you trust the run directory: {TRUST_FLAGS}",
        )
