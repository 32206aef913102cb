"""Hydra composition for pre-flight: every job's overrides, its composed config, and Hydra's
multi-line errors as one line naming the key and what is allowed."""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from rllab3.config import ConfigError
from rllab3.extras import PLUGIN_OPTIONS, needs_extra
from rllab3.launch import presets
from rllab3.messages import shorten, shorten_words, shown
from rllab3.registry import validate

# Hydra flags after which argv is not a list of overrides (or that only print something).
PASSTHROUGH_FLAGS = {
    "--help",
    "-h",
    "--hydra-help",
    "--version",
    "--cfg",
    "-c",
    "--info",
    "-i",
    "--shell-completion",
    "-sc",
    "--config-path",
    "-cp",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--package",
    "-p",
    "--experimental-rerun",
}
SWEPT_KEYS_ENV = "RLLAB3_SWEPT_KEYS"  # set by pre-flight for the sweep's jobs (workers inherit)
_NEVER_IN_DIRNAME = ("hydra", "experiment", "progress")  # unless swept


def job_dirname(task_overrides: Any) -> str:
    """A sweep job's directory name from its swept keys: ``baseline=none,seed=3``.

    Used as ``hydra.sweep.subdir``. Only the keys that vary across the sweep name the folder
    (the fixed ones are in every job's config.yaml anyway); without that knowledge (a sweep
    not started through ``python -m rllab3``) every override except Hydra's own names it.
    """
    swept = [k for k in os.environ.get(SWEPT_KEYS_ENV, "").split(",") if k]
    parts = []
    for item in task_overrides:
        key = str(item).split("=", 1)[0].lstrip("+~")
        if key in swept or (not swept and key.split(".")[0].split("/")[0] not in _NEVER_IN_DIRNAME):
            parts.append(str(item).lstrip("+~").replace("/", "_"))
    return ",".join(parts) or "job"


def experiment_dirname(name: Any) -> str:
    """A sweep directory's experiment part (``hydra.sweep.dir``): ``experiment_name``, or
    ``adhoc`` while it is null."""
    return "adhoc" if name is None else str(name)


def run_name(algo: Any, baseline: Any, env_id: Any) -> str:
    """A single run's directory name from what it runs: ``ppo_Pendulum-v1``,
    ``reinforce_constant_ContinuousCartPole-v0`` (a baseline only where the algorithm takes
    one; ``module:EnvId`` as ``module_EnvId``)."""
    from rllab3.registry import ALGORITHMS

    entry = ALGORITHMS.get(str(algo))
    parts = [str(algo), *([str(baseline)] if entry is None or entry.uses_baseline else [])]
    return "_".join([*parts, str(env_id).replace(":", "_").replace("/", "_")])


if not OmegaConf.has_resolver("rllab3_run_name"):
    OmegaConf.register_new_resolver("rllab3_run_name", run_name)
if not OmegaConf.has_resolver("rllab3_job_dirname"):
    OmegaConf.register_new_resolver("rllab3_job_dirname", job_dirname)
if not OmegaConf.has_resolver("rllab3_experiment"):
    OmegaConf.register_new_resolver("rllab3_experiment", experiment_dirname)


def conf_dir() -> Path:
    """``rllab3/conf`` inside an installed wheel, else the checkout's top-level ``conf/``."""
    package = Path(__file__).resolve().parents[1]
    packaged = package / "conf"
    return packaged if packaged.is_dir() else package.parents[1] / "conf"


def is_multirun(argv: list[str]) -> bool:
    return any(a in ("-m", "--multirun") for a in argv)


def passes_through(argv: list[str]) -> bool:
    """``argv`` asks Hydra for something other than runs (help, ``--cfg``, another config)."""
    return any(a.split("=")[0] in PASSTHROUGH_FLAGS for a in argv)


def job_overrides(argv: list[str]) -> list[list[str]] | None:
    """The override list of every job ``argv`` would launch (None: leave it to Hydra)."""
    from hydra import initialize_config_dir

    if passes_through(argv):
        return None
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
        return plan_jobs(argv)[0]


