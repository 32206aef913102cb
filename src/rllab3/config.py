"""Typed configuration: one dataclass per config group option, validated before any training.

The YAML files under ``conf/`` stay plain and readable; this module is their schema. A composed
config is merged into these dataclasses (types are checked and coerced by OmegaConf, unknown
keys are refused), then every field's range check runs. Stricter than OmegaConf: a boolean
takes true or false only (not ``2`` or ``yes``), a section (``eval``) must be a mapping, and
every number, nested ones included, must be finite unless its field says otherwise
(``check(..., finite=False)``). Any problem becomes one
:class:`ConfigError` naming the key and what it allows; the CLI prints it on one line and exits
with status 2 before a run directory exists.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib.util
import math
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigKeyError, OmegaConfBaseException, ValidationError


class ConfigError(ValueError):
    """A bad config value: ``key`` and a human sentence saying what is allowed."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key


# numpy's legacy global seeding (np.random.seed, SB3's set_random_seed) takes 32-bit seeds only.
MAX_SEED = 2**32 - 1
# The test holds every episode in memory at once (the batched CartPole) or runs them one by one
# (other envs): 1000 times the study's 100 takes seconds to minutes, more is a typo.
MAX_TEST_EPISODES = 100_000


def check(predicate: Callable[[Any], bool], allowed: str, finite: bool = True) -> dict[str, Any]:
    """Field metadata: ``predicate(value)`` must hold; ``allowed`` says what is allowed.

    Every number in a field (nested ones too) must be finite unless ``finite=False``; the
    predicate then sees inf and nan itself.
    """
    return {"check": (predicate, allowed), "finite": finite}


def positive(kind: str = "number") -> dict[str, Any]:
    return check(lambda v: v > 0, f"a positive {kind}")


def non_negative(kind: str = "integer") -> dict[str, Any]:
    return check(lambda v: v >= 0, f"a non-negative {kind}")


def seed_range() -> dict[str, Any]:
    return check(lambda v: 0 <= v <= MAX_SEED, "an integer in [0, 2**32 - 1] (numpy's seeds)")


def episode_count() -> dict[str, Any]:
    return check(
        lambda v: 0 < v <= MAX_TEST_EPISODES, f"a positive integer up to {MAX_TEST_EPISODES}"
    )


def in_unit_interval(closed_right: bool = True) -> dict[str, Any]:
    if closed_right:
        return check(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]")
    return check(lambda v: 0.0 <= v < 1.0, "a number in [0, 1)")


# ----------------------------------------------------------------------------- choices
class Squash(enum.StrEnum):
    none = "none"
    tanh = "tanh"


class Init(enum.StrEnum):
    normal = "normal"
    default = "default"


class ModelChoice(enum.StrEnum):
    best = "best"
    final = "final"


class Progress(enum.StrEnum):
    auto = "auto"
    bar = "bar"
    lines = "lines"
    off = "off"


# ----------------------------------------------------------------------------- algo group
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
    log_every: int = field(default=100, metadata=positive("integer"))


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
class EnvConfig:
    name: str = "continuous_cartpole"
    max_episode_steps: int = field(default=500, metadata=positive("integer"))
    time_limit_terminal: bool = True


ENVS = ("continuous_cartpole", "cartpole")
DISCRETE_ENVS = ("cartpole",)


# ----------------------------------------------------------------------------- top level
@dataclass
class EvalConfig:
    episodes: int = field(default=100, metadata=episode_count())
    model: ModelChoice = ModelChoice.best
    seed: int = field(default=1_000_000, metadata=non_negative())


@dataclass
class LoggerConfig:
    tensorboard: bool = False


@dataclass
class CheckpointConfig:
    every_episodes: int = field(default=500, metadata=positive("integer"))  # REINFORCE
    every_steps: int = field(default=10000, metadata=positive("integer"))  # SB3


@dataclass
class RunConfig:
    """The whole run. ``algo`` and ``baseline`` hold the dataclass of the chosen option."""

    algo: Any
    baseline: Any
    env: EnvConfig
    seed: int = field(default=0, metadata=seed_range())
    threads: int = field(default=1, metadata=positive("integer"))
    eval: EvalConfig = field(default_factory=EvalConfig)
    progress: Progress = Progress.auto
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    resume: bool = False  # continue the run in hydra.run.dir from its last checkpoint
    overwrite: bool = False  # allow starting into a directory that holds a completed run
    trust_pickles: bool = False  # load SB3 zips / replay buffers with SB3's own unpickling
    experiment_name: str | None = None


