"""Validation of a composed config against the schemas of :mod:`rllab3.config`: types, unknown
keys and ranges, each problem one :class:`~rllab3.fields.ConfigError` naming the key and what it
allows; then what needs the env itself (its spaces, renders) and the trackers' packages. The
registry (:func:`rllab3.registry.validate`) adds the algorithm's schema and checks."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import types
import typing
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import ConfigKeyError, OmegaConfBaseException, ValidationError

from rllab3.config import (
    BASELINES,
    PRESET_IDS,
    EnvConfig,
    LoggerConfig,
    RunConfig,
    with_added_keys,
)
from rllab3.extras import needs_extra
from rllab3.fields import ConfigError, in_words
from rllab3.messages import first_line, shorten, shorten_words, shown


def _section_type(tp: Any) -> type | None:
    """The dataclass of a section's annotation (``X`` or an optional ``X | None``), else None."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        optional = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(optional) == 1 and dataclasses.is_dataclass(optional[0]):
            return optional[0]  # an optional section (algo.action_noise)
    return tp if isinstance(tp, type) and dataclasses.is_dataclass(tp) else None


def _list_item_type(tp: Any) -> type | None:
    """The dataclass of a list of sections' items (``list[X]``: env.wrappers), else None."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is list and len(args) == 1 and dataclasses.is_dataclass(args[0]):
        return args[0]
    return None


def _field_type(schema: type, dotted: str) -> Any:
    """The annotated type of ``dotted`` (e.g. ``policy.std``) inside ``schema``."""
    tp: Any = schema
    for part in dotted.split("."):
        name, _, index = part.partition("[")  # wrappers[0]: an item of a list of sections
        tp = _section_type(tp)
        if tp is None:
            return None
        hints = typing.get_type_hints(tp)
        if name not in hints:
            return None
        tp = hints[name] if not index else _list_item_type(hints[name])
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
            f"got {_value_repr(err)}, expected {in_words(tp) if tp else 'a valid value'}",
        ) from None
    except OmegaConfBaseException as err:  # missing mandatory values and the like
        raise ConfigError(prefix, first_line(err, None)) from None
    _check_ranges(obj, prefix)
    return obj


def _value_repr(err: ValidationError) -> str:
    msg = str(err)
    if msg.startswith("Value '"):
        return shown(msg.split("'")[1])
    if msg.startswith("Invalid value '"):
        return shown(msg.split("'")[1])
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
        if _list_item_type(tp) is not None:
            _check_raw_list(_list_item_type(tp), value, key)
        elif section is not None and not (value is None and section is not tp):
            if not isinstance(value, DictConfig | dict):
                names = [g.name for g in dataclasses.fields(section)]
                raise ConfigError(
                    key,
                    f"got {shown(value)}, expected a mapping of {', '.join(names)} "
                    + (
                        "(or null)"
                        if section is not tp
                        else f"(set one key, e.g. {key}.{names[0]}=...)"
                    ),
                )
            _check_raw(section, value, key)
        elif tp is bool and not isinstance(value, bool):
            raise ConfigError(key, f"got {shown(value)}, expected true or false")
        elif typing.get_origin(tp) is dict and not isinstance(value, DictConfig | dict | None):
            raise ConfigError(key, f"got {shown(value)}, expected a mapping (or null)")


def _check_raw_list(item: type, value: Any, key: str) -> None:
    """A list of sections (``env.wrappers``): a list, each item a mapping of its keys."""
    names = ", ".join(g.name for g in dataclasses.fields(item))
    if not isinstance(value, ListConfig | list):
        raise ConfigError(key, f"got {shown(value)}, expected a list of mappings of {names}")
    for i, entry in enumerate(value):
        if not isinstance(entry, DictConfig | dict):
            raise ConfigError(f"{key}[{i}]", f"got {shown(entry)}, expected a mapping of {names}")
        unknown = [str(k) for k in entry if k not in {g.name for g in dataclasses.fields(item)}]
        if unknown:
            raise ConfigError(f"{key}[{i}].{unknown[0]}", f"unknown key; {key}[{i}] takes: {names}")
        _check_raw(item, entry, f"{key}[{i}]")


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
        if isinstance(value, list) and value and dataclasses.is_dataclass(value[0]):
            for i, item in enumerate(value):  # a list of sections (env.wrappers)
                _check_ranges(item, f"{key}[{i}]")
            continue
        _, allowed = f.metadata.get("check", (None, ""))
        found = _non_finite(value, key) if f.metadata.get("finite", True) else None
        if found:
            where, bad = found
            what = allowed if allowed and where == key else "a finite number"
            raise ConfigError(
                where, f"got {shown(bad)}, expected {what}; inf and nan are not allowed"
            )
        if "check" in f.metadata and value is not None:
            predicate, allowed = f.metadata["check"]
            if not predicate(value):
                raise ConfigError(key, f"got {shown(value)}, expected {allowed}")


def _option(section: Any, group: str, registry: dict[str, type]) -> type:
    name = section.get("name") if isinstance(section, DictConfig) else None
    if name not in registry:
        raise ConfigError(
            f"{group}.name", f"got {shown(name)}, expected one of {', '.join(registry)}"
        )
    return registry[name]


def _env_node(node: DictConfig) -> DictConfig:
    """The ``env`` node, an old run's filled in (:func:`with_added_keys`); ``id`` required."""
    if OmegaConf.is_missing(node, "id"):
        raise ConfigError(
            "env.id",
            "required: a registered gymnasium id, e.g. env=gymnasium env.id=Pendulum-v1 "
            "(or module:EnvId, the module registering EnvId)",
        )
    plain = OmegaConf.to_container(node, resolve=True)
    if isinstance(plain, dict) and plain.get("kwargs", {}) is None:
        plain["kwargs"] = {}  # the presets' null (so that env.kwargs={a: 1} can replace it)
    for wrapper in plain.get("wrappers") or [] if isinstance(plain, dict) else []:
        if isinstance(wrapper, dict) and wrapper.get("kwargs", {}) is None:
            wrapper["kwargs"] = {}  # a wrapper without arguments
    plain = with_added_keys({"env": plain})["env"]
    if isinstance(plain, dict) and "id" not in plain:  # never the schema's default silently
        raise ConfigError(
            "env.id",
            f"missing, and env.name={plain.get('name')!r} names no preset whose id is known "
            f"({', '.join(PRESET_IDS)}); set env.id=<a registered gymnasium id>",
        )
    return OmegaConf.create(plain)


