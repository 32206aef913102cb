"""The sweeper's keys (``hydra.sweeper.*``), checked before anything starts: a bad value is one
line naming the key and what is allowed (pre-flight prints it and exits with status 2)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rllab3.config import ConfigError
from rllab3.tuning.study import OBJECTIVES, PRUNERS, SAMPLERS

DIRECTIONS = ("maximize", "minimize")
_ONE_OF = {
    "direction": DIRECTIONS,
    "sampler": SAMPLERS,
    "objective": OBJECTIVES,
    "pruner": PRUNERS,
}
_AT_LEAST = {"n_trials": 1, "report_every": 1, "n_startup_trials": 0, "n_warmup": 0}


def _key(name: str) -> str:
    return f"hydra.sweeper.{name}"


def check_settings(sweeper: Mapping[str, Any]) -> None:
    """Raise ConfigError for the first bad key of the sweeper's config node."""
    for name, allowed in _ONE_OF.items():
        value = sweeper.get(name)
        if value not in allowed:
            raise ConfigError(_key(name), f"got {value!r}; choose one of: {', '.join(allowed)}")
    for name, low in _AT_LEAST.items():
        value = sweeper.get(name)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise ConfigError(_key(name), f"got {value!r}; expected an integer >= {low}")
    seeds = list(sweeper.get("seeds") or [])
    if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
        raise ConfigError(
            _key("seeds"), f"got {seeds!r}; expected a non-empty list of integers, e.g. [0,1,2]"
        )
    if len(set(seeds)) < len(seeds):
        raise ConfigError(_key("seeds"), f"got {seeds!r}; every seed once")
    seed = sweeper.get("sampler_seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        raise ConfigError(_key("sampler_seed"), f"got {seed!r}; expected an integer or null")
    if not isinstance(sweeper.get("allow_space_change", False), bool):
        value = sweeper.get("allow_space_change")
        raise ConfigError(_key("allow_space_change"), f"got {value!r}; expected true or false")
    for name in ("storage", "study_name"):
        value = sweeper.get(name)
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise ConfigError(_key(name), f"got {value!r}; expected a non-empty string or null")


def check_space_keys(keys: list[str]) -> None:
    """``seed`` is the sweeper's own (``hydra.sweeper.seeds``), never a searched parameter."""
    if "seed" in keys:
        raise ConfigError(
            "seed",
            "a tuning sweep runs every trial with hydra.sweeper.seeds (default [0,1,2]); set "
            "hydra.sweeper.seeds=[...] instead of sweeping seed",
        )
