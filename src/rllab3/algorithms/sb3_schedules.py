"""Schedules in a config: ``lin_<x>`` (rl-zoo3's notation), linear from ``x`` when training
starts to 0 when it ends, as rl-zoo3 reads it. The config keeps the string (config.yaml shows
``learning_rate: lin_7.3e-4``); SB3 gets ``LinearSchedule(x, 0, 1)``: at progress remaining
``p`` (1 -> 0) its value is ``x + (1 - p) * (0 - x)``, rl-zoo3's ``p * x`` up to rounding.
An argument takes one where its SB3 signature takes a float or a callable (``learning_rate``,
PPO's ``clip_range``, ARS's ``delta_std``...)."""

from __future__ import annotations

import collections.abc
import inspect
import re
import types
import typing
from typing import Any

from rllab3.fields import ConfigError, check
from rllab3.messages import shown

SCHEDULE = "schedule"  # field metadata: the argument takes an SB3 schedule
_LINEAR = re.compile(r"lin_([-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?)")


def takes_schedule(param: inspect.Parameter) -> bool:
    """The argument's annotation is a union of a float and a callable (SB3's ``Schedule``)."""
    annotation = param.annotation
    if typing.get_origin(annotation) not in (typing.Union, types.UnionType):
        return False
    members = typing.get_args(annotation)
    callable_ = any((typing.get_origin(m) or m) is collections.abc.Callable for m in members)
    return float in members and callable_


def initial_value(value: Any) -> float | None:
    """``x`` of ``lin_<x>``; None for anything else."""
    match = _LINEAR.fullmatch(value) if isinstance(value, str) else None
    return float(match.group(1)) if match else None


def schedule_metadata(metadata: dict[str, Any]) -> dict[str, Any]:
    """A number field's check extended to ``lin_<x>`` with ``x`` passing it."""
    predicate, allowed = metadata.get("check", (lambda v: True, "a number"))

    def ok(v: Any) -> bool:
        if isinstance(v, str):
            x = initial_value(v)
            return x is not None and predicate(x)
        return isinstance(v, int | float) and not isinstance(v, bool) and predicate(v)

    words = f"{allowed}, or lin_<{allowed.removeprefix('a ').removeprefix('an ')}>"
    return {**check(ok, f"{words} (linear from it to 0)"), SCHEDULE: True}


def to_sb3(value: Any, key: str, sbx: bool) -> Any:
    """A config value of a schedule argument as SB3 takes it: ``lin_<x>`` -> a LinearSchedule,
    a number as a float."""
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    x = initial_value(value)
    if x is None:
        return value
    if sbx:  # sbx's SAC, TD3, DDPG read the learning rate once: a schedule would not run
        raise ConfigError(key, f"got {shown(value)}; schedules run with algo.backend=sb3 only")
    from stable_baselines3.common.utils import LinearSchedule

    return LinearSchedule(x, 0.0, 1.0)
