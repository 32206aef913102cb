"""Typed configuration: one dataclass per config group option, validated before any training.

The YAML files under ``conf/`` stay plain and readable; this module is their schema. A composed
config is merged into these dataclasses (types are checked and coerced by OmegaConf, unknown
keys are refused), then every field's range check runs. Stricter than OmegaConf: a boolean
takes true or false only (not ``2`` or ``yes``), a section (``eval``) must be a mapping, and
every number, nested ones included, must be finite unless its field says otherwise
(``check(..., finite=False)``). The env is made once (``rllab3.envs.env_spaces``): an
unregistered ``env.id``, ``env.kwargs`` its constructor refuses, or an action space the
algorithm cannot train on (read from the env, never its name) are refused here too. Any problem
becomes one :class:`ConfigError` naming the key and what it allows; the CLI prints it on one
line and exits with status 2 before a run directory exists.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import typing
from dataclasses import dataclass, field
from typing import Any

from omegaconf import OmegaConf

from rllab3.fields import (  # noqa: F401 (ConfigError, MAX_SEED: where callers import them)
    HOW_STARTED,
    MAX_SEED,
    MAX_TEST_EPISODES,
    RECORDING,
    ROLE,
    SEEDING,
    ConfigError,
    check,
    episode_count,
    in_unit_interval,
    in_words,
    non_negative,
    positive,
    seed_range,
)

# How a command trusts what it reads from a run directory: pickles and names of code alike.
TRUST_FLAGS = "python -m rllab3.evaluate --trust, or trust_pickles=true"


# ----------------------------------------------------------------------------- choices
class ModelChoice(enum.StrEnum):
    best = "best"
    final = "final"


class ProgressMode(enum.StrEnum):
    auto = "auto"
    bar = "bar"
    lines = "lines"
    off = "off"


# ----------------------------------------------------------------------------- baseline group
@dataclass
class NoBaselineConfig:
    name: str = "none"


@dataclass
class ConstantBaselineConfig:
    name: str = "constant"
    value: float = 20.0


@dataclass
class NormalizedBaselineConfig:
    name: str = "normalized"
    eps: float = field(default=1e-9, metadata=positive())


@dataclass
class ValueBaselineConfig:
    name: str = "value"
    lr: float = field(default=5e-3, metadata=positive())
    hidden_size: int = field(default=64, metadata=positive("integer"))
    epochs: int = field(default=1, metadata=positive("integer"))


BASELINES: dict[str, type] = {
    "none": NoBaselineConfig,
    "constant": ConstantBaselineConfig,
    "normalized": NormalizedBaselineConfig,
    "value": ValueBaselineConfig,
}


# ----------------------------------------------------------------------------- env group
@dataclass
class WrapperConfig:
    """One of ``env.wrappers``: a gymnasium wrapper class by dotted name (allow-listed modules
    only: :mod:`rllab3.envs.wrappers`) and its constructor's keyword arguments."""

    name: str = field(default="", metadata=check(lambda v: bool(v.strip()), "a wrapper class"))
    kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass
class NormalizeConfig:
    """``env.normalize``: SB3's ``VecNormalize`` of observations and/or rewards (SB3 only)."""

    obs: bool = False
    reward: bool = False
    clip_obs: float = field(default=10.0, metadata=positive())
    clip_reward: float = field(default=10.0, metadata=positive())
    epsilon: float = field(default=1e-8, metadata=positive())


@dataclass
class EnvConfig:
    """An ``env`` option: a gymnasium id and its kwargs (``name`` labels the preset), the
    gymnasium wrappers around it, and SB3's VecEnv wrappers (``normalize``, ``frame_stack``)."""

    name: str = "continuous_cartpole"
    id: str = "ContinuousCartPole-v0"
    kwargs: dict[str, Any] = field(default_factory=dict)
    max_episode_steps: int | None = field(
        default=None, metadata=check(lambda v: v > 0, "a positive integer, or null (the spec's)")
    )
    time_limit_terminal: bool = False
    wrappers: list[WrapperConfig] = field(default_factory=list)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    frame_stack: int = field(default=1, metadata=check(lambda v: v > 0, "an integer >= 1 (1: off)"))


# What an env config written before the wrapper keys ran with: none of them.
ADDED_ENV_KEYS = {
    "wrappers": [],
    "normalize": dataclasses.asdict(NormalizeConfig()),
    "frame_stack": 1,
}


# Keys added to ``env`` after runs were written: an old config.yaml names the preset only.
PRESET_IDS = {"continuous_cartpole": "ContinuousCartPole-v0", "cartpole": "CartPole-v1"}


