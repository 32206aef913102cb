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

from rllab3.extras import needs_extra
from rllab3.messages import shorten, shorten_words, shown


class ConfigError(ValueError):
    """A bad config value: ``key`` and a human sentence saying what is allowed."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key


# How a command trusts what it reads from a run directory: pickles and names of code alike.
TRUST_FLAGS = "python -m rllab3.evaluate --trust, or trust_pickles=true"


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
class ModelChoice(enum.StrEnum):
    best = "best"
    final = "final"


class Progress(enum.StrEnum):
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
class EnvConfig:
    """An ``env`` option: a gymnasium id and its kwargs (``name`` labels the preset)."""

    name: str = "continuous_cartpole"
    id: str = "ContinuousCartPole-v0"
    kwargs: dict[str, Any] = field(default_factory=dict)
    max_episode_steps: int | None = field(
        default=None, metadata=check(lambda v: v > 0, "a positive integer, or null (the spec's)")
    )
    time_limit_terminal: bool = False


# Keys added to ``env`` after runs were written: an old config.yaml names the preset only.
PRESET_IDS = {"continuous_cartpole": "ContinuousCartPole-v0", "cartpole": "CartPole-v1"}


def with_added_keys(config: dict[str, Any]) -> dict[str, Any]:
    """A run's config.yaml with the keys added since it was written filled in as it ran
    (``env.id`` from the preset name, ``env.kwargs`` empty, ``logger``'s trackers off and its
    timeouts at their defaults, REINFORCE's ``algo.update`` the compiled engine); a copy, the
    input is unchanged."""
    logger = config.get("logger")
    if isinstance(logger, dict):  # before the logger group, or before its timeouts
        config = {**config, "logger": _with_added_logger_keys(logger)}
    algo = config.get("algo")
    if isinstance(algo, dict) and algo.get("name") == "reinforce" and "update" not in algo:
        config = {**config, "algo": {**algo, "update": "compiled"}}  # ReinforceUpdate's
    env = config.get("env")
    if not isinstance(env, dict) or ("id" in env and "kwargs" in env):
        return config
    env = dict(env)
    if "id" not in env and env.get("name") in PRESET_IDS:
        env["id"] = PRESET_IDS[env["name"]]
    env.setdefault("kwargs", {})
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
    seed: int = field(default=1_000_000, metadata=non_negative())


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
        if section is not None and not (value is None and section is not tp):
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
    plain = with_added_keys({"env": plain})["env"]
    if isinstance(plain, dict) and "id" not in plain:  # never the schema's default silently
        raise ConfigError(
            "env.id",
            f"missing, and env.name={plain.get('name')!r} names no preset whose id is known "
            f"({', '.join(PRESET_IDS)}); set env.id=<a registered gymnasium id>",
        )
    return OmegaConf.create(plain)


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return shorten_words(text.split(" was raised from the environment creator")[0])


def check_env(env: EnvConfig) -> Any:
    """The env the config names exists and takes its kwargs; returns its action space.

    Makes the env once (cheap: no episode is run) so what its constructor refuses is an error
    here, before any run directory exists.
    """
    import gymnasium as gym

    from rllab3 import envs

    spec = None
    if not envs.is_lab_cartpole(env):
        try:
            spec = envs.find_spec(env.id)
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


def to_container(run: RunConfig) -> dict[str, Any]:
    """Plain dict (enums as strings) of a validated config, for config.yaml and summaries."""
    return OmegaConf.to_container(OmegaConf.structured(run), enum_to_str=True)  # type: ignore