def _first_line(err: BaseException) -> str:
    return shorten_words(first_line(err, None).split(" was raised from the environment creator")[0])


def check_env(env: EnvConfig) -> Any:
    """The env the config names exists and takes its kwargs; returns its action space.

    Makes the env once (cheap: no episode is run) so what its constructor refuses is an error
    here, before any run directory exists.
    """
    import gymnasium as gym

    from rllab3 import envs
    from rllab3.envs.wrappers import WrapperFailed, check_wrappers

    check_wrappers(env.wrappers)
    spec = None
    if not envs.is_lab_cartpole(env):
        try:
            spec = envs.find_spec(env.id)
        except gym.error.DependencyNotInstalled as err:  # an ALE id without ale-py
            raise ConfigError("env.id", _first_line(err)) from None
        except ModuleNotFoundError as err:
            raise ConfigError(
                "env.id",
                f"got {shown(env.id)}: cannot import module {shown(err.name)} (module:EnvId)",
            ) from None
        except gym.error.Error as err:
            raise ConfigError(
                "env.id",
                f"got {shown(env.id)}, not a registered gymnasium id ({_first_line(err)}); "
                "see gymnasium.pprint_registry()",
            ) from None
    limit = env.max_episode_steps or (spec.max_episode_steps if spec else 500)
    if env.time_limit_terminal and limit is None:
        raise ConfigError(
            "env.time_limit_terminal",
            f"true needs a time limit; {env.id} registers none: set env.max_episode_steps",
        )
    try:
        obs_space, action_space = envs.env_spaces(env)
    except WrapperFailed as failed:
        wrapper = env.wrappers[failed.index]
        raise ConfigError(
            f"env.wrappers[{failed.index}]",
            f"{shorten(wrapper.name)} refused {shorten(f'kwargs={wrapper.kwargs}')} on "
            f"{shorten(env.id)} ({type(failed.error).__name__}: {_first_line(failed.error)})",
        ) from None
    except gym.error.DependencyNotInstalled as err:
        raise ConfigError("env.id", f"{env.id} needs a package: {_first_line(err)}") from None
    except Exception as err:  # whatever the env's constructor raises for what it was given
        key = "env.kwargs" if env.kwargs else "env.id"
        given = shorten(f"env.kwargs={env.kwargs}" if env.kwargs else f"env.id={env.id}")
        raise ConfigError(
            key, f"{shorten(env.id)} refused {given} ({type(err).__name__}: {_first_line(err)})"
        ) from None
    if not isinstance(obs_space, gym.spaces.Box):
        raise ConfigError(
            "env",
            f"env={env.name} ({env.id}) observes {obs_space}; rllab3 trains on Box observations",
        )
    return action_space