# ----------------------------------------------------------------------------- hyperparams group
class PresetChoice(enum.StrEnum):
    none = "none"  # conf/algo/<name>.yaml as written (rllab3.hyperparams: the lab's values)
    zoo = "zoo"  # rl-zoo3's tuned settings for (algo, env id), from the installed rl_zoo3


@dataclass
class HyperparamsConfig:
    """The ``hyperparams`` group: where an algorithm's settings come from beyond its YAML
    (``rllab3.hyperparams``; docs/guides/presets.md). ``source``, ``applied`` and
    ``overridden`` are written by rllab3 as it applies a preset, never set by hand."""

    name: PresetChoice = PresetChoice.none
    env_id: str | None = None  # zoo: the rl-zoo entry to take (null: env.id's)
    source: str | None = field(default=None, metadata={ROLE: RECORDING})
    applied: dict[str, Any] = field(default_factory=dict, metadata={ROLE: RECORDING})
    overridden: list[str] = field(default_factory=list, metadata={ROLE: RECORDING})


# Keys added to an algorithm's section after runs were written, with what older runs ran.
ADDED_ALGO_KEYS = {
    ("sac", "backend"): "sb3",
    ("ppo", "backend"): "sb3",
    ("ppo", "n_envs"): 1,
    ("sac", "n_envs"): 1,
    ("sac", "action_noise"): None,
    ("reinforce", "update"): "compiled",
}


def with_added_keys(config: dict[str, Any]) -> dict[str, Any]:
    """A run's config.yaml with the keys added since it was written filled in as it ran
    (``env.id`` from the preset name, ``env.kwargs`` empty, :data:`ADDED_ENV_KEYS`,
    ``logger``'s trackers off and its timeouts at their defaults, no ``hyperparams`` preset,
    :data:`ADDED_ALGO_KEYS`); a copy, the input is unchanged."""
    if isinstance(config.get("algo"), dict) and "hyperparams" not in config:
        none = {**dataclasses.asdict(HyperparamsConfig()), "name": PresetChoice.none.value}
        config = {**config, "hyperparams": none}
    logger = config.get("logger")
    if isinstance(logger, dict):  # before the logger group, or before its timeouts
        config = {**config, "logger": _with_added_logger_keys(logger)}
    algo = config.get("algo")
    if isinstance(algo, dict):
        added = {k: v for (name, k), v in ADDED_ALGO_KEYS.items() if name == algo.get("name")}
        if not added.keys() <= algo.keys():
            config = {**config, "algo": {**added, **algo}}
    env = config.get("env")
    if not isinstance(env, dict) or {"id", "kwargs", *ADDED_ENV_KEYS} <= env.keys():
        return config
    env = dict(env)
    if "id" not in env and env.get("name") in PRESET_IDS:
        env["id"] = PRESET_IDS[env["name"]]
    env.setdefault("kwargs", {})
    for key, value in ADDED_ENV_KEYS.items():
        env.setdefault(key, copy.deepcopy(value))
    return {**config, "env": env}


def _with_added_logger_keys(logger: dict[str, Any]) -> dict[str, Any]:
    """A ``logger`` section with the keys added since it was written at their defaults."""
    filled = {**dataclasses.asdict(LoggerConfig()), **logger}
    for name, schema, added in (
        ("mlflow", MlflowConfig, ("timeout_s", "retries")),
        ("wandb", WandbConfig, ("timeout_s",)),
    ):
        if isinstance(filled[name], dict):
            defaults = dataclasses.asdict(schema())
            filled[name] = {**{k: defaults[k] for k in added}, **filled[name]}
    return filled


# ----------------------------------------------------------------------------- top level
@dataclass
class EvalConfig:
    episodes: int = field(default=100, metadata=episode_count())
    model: ModelChoice = ModelChoice.best
    # the test env's seed offset: part of the seeding, like the run's seed
    seed: int = field(default=1_000_000, metadata={**non_negative(), ROLE: SEEDING})


class WandbMode(enum.StrEnum):
    offline = "offline"  # the default: nothing leaves the machine (``wandb sync`` later)
    online = "online"
    disabled = "disabled"


@dataclass
class MlflowConfig:
    """``logger=mlflow``: a local SQLite store by default (relative to the working directory,
    like ``outputs/`` itself); an ``http(s)://`` server or any other MLflow URI otherwise."""

    tracking_uri: str = field(
        default="sqlite:///outputs/mlflow.db",
        metadata=check(lambda v: bool(v.strip()), "a non-empty MLflow tracking URI"),
    )
    experiment: str | None = None  # null: the sweep's <experiment>/<time>, else "rllab3"
    # A tracking server's every HTTP request (MLflow's MLFLOW_HTTP_REQUEST_TIMEOUT and
    # MLFLOW_HTTP_REQUEST_MAX_RETRIES, whose own defaults, 120 s and 7 retries, hold a call
    # for up to 20 minutes): a server that never answers costs a call about
    # timeout_s * (retries + 1) plus MLflow's backoff (2 s, 4 s, ...).
    timeout_s: int = field(default=10, metadata=positive("integer"))
    retries: int = field(
        default=2, metadata=check(lambda v: 0 <= v <= 10, "an integer in [0, 10] (MLflow's limit)")
    )