# ----------------------------------------------------------------------------- validation
def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is getattr(__import__("types"), "UnionType", None):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return " or ".join(_describe(a) for a in args) + " (or null)"
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "one of " + ", ".join(m.value for m in tp)
    return {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _section_type(tp: Any) -> type | None:
    """The dataclass of a section's annotation (``X`` or an optional ``X | None``), else None."""
    optional = [a for a in typing.get_args(tp) if a is not type(None)]
    if len(optional) == 1 and dataclasses.is_dataclass(optional[0]):
        return optional[0]  # an optional section (algo.action_noise)
    return tp if isinstance(tp, type) and dataclasses.is_dataclass(tp) else None


def _field_type(schema: type, dotted: str) -> Any:
    """The annotated type of ``dotted`` (e.g. ``policy.std``) inside ``schema``."""
    tp: Any = schema
    for part in dotted.split("."):
        tp = _section_type(tp)
        if tp is None:
            return None
        hints = typing.get_type_hints(tp)
        if part not in hints:
            return None
        tp = hints[part]
    return tp


def _merge(schema: type, node: Any, prefix: str) -> Any:
    """Merge ``node`` into ``schema``; return the dataclass instance or raise ConfigError."""
    try:
        _check_raw(schema, node, prefix)
        merged = OmegaConf.merge(OmegaConf.structured(schema), node)
        obj = OmegaConf.to_object(merged)
    except ConfigKeyError as err:
        key = str(err.key) if err.key is not None else "?"
        where = f"{prefix}.{err.full_key}" if err.full_key else f"{prefix}.{key}"
        section, owner = prefix, schema
        if err.full_key and "." in str(err.full_key):  # a nested section's key
            parent = str(err.full_key).rsplit(".", 1)[0]
            nested = _section_type(_field_type(schema, parent))
            if nested is not None:
                section, owner = f"{prefix}.{parent}".strip("."), nested
        allowed = ", ".join(f.name for f in dataclasses.fields(owner))
        raise ConfigError(
            where.strip("."), f"unknown key; {section or 'the config'} takes: {allowed}"
        ) from None
    except ValidationError as err:
        full = str(err.full_key or err.key or "")
        tp = _field_type(schema, full)
        raise ConfigError(
            f"{prefix}.{full}".strip("."),
            f"got {_value_repr(err)}, expected {_describe(tp) if tp else 'a valid value'}",
        ) from None
    except OmegaConfBaseException as err:  # missing mandatory values and the like
        raise ConfigError(prefix, str(err).splitlines()[0]) from None
    _check_ranges(obj, prefix)
    return obj


def _value_repr(err: ValidationError) -> str:
    msg = str(err)
    if msg.startswith("Value '"):
        return repr(msg.split("'")[1])
    if msg.startswith("Invalid value '"):
        return repr(msg.split("'")[1])
    return "an invalid value"


def _check_raw(schema: type, node: Any, prefix: str) -> None:
    """What OmegaConf would coerce: ``2`` or ``yes`` read as true, a scalar for a section."""
    if not isinstance(node, DictConfig | dict):
        return
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        if f.name not in node:
            continue
        value, tp = node[f.name], hints[f.name]
        key = f"{prefix}.{f.name}".strip(".")
        section = _section_type(tp)
        if section is not None and not (value is None and section is not tp):
            if not isinstance(value, DictConfig | dict):
                names = [g.name for g in dataclasses.fields(section)]
                raise ConfigError(
                    key,
                    f"got {value!r}, expected a mapping of {', '.join(names)} "
                    + (
                        "(or null)"
                        if section is not tp
                        else f"(set one key, e.g. {key}.{names[0]}=...)"
                    ),
                )
            _check_raw(section, value, key)
        elif tp is bool and not isinstance(value, bool):
            raise ConfigError(key, f"got {value!r}, expected true or false")


def _non_finite(value: Any, key: str) -> tuple[str, float] | None:
    """The first inf or nan in ``value`` (a number, or one inside lists and mappings)."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (key, value)
    items: Any = ()
    if isinstance(value, dict):
        items = ((f"{key}.{k}", v) for k, v in value.items())
    elif isinstance(value, list | tuple):
        items = ((f"{key}[{i}]", v) for i, v in enumerate(value))
    for sub_key, sub in items:
        found = _non_finite(sub, sub_key)
        if found:
            return found
    return None


def _check_ranges(obj: Any, prefix: str) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}.{f.name}".strip(".")
        if dataclasses.is_dataclass(value):
            _check_ranges(value, key)
            continue
        _, allowed = f.metadata.get("check", (None, ""))
        found = _non_finite(value, key) if f.metadata.get("finite", True) else None
        if found:
            where, bad = found
            what = allowed if allowed and where == key else "a finite number"
            raise ConfigError(where, f"got {bad!r}, expected {what}; inf and nan are not allowed")
        if "check" in f.metadata and value is not None:
            predicate, allowed = f.metadata["check"]
            if not predicate(value):
                raise ConfigError(key, f"got {value!r}, expected {allowed}")


def _option(section: Any, group: str, registry: dict[str, type]) -> type:
    name = section.get("name") if isinstance(section, DictConfig) else None
    if name not in registry:
        raise ConfigError(f"{group}.name", f"got {name!r}, expected one of {', '.join(registry)}")
    return registry[name]


def validate(cfg: DictConfig) -> RunConfig:
    """Check a composed config (without its ``hydra`` node) and return the typed run config."""
    from rllab3.algorithms import ALGORITHMS  # the registry owns the algo schemas

    for section in ("algo", "baseline", "env"):
        if not isinstance(cfg.get(section), DictConfig):
            raise ConfigError(
                section, f"got {cfg.get(section)!r}, expected a mapping (choose {section}=<option>)"
            )
    algo_entry = ALGORITHMS.get(cfg.algo.get("name")) if "algo" in cfg else None
    if algo_entry is None:
        raise ConfigError("algo.name", f"expected one of {', '.join(ALGORITHMS)}")
    algo = _merge(algo_entry.schema, cfg.algo, "algo")
    baseline = _merge(_option(cfg.baseline, "baseline", BASELINES), cfg.baseline, "baseline")
    env = _merge(EnvConfig, cfg.env, "env")
    top = {k: v for k, v in cfg.items() if k not in ("algo", "baseline", "env", "hydra")}
    run = _merge(RunConfig, {"algo": {}, "baseline": {}, "env": {}, **top}, "")
    run.algo, run.baseline, run.env = algo, baseline, env

    if env.name not in ENVS:
        raise ConfigError("env.name", f"got {env.name!r}, expected one of {', '.join(ENVS)}")
    if env.name == "cartpole" and env.time_limit_terminal:
        raise ConfigError(
            "env.time_limit_terminal",
            "gymnasium's CartPole-v1 truncates at its limit; only false is allowed",
        )
    if algo_entry.uses_baseline is False and baseline.name != "none":
        raise ConfigError(
            "baseline",
            f"got {baseline.name!r}, but algo={algo.name} takes no baseline (baselines"
            " are REINFORCE's); drop the baseline override or use algo=reinforce",
        )
    if env.name in DISCRETE_ENVS and not algo_entry.discrete_actions:
        raise ConfigError(
            "env",
            f"algo={algo.name} needs continuous actions; "
            f"env={env.name} is discrete (use env=continuous_cartpole)",
        )
    if env.name not in DISCRETE_ENVS and not algo_entry.continuous_actions:
        raise ConfigError(
            "env",
            f"algo={algo.name} needs discrete actions; "
            f"env={env.name} is continuous (use env=cartpole)",
        )
    if run.logger.tensorboard and importlib.util.find_spec("tensorboard") is None:
        raise ConfigError(
            "logger.tensorboard",
            "true needs the tensorboard package: pip install 'rllab3[tensorboard]'",
        )
    if algo_entry.extra_check is not None:
        algo_entry.extra_check(run)
    return run


def to_container(run: RunConfig) -> dict[str, Any]:
    """Plain dict (enums as strings) of a validated config, for config.yaml and summaries."""
    return OmegaConf.to_container(OmegaConf.structured(run), enum_to_str=True)  # type: ignore