def check_actions(algo: str, registry: dict[str, Any], env: EnvConfig, space: Any) -> None:
    """The algorithm handles the env's action space (read from the env, never its name)."""
    from gymnasium import spaces

    where = f"env={env.name} ({env.id}) has {space}"
    if isinstance(space, spaces.Discrete):
        kind, takes = "a continuous (Box)", "discrete_actions"
    elif isinstance(space, spaces.Box):
        kind, takes = "a discrete (Discrete)", "continuous_actions"
    else:
        raise ConfigError("env", f"{where}; rllab3 trains on Discrete and Box action spaces only")
    if getattr(registry[algo], takes):
        return
    able = [name for name, entry in registry.items() if getattr(entry, takes)]
    raise ConfigError(
        "env",
        f"algo={algo} needs {kind} action space; {where} (use algo={' or algo='.join(able)}, "
        "or an env whose action space it takes)",
    )


def check_one_env(algo: str, env: Any) -> None:
    """An algorithm that trains on one gymnasium env (REINFORCE) refuses SB3's VecEnv wrappers,
    ``env.frame_stack`` > 1 and ``env.normalize`` on; read from the composed ``env`` node (its
    types are checked after, with the schema)."""
    if not isinstance(env, DictConfig):
        return
    instead = "use an SB3 algorithm, e.g. algo=ppo"
    stack, normalize = env.get("frame_stack", 1), env.get("normalize")
    if isinstance(stack, int) and not isinstance(stack, bool) and stack != 1:
        raise ConfigError(
            "env.frame_stack",
            f"got {stack}, expected 1: algo={algo} trains on one gymnasium env, not on SB3's "
            f"VecFrameStack (stack frames with env.wrappers' FrameStackObservation, or {instead})",
        )
    if isinstance(normalize, DictConfig) and True in (normalize.get(k) for k in ("obs", "reward")):
        raise ConfigError(
            "env.normalize",
            f"expected obs and reward false: algo={algo} trains on one gymnasium env, not on "
            f"SB3's VecNormalize ({instead})",
        )


def validate_run(cfg: DictConfig, algo_schema: type) -> RunConfig:
    """Check a composed config (without its ``hydra`` node) against the schemas, ``algo``
    against ``algo_schema`` (the registry's :func:`rllab3.registry.validate` picks it and adds
    the checks that depend on the algorithm), and return the typed run config."""
    for section in ("algo", "baseline", "env"):
        if not isinstance(cfg.get(section), DictConfig):
            raise ConfigError(
                section,
                f"got {shown(cfg.get(section))}, expected a mapping (choose {section}=<option>)",
            )
    algo = _merge(algo_schema, cfg.algo, "algo")
    baseline = _merge(_option(cfg.baseline, "baseline", BASELINES), cfg.baseline, "baseline")
    env = _merge(EnvConfig, _env_node(cfg.env), "env")
    top = {k: v for k, v in cfg.items() if k not in ("algo", "baseline", "env", "hydra")}
    run = _merge(RunConfig, {"algo": {}, "baseline": {}, "env": {}, **top}, "")
    run.algo, run.baseline, run.env = algo, baseline, env

    check_logger(run.logger)
    if run.logger.video:
        check_video(run.env)
    return run


def check_video(env: EnvConfig) -> None:
    """``logger.video=true``: the env draws rgb_array frames (before any run directory)."""
    from rllab3.envs.render import check_renders

    try:
        check_renders(env)
    except Exception as err:  # e.g. gymnasium's DependencyNotInstalled (no pygame)
        raise ConfigError(
            "logger.video",
            f"env={env.name} ({env.id}) cannot render rgb_array frames "
            f"({type(err).__name__}: {_first_line(err)})",
        ) from None


# The packages each tracker needs, and the extra that installs them.
TRACKER_PACKAGES = {
    "tensorboard": ("tensorboard", "tensorboard"),
    "mlflow": ("mlflow", "tracking"),
    "wandb": ("wandb", "tracking"),
    "video": ("imageio_ffmpeg", "tracking"),
}


def check_logger(logger: LoggerConfig) -> None:
    """The chosen trackers' packages are installed; ``video`` has a tracker to go to."""
    chosen = [
        name
        for name, on in (
            ("tensorboard", logger.tensorboard),
            ("mlflow", logger.mlflow is not None),
            ("wandb", logger.wandb is not None),
            ("video", logger.video),
        )
        if on
    ]
    if logger.video and logger.mlflow is None and logger.wandb is None:
        raise ConfigError(
            "logger.video", "true needs a tracker to attach it to: logger=mlflow, wandb or many"
        )
    for name in chosen:
        module, extra = TRACKER_PACKAGES[name]
        if importlib.util.find_spec(module) is None:
            key = "logger.tensorboard" if name == "tensorboard" else f"logger.{name}"
            raise ConfigError(key, needs_extra(f"the {module} package", extra))