@dataclass
class WandbConfig:
    """``logger=wandb``: offline unless ``mode: online``; runs under ``<dir>/wandb/``."""

    project: str = field(
        default="rllab3", metadata=check(lambda v: bool(v.strip()), "a non-empty name")
    )
    entity: str | None = None
    mode: WandbMode = WandbMode.offline
    dir: str = field(default="outputs", metadata=check(lambda v: bool(v.strip()), "a path"))
    # online: wandb.init's time limit (W&B's init_timeout) and each HTTP request's
    # (WANDB_HTTP_TIMEOUT); offline runs make no request
    timeout_s: int = field(default=30, metadata=positive("integer"))


@dataclass
class LoggerConfig:
    """The ``logger`` group (``rllab3.tracking``): trackers beside the CSVs, any combination."""

    tensorboard: bool = False
    mlflow: MlflowConfig | None = None
    wandb: WandbConfig | None = None
    video: bool = False  # the test episode as an mp4 artifact (mlflow / wandb)
    send_every: int = field(default=100, metadata=positive("integer"))  # episodes per send
    # At the run's end, the sender's time to send what is left; then the run goes on (one
    # warning line per tracker says what was not sent) and the sender is ended.
    finish_timeout_s: float = field(default=120.0, metadata=positive())


@dataclass
class CheckpointConfig:
    every_episodes: int = field(default=500, metadata=positive("integer"))  # REINFORCE
    every_steps: int = field(default=10000, metadata=positive("integer"))  # SB3


@dataclass
class RunConfig:
    """The whole run. ``algo`` and ``baseline`` hold the dataclass of the chosen option (the
    algorithm's schema is the registry's, beside its algorithm)."""

    algo: Any
    baseline: Any
    env: EnvConfig
    seed: int = field(default=0, metadata={**seed_range(), ROLE: SEEDING})
    threads: int = field(default=1, metadata={**positive("integer"), ROLE: RECORDING})
    eval: EvalConfig = field(default_factory=EvalConfig)
    progress: ProgressMode = field(default=ProgressMode.auto, metadata={ROLE: HOW_STARTED})
    logger: LoggerConfig = field(default_factory=LoggerConfig, metadata={ROLE: RECORDING})
    checkpoint: CheckpointConfig = field(
        default_factory=CheckpointConfig, metadata={ROLE: RECORDING}
    )
    # continue the run in hydra.run.dir from its last checkpoint
    resume: bool = field(default=False, metadata={ROLE: HOW_STARTED})
    # allow starting into a directory that holds a completed run
    overwrite: bool = field(default=False, metadata={ROLE: HOW_STARTED})
    # load SB3 zips / replay buffers with SB3's own unpickling
    trust_pickles: bool = field(default=False, metadata={ROLE: HOW_STARTED})
    experiment_name: str | None = field(default=None, metadata={ROLE: RECORDING})
    # where the algorithm's settings came from: a preset (rllab3.hyperparams), none by default
    hyperparams: HyperparamsConfig = field(default_factory=HyperparamsConfig)


def role_keys(schema: type, role: str, prefix: str = "") -> list[str]:
    """The dotted keys of ``schema`` (nested dataclasses too) whose field metadata has ``role``."""
    keys, types = [], typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        key, tp = f"{prefix}{f.name}", types[f.name]
        if f.metadata.get(ROLE) == role:
            keys.append(key)
        elif isinstance(tp, type) and dataclasses.is_dataclass(tp):
            keys += role_keys(tp, role, f"{key}.")
    return keys


# How a run is started or shown, never what it computes: left out when a directory's run is
# compared with a job's config (the plan), of a group's key, and of a sweep job's name.
NOT_COMPARED = tuple(role_keys(RunConfig, HOW_STARTED))
# Keys that do not define what a run measures: the report's settings leave them out, and the
# seeds. Algorithm sections are typed per algorithm (the registry): their logging cadence too.
NOT_A_SETTING = (
    *role_keys(RunConfig, SEEDING),
    *NOT_COMPARED,
    *role_keys(RunConfig, RECORDING),
    "algo.log_every",
)


def to_container(run: RunConfig) -> dict[str, Any]:
    """Plain dict (enums as strings) of a validated config, for config.yaml and summaries."""
    return OmegaConf.to_container(OmegaConf.structured(run), enum_to_str=True)  # type: ignore
