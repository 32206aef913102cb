"""``env.wrappers``: gymnasium wrappers named in a config, resolved from an allow-list only.

A config (a run directory's ``config.yaml`` included, which is untrusted input) names each
wrapper by its dotted class path; a name resolves only to a subclass of ``gymnasium.Wrapper``
defined in, or exported by, one of :data:`ALLOWED_MODULES` (installed packages, imported by
their fixed names: nothing a config says is ever imported as a module). A short name
(``TimeAwareObservation``) is looked up in ``gymnasium.wrappers``. Anything else is refused
with one line naming the key and what is allowed, and so are keyword arguments the wrapper's
constructor does not take. The wrappers are applied in order, around the env ``gymnasium.make``
and the time limit built (SB3's ``Monitor`` and the test's episode recorder sit beneath them:
training and test returns are the env's own rewards).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Sequence
from typing import Any

import gymnasium as gym

from rllab3.extras import needs_extra
from rllab3.fields import ConfigError
from rllab3.messages import first_line, shown

# Modules a wrapper may come from, and the extra that installs each one's package.
ALLOWED_MODULES = {
    "gymnasium.wrappers": None,
    "stable_baselines3.common.atari_wrappers": None,
    "sb3_contrib.common.wrappers": None,
    "rl_zoo3.wrappers": "zoo",
}
SHORT_NAMES_IN = "gymnasium.wrappers"
# Wrapper classes of those modules that a config cannot give what they need, or that act
# outside the env.
NEEDS_A_FUNCTION = "it takes a Python function, which a config cannot give"
REFUSED = {
    "RecordVideo": "it writes files where its kwargs say",
    "HumanRendering": "it opens a window",
    "TransformObservation": NEEDS_A_FUNCTION,
    "TransformReward": NEEDS_A_FUNCTION,
    "TransformAction": NEEDS_A_FUNCTION,
}
ALLOWED_WORDS = (
    f"a gymnasium.Wrapper class of {', '.join(ALLOWED_MODULES)} (a bare name: of {SHORT_NAMES_IN})"
)


class WrapperFailed(Exception):
    """Wrapper ``index``'s constructor raised ``error`` (:func:`apply_wrappers`)."""

    def __init__(self, index: int, error: Exception) -> None:
        super().__init__(f"env.wrappers[{index}]: {type(error).__name__}: {error}")
        self.index, self.error = index, error


def resolve(name: str, key: str = "env.wrappers[0].name") -> type[gym.Wrapper]:
    """The wrapper class ``name`` names (``ConfigError`` at ``key`` if it is not allowed)."""
    module_name, _, attr = str(name).rpartition(".")
    module_name = module_name or SHORT_NAMES_IN
    if module_name not in ALLOWED_MODULES:
        raise ConfigError(key, f"got {shown(name)}, expected {ALLOWED_WORDS}")
    extra = ALLOWED_MODULES[module_name]
    try:
        module = importlib.import_module(module_name)
        found = getattr(module, attr, None) if not attr.startswith("_") else None
    except ImportError:
        if extra is None:
            raise
        raise ConfigError(key, needs_extra(f"{shown(name)} ({module_name})", extra)) from None
    except Exception as err:  # a lazily loaded wrapper's missing dependency (jax, torch)
        raise ConfigError(key, f"got {shown(name)}, which cannot load: {first_line(err)}") from None
    if found is None:
        raise ConfigError(key, f"got {shown(name)}: {module_name} has no such class")
    if not (isinstance(found, type) and issubclass(found, gym.Wrapper)):
        kind = "a class" if isinstance(found, type) else f"a {type(found).__name__}"
        raise ConfigError(
            key,
            f"got {shown(name)}: {kind} of {module_name}, not a subclass of gymnasium.Wrapper; "
            f"expected {ALLOWED_WORDS}",
        )
    if attr in REFUSED:
        raise ConfigError(key, f"got {shown(name)}, which a config cannot name: {REFUSED[attr]}")
    return found


def check_kwargs(cls: type[gym.Wrapper], kwargs: dict[str, Any], key: str) -> None:
    """``cls(env, **kwargs)`` binds: no keyword it does not take, none it needs missing."""
    signature = inspect.signature(cls)
    try:
        signature.bind(None, **kwargs)
    except TypeError as err:
        takes = [p for p in list(signature.parameters)[1:] if p not in ("args", "kwargs")]
        raise ConfigError(
            key,
            f"{cls.__name__} refused {shown(dict(kwargs))} ({err}); it takes "
            + (", ".join(takes) if takes else "no arguments"),
        ) from None


def check_wrappers(wrappers: Sequence[Any]) -> list[type[gym.Wrapper]]:
    """Every ``env.wrappers`` entry resolved and its kwargs bound (``ConfigError`` naming the
    entry); the classes, in order."""
    classes = []
    for i, wrapper in enumerate(wrappers):
        cls = resolve(wrapper.name, f"env.wrappers[{i}].name")
        check_kwargs(cls, dict(wrapper.kwargs or {}), f"env.wrappers[{i}].kwargs")
        classes.append(cls)
    return classes


def apply_wrappers(env: gym.Env, wrappers: Sequence[Any]) -> gym.Env:
    """``env`` inside each of ``wrappers`` in order (raises :class:`WrapperFailed`; ``env`` is
    closed then)."""
    for i, (cls, wrapper) in enumerate(zip(check_wrappers(wrappers), wrappers, strict=True)):
        try:
            env = cls(env, **dict(wrapper.kwargs or {}))
        except Exception as err:  # whatever the wrapper refuses of this env or its kwargs
            env.close()
            raise WrapperFailed(i, err) from err
    return env
