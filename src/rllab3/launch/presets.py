"""The ``hyperparams`` group applied to a composed config (:mod:`rllab3.hyperparams`).

Precedence, highest first: the user's own values (the command line's overrides, and any value
an experiment or cell file sets that differs from the group option's YAML), then the preset,
then ``conf/algo/<name>.yaml``. Under ``hyperparams=zoo`` an algorithm argument that neither
the user nor rl-zoo sets takes SB3's default (its schema's, from the constructor), as rl-zoo3
runs it, not the YAML's lab value; rllab3's own keys (``eval_freq``, ``backend``, ...) keep the
YAML's. The config records where the preset came from and what it set (``hyperparams.source``,
``applied``, ``overridden``), so config.yaml says it and re-validating it applies nothing again.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from rllab3.algorithms.sb3_config import RLLAB3_KEYS
from rllab3.config import ConfigError, EnvConfig, PresetChoice
from rllab3.hyperparams import KEY, LAB_VALUES, Preset, zoo_preset
from rllab3.messages import shown
from rllab3.registry import ALGORITHMS

Path_ = tuple[str, ...]
SECTIONS = ("algo", "env", "baseline")
RECORDED = ("source", "applied", "overridden")  # written here, never given


def apply(cfg: DictConfig, conf: Path, hydra: Any = None) -> DictConfig:
    """``cfg`` with its ``hyperparams`` preset applied (a copy; ``cfg`` itself when there is
    nothing to apply or it was applied already). ``hydra``: the job's Hydra node (its
    overrides and group choices), else ``cfg.hydra``; ``conf``: the config directory."""
    overrides, choices = _hydra_info(cfg, hydra)
    for line in overrides:
        key = line.split("=", 1)[0].lstrip("+~")
        if key in (f"{KEY}.{r}" for r in RECORDED):
            raise ConfigError(key, "written by rllab3 as it applies a preset; do not set it")
    section = cfg.get(KEY)
    if not isinstance(section, DictConfig) or section.get("name") != PresetChoice.zoo.value:
        return cfg
    if section.get("source") is not None:
        return cfg  # applied already
    env_id = str(cfg.env.id)
    preset = zoo_preset(
        str(cfg.algo.name), env_id, section.get("env_id"), lambda: _is_atari(env_id)
    )
    check_supported(preset, str(cfg.algo.name))
    return with_preset(cfg, preset, user_values(cfg, overrides, choices, conf))


def with_preset(cfg: DictConfig, preset: Preset, given: dict[str, dict[Path_, Any]]) -> DictConfig:
    """A copy of ``cfg`` whose ``algo`` is rllab3's own keys, then the preset, then the user's
    values (``given``), whose ``env`` is its own values, then the preset's, then the user's; and
    whose ``hyperparams`` records the preset's source, what it set and what the user's replaced."""
    import copy

    from omegaconf import open_dict

    own = {k: v for k, v in _plain(cfg.algo).items() if k in RLLAB3_KEYS}
    sections = {"algo": own, "env": _plain(cfg.env)}
    user_keys = {_dotted(s, p) for s in sections for p in given[s]}
    applied: dict[str, Any] = {}
    overridden: list[str] = []
    for name, base in sections.items():
        values = _leaves(preset.values.get(name, {}))
        overridden += [_dotted(name, p) for p in values if _covered(_dotted(name, p), user_keys)]
        kept = {p: v for p, v in values.items() if not _covered(_dotted(name, p), user_keys)}
        if kept:
            applied[name] = unflatten(kept)
        sections[name] = merged(merged(base, unflatten(values)), unflatten(given[name]))
    out = copy.deepcopy(cfg)
    with open_dict(out):
        out.algo, out.env = sections["algo"], sections["env"]
        record = {"source": preset.source, "applied": applied, "overridden": sorted(overridden)}
        out[KEY] = {**_plain(cfg[KEY]), **record}
    return out


def _plain(node: Any) -> dict[str, Any]:
    return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]


def _dotted(section: str, path: Path_) -> str:
    return ".".join((section, *path))


def _covered(key: str, user_keys: set[str]) -> bool:
    """``key`` (a preset's leaf) is set by one of the user's keys (the same, or above/below)."""
    return any(key == u or key.startswith(f"{u}.") or u.startswith(f"{key}.") for u in user_keys)


def _hydra_info(cfg: DictConfig, hydra: Any) -> tuple[list[str], dict[str, Any]]:
    """The job's override lines and group choices (none known: the sections' own names)."""
    if hydra is None and "hydra" in cfg:
        hydra = cfg.hydra
    if hydra is None:
        from hydra.core.hydra_config import HydraConfig

        hydra = HydraConfig.get() if HydraConfig.initialized() else None
    if hydra is None:
        return [], {}
    choices = OmegaConf.to_container(hydra.runtime.choices) if "runtime" in hydra else {}
    return [str(o) for o in hydra.overrides.task], dict(choices or {})


def _is_atari(env_id: str) -> bool:
    """An ALE env (rl-zoo's ``atari`` entry): its registered entry point is ale_py's."""
    from rllab3.envs import find_spec

    try:
        return "AtariEnv" in str(find_spec(env_id).entry_point)
    except Exception:  # not registered, or its module does not import: validation says so
        return False


def check_supported(preset: Preset, algo: str) -> None:
    """Every key the preset sets exists here: ``env.*`` in the env schema, ``algo.*`` among
    the algorithm's arguments (its schema); else one line naming the key and the entry."""
    entry = ALGORITHMS.get(algo)
    schemas = {"env": EnvConfig, "algo": entry.schema if entry else None}
    for section, schema in schemas.items():
        known = {f.name for f in dataclasses.fields(schema)} if schema else None
        for key in preset.values.get(section, {}):
            if known is not None and key not in known:
                takes = (
                    "this rllab3 does not have yet"
                    if section == "env"
                    else f"algo={algo} does not take"
                )
                raise ConfigError(
                    KEY,
                    f"rl-zoo3's {preset.where} sets {section}.{key}, which {takes}; "
                    "drop hyperparams=zoo",
                )


# ----------------------------------------------------------------------------- the user's values
def user_values(
    cfg: DictConfig, overrides: list[str], choices: dict[str, Any], conf: Path
) -> dict[str, dict[Path_, Any]]:
    """Per section, the leaves (dotted paths, lists as leaves) the user set: those under a key
    the command line names, and those that differ from the option's own YAML."""
    named = [line.split("=", 1)[0].lstrip("+~") for line in overrides]
    out: dict[str, dict[Path_, Any]] = {}
    for section in SECTIONS:
        node = cfg.get(section)
        if not isinstance(node, DictConfig):
            out[section] = {}
            continue
        composed = _leaves(_plain(node))
        option = choices.get(section) or node.get("name")
        written = _leaves(_option_yaml(conf, section, str(option)))
        cli = [tuple(k.split(".")[1:]) for k in named if k.startswith(f"{section}.")]
        out[section] = {
            path: value
            for path, value in composed.items()
            if any(path[: len(c)] == c or c[: len(path)] == path for c in cli)
            or path not in written
            or written[path] != value
        }
    return out


def _option_yaml(conf: Path, group: str, option: str) -> dict[str, Any]:
    """``conf/<group>/<option>.yaml``'s own values (its defaults list aside); {} if none."""
    path = conf / group / f"{option}.yaml"
    if not path.is_file():
        return {}
    node = OmegaConf.load(path)
    plain = OmegaConf.to_container(node, resolve=False, throw_on_missing=False)
    return {k: v for k, v in (plain or {}).items() if k != "defaults"}


def _leaves(node: Any, prefix: Path_ = ()) -> dict[Path_, Any]:
    if isinstance(node, dict) and node:
        out: dict[Path_, Any] = {}
        for key, value in node.items():
            out.update(_leaves(value, (*prefix, str(key))))
        return out
    return {prefix: node} if prefix else {}


def unflatten(leaves: dict[Path_, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for path, value in leaves.items():
        node = out
        for part in path[:-1]:
            node = node.setdefault(part, {})
        node[path[-1]] = value
    return out


def merged(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``, mappings merged key by key, anything else replaced."""
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out


# ----------------------------------------------------------------------------- the lab's values
def lab_notices(cfg: DictConfig, run: Any, conf: Path) -> list[str]:
    """One line per lab-only value (:data:`rllab3.hyperparams.LAB_VALUES`) a run on another env
    than the lab's CartPole keeps, unless the user set it: what it is and SB3's default."""
    from rllab3.envs import is_lab_cartpole

    wanted, hint = LAB_VALUES.get(run.algo.name, ({}, ""))
    if not wanted or is_lab_cartpole(run.env) or run.hyperparams.name != PresetChoice.none:
        return []
    overrides, choices = _hydra_info(cfg, None)
    given = user_values(cfg, overrides, choices, conf)
    kept = []
    for key, what in wanted.items():
        section, _, name = key.partition(".")
        if not hasattr(getattr(run, section), name) or (name,) in given[section]:
            continue
        value = getattr(getattr(run, section), name)
        default = _schema_default(run.algo, name) if section == "algo" else None
        sb3 = "" if default is None else f"; SB3's default: {shown(default)}"
        kept.append(f"{key}={shown(value)} ({what}{sb3})")
    if not kept:
        return []
    return [
        f"notice: {run.algo.name} on {run.env.id} runs with values the lab chose for its "
        f"CartPole: {', '.join(kept)}; {hint} (docs/guides/presets.md)"
    ]


def _schema_default(algo: Any, name: str) -> Any:
    for f in dataclasses.fields(algo):
        if f.name == name and f.default is not dataclasses.MISSING:
            return f.default
    return None