def plan_jobs(argv: list[str]) -> tuple[list[list[str]], DictConfig | None]:
    """Every job's overrides, and (sweeps) the config the launching process composes; inside an
    initialised Hydra. A tuning sweep's jobs are those that compose every option of its space."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    overrides = [a for a in argv if not a.startswith("-")]
    if not is_multirun(argv):
        return [overrides], None
    parser = OverridesParser.create()
    parsed = parser.parse_overrides(overrides)
    base = compose_job([o.input_line for o in parsed if not o.is_sweep_override()], preset=False)
    params = OmegaConf.select(base, "hydra.sweeper.params") or {}
    # As Hydra's basic sweeper: the config's sweeper.params first, the command line after.
    from_config = [f"{k}={v}" for k, v in params.items()]
    if is_tuning(base):
        return _tuning_jobs(base, [*from_config, *overrides]), base
    all_overrides = parser.parse_overrides(from_config) + parsed
    swept = [o.get_key_element().lstrip("+~") for o in all_overrides if o.is_sweep_override()]
    os.environ[SWEPT_KEYS_ENV] = ",".join(swept)
    return expand(all_overrides), base


def expand(overrides: list[Any]) -> list[list[str]]:
    """The jobs of a basic sweep: the product of every key's values, later keys varying
    fastest and a key given twice taking its last value (Hydra's ``BasicSweeper``'s order)."""
    from hydra.errors import HydraException

    values: dict[str, list[str]] = {}
    for override in overrides:
        key = override.get_key_element()
        if not override.is_sweep_override():
            values[key] = [f"{key}={override.get_value_element_as_str()}"]
        elif override.is_discrete_sweep():
            values[key] = [f"{key}={v}" for v in override.sweep_string_iterator()]
        else:
            kind = override.value_type.name if override.value_type else "this sweep"
            raise HydraException(f"BasicSweeper does not support sweep type : {kind}")
    return [list(job) for job in itertools.product(*values.values())]


def is_tuning(controller: DictConfig | None) -> bool:
    """The sweep is an Optuna study (``hydra/sweeper=optuna``, rllab3's sweeper plugin)."""
    choices = OmegaConf.select(controller, "hydra.runtime.choices", default=None) or {}
    return choices.get("hydra/sweeper") == "optuna"


def _tuning_jobs(controller: DictConfig, lines: list[str]) -> list[list[str]]:
    """A study's sweeper keys and search space checked; the jobs that between them compose
    every option of the space (:func:`rllab3.tuning.space.probe_jobs`), to validate."""
    from rllab3.tuning.settings import check_settings, check_space_keys
    from rllab3.tuning.space import parse_space, probe_jobs

    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ConfigError("hydra/sweeper", needs_extra("optuna (Optuna 5)", "tune")) from None
    settings = OmegaConf.to_container(controller.hydra.sweeper)
    check_settings(settings)
    space = parse_space(lines)
    fixed = [line.split("=", 1)[0].lstrip("+~") for line in space.fixed]
    check_space_keys([p.key for p in space.params] + fixed)
    if settings["sampler"] == "grid":
        space.grid()
    return probe_jobs(space, settings["seeds"][0])


# Env options made for a family of ids rather than one: any id (gymnasium), any Atari game.
ANY_ID_PRESETS = ("gymnasium", "atari")


def check_env_choice(cfg: DictConfig, overrides: list[str]) -> None:
    """``env.id=X`` on a preset (``env=<name>`` not of :data:`ANY_ID_PRESETS`) would run X with
    the preset's time limit, rewards and kwargs, and record the preset's name: refused, naming
    the way to choose an env by its id. Naming the preset's own id is allowed."""
    chosen = OmegaConf.select(cfg, "hydra.runtime.choices.env", default=None)
    given = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") == "env.id"]
    if not given or chosen in (None, *ANY_ID_PRESETS):
        return
    preset = compose_job([o for o in overrides if o not in given]).env.id
    if str(cfg.env.id) != str(preset):
        env_id = shown(str(cfg.env.id))
        raise ConfigError(
            "env.id",
            f"got {env_id}, but env={chosen} is the preset of {preset} (its time limit, rewards "
            f"and kwargs); choose an env by its id with env=gymnasium "
            f"env.id={shorten(str(cfg.env.id))}",
        )


def compose_job(overrides: list[str], preset: bool = True) -> DictConfig:
    """Hydra's compose (inside an initialised Hydra), its errors as one :class:`ConfigError`;
    with its ``hyperparams`` preset applied (:mod:`rllab3.launch.presets`) unless ``preset``
    is false (a sweep's base config, whose jobs choose their own envs)."""
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    except (HydraException, OmegaConfBaseException, ValueError, OSError) as err:
        # ValueError: e.g. an integer of more digits than Python converts; OSError: a group
        # option whose name is too long for a file name
        raise composition_error(err, overrides) from None
    return presets.apply(cfg, conf_dir()) if preset else cfg


def composition_error(err: Exception, overrides: list[str]) -> ConfigError:
    """Hydra's multi-line composition error as one line naming the key and what is allowed."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError

    if isinstance(err, ValueError) and "integer string conversion" in str(err):
        longest = max(overrides, key=len, default="")
        key, _, value = longest.partition("=")
        return ConfigError(
            key.lstrip("+~"), f"got an integer of {len(value)} digits, too long to be read"
        )
    if isinstance(err, MissingConfigException) and err.missing_cfg_file:
        group, _, option = err.missing_cfg_file.rpartition("/")
        if (group, option) in PLUGIN_OPTIONS:  # e.g. hydra/launcher=slurm builds on submitit's
            chosen = next((o for o in overrides if o.startswith(f"{group}=")), f"{group}={option}")
            return ConfigError(group, needs_extra(chosen, PLUGIN_OPTIONS[group, option]))
        options = err.options or GlobalHydra.instance().config_loader().get_group_options(group)
        return ConfigError(group, f"no option {option!r}; choose one of: {', '.join(options)}")
    cause = err.__cause__
    if isinstance(cause, ConfigAttributeError | ConfigKeyError) and cause.full_key:
        return _unknown_key_error(str(cause.full_key), overrides) or ConfigError("", one_line(err))
    return _group_value_error(overrides) or ConfigError("", one_line(err))


def _group_value_error(overrides: list[str]) -> ConfigError | None:
    """``env=3``: a config group given something that is not an option's name."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    loader = GlobalHydra.instance().config_loader()
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except (HydraException, ValueError):
        return None  # a syntax error: Hydra's own sentence says where
    for override in parsed:
        group = override.key_or_group.lstrip("+~")
        options = loader.get_group_options(group)
        value = override.value()
        if options and not isinstance(value, str | list):
            return ConfigError(group, f"got {shown(value)}; choose one of: {', '.join(options)}")
    return None


def _unknown_key_error(key: str, overrides: list[str]) -> ConfigError | None:
    """``algo.foo=1`` for a key the config lacks: what ``+algo.foo=1`` would say (the section's
    keys, from the schemas), or how to add it where the schema accepts it (e.g. policy_kwargs)."""
    from hydra import compose
    from hydra.errors import HydraException

    line = next((o for o in overrides if o.split("=", 1)[0] == key), None)
    if line is None:
        return None
    added = [f"+{o}" if o is line else o for o in overrides]
    try:
        composed = compose("config", overrides=added, return_hydra_config=True)
        validate(presets.apply(composed, conf_dir()))
    except ConfigError as err:
        return err
    except HydraException:
        return None
    return ConfigError(key, f"not in the config yet; add it with +{line}")


def one_line(err: Exception) -> str:
    """Hydra's message on one line, without its config search path listing."""
    text = str(err).split("\nConfig search path:")[0]
    lines = [part.strip() for part in text.splitlines() if part.strip()]
    sentences = [line if line[-1] in ".?!:" else f"{line}." for line in lines]
    override = getattr(err, "override", None)  # OverrideParseException: name what failed
    prefix = [f"cannot parse {override!r}:"] if isinstance(override, str) else []
    return shorten_words(" ".join(prefix + sentences)) or type(err).__name__


def job_config(cfg: DictConfig) -> DictConfig:
    """A job's config as Hydra composed it (in a job: the task's), its preset applied once."""
    return presets.apply(cfg, conf_dir())


def run_config(cfg: DictConfig) -> Any:
    """The validated :class:`~rllab3.config.RunConfig` of a composed job (Hydra's node aside),
    its ``hyperparams`` preset applied (unless it was)."""
    cfg = job_config(cfg)
    return validate(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]))
