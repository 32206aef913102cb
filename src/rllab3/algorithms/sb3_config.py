"""Config schemas of ``algo=ppo`` and ``algo=sac``: Stable-Baselines3's constructor, typed.

Every field that is not one of rllab3's own keys (:data:`RLLAB3_KEYS`) is an argument of the SB3
class's constructor with the same name, passed as is (``algo.gamma=0.95`` is
``PPO(..., gamma=0.95)``); ``conf/algo/{ppo,sac}.yaml`` write each one out with the value the
lab ran (the report's Tables 3 and 4, SB3's defaults for the rest). ``policy_kwargs`` goes to
the policy class (``MlpPolicy``), e.g. ``algo.policy_kwargs.net_arch=[128,128]``;
``activation_fn`` and ``optimizer_class`` are given by name (``ReLU``, ``AdamW``).

Validation, before any training (:func:`check_sb3`, the registry's ``extra_check``):

1. OmegaConf checks types and refuses keys that are not fields (a misspelt SB3 argument);
2. each field's range check (``rllab3.config.check`` metadata);
3. the fields against the installed SB3's constructor signature, and ``policy_kwargs`` against
   the policy class's;
4. the model is built, as the trainer builds it, on a fresh env: whatever SB3 itself refuses
   (an assertion, a shape it cannot build) becomes the same one-line error.

Arguments that hold Python objects (``action_noise``, ``*_buffer_class``) or that rllab3 sets
itself (``env``, ``seed``, ``device``, ``verbose``, ``tensorboard_log``) are not fields.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from dataclasses import dataclass, field
from typing import Any

from rllab3.config import ConfigError, check, in_unit_interval, non_negative, positive

# Keys of the algo section that are rllab3's, not SB3 constructor arguments.
RLLAB3_KEYS = ("name", "total_timesteps", "eval_freq", "eval_episodes", "log_interval", "policy")
# Constructor arguments rllab3 sets itself or that cannot come from a YAML value.
NOT_FROM_CONFIG = {
    "self",
    "policy",
    "env",
    "seed",
    "device",
    "verbose",
    "tensorboard_log",
    "_init_setup_model",
    "action_noise",
    "rollout_buffer_class",
    "rollout_buffer_kwargs",
    "replay_buffer_class",
}
POLICY_NOT_FROM_CONFIG = {
    "self",
    "observation_space",
    "action_space",
    "lr_schedule",
    "features_extractor_class",
}
CLASS_BY_NAME_KWARGS = {"activation_fn": "torch.nn", "optimizer_class": "torch.optim"}


def _optional_positive() -> dict[str, Any]:
    return check(lambda v: v > 0, "a positive number (or null)")


def _minus_one_or_positive() -> dict[str, Any]:
    return check(lambda v: v == -1 or v > 0, "-1 or a positive integer")


# ----------------------------------------------------------------------------- schemas
@dataclass
class PPOConfig:
    """``algo=ppo``: SB3's PPO as the lab ran it (Table 3; every other argument SB3's default)."""

    name: str = "ppo"
    total_timesteps: int = field(default=100_000, metadata=positive("integer"))
    eval_freq: int = field(default=10_000, metadata=positive("integer"))
    eval_episodes: int = field(default=5, metadata=positive("integer"))
    log_interval: int = field(default=1, metadata=positive("integer"))
    policy: str = "MlpPolicy"
    learning_rate: float = field(default=3e-4, metadata=positive())
    n_steps: int = field(default=2048, metadata=check(lambda v: v > 1, "an integer > 1"))
    batch_size: int = field(default=64, metadata=check(lambda v: v > 1, "an integer > 1"))
    n_epochs: int = field(default=10, metadata=positive("integer"))
    gamma: float = field(default=0.99, metadata=in_unit_interval())
    gae_lambda: float = field(default=0.95, metadata=in_unit_interval())
    clip_range: float = field(default=0.2, metadata=positive())
    clip_range_vf: float | None = field(default=None, metadata=_optional_positive())
    normalize_advantage: bool = True
    ent_coef: float = field(default=0.0, metadata=non_negative("number"))
    vf_coef: float = field(default=0.5, metadata=non_negative("number"))
    max_grad_norm: float = field(default=0.5, metadata=positive())
    use_sde: bool = False
    sde_sample_freq: int = field(default=-1, metadata=_minus_one_or_positive())
    target_kl: float | None = field(default=None, metadata=_optional_positive())
    stats_window_size: int = field(default=100, metadata=positive("integer"))
    policy_kwargs: dict[str, Any] = field(default_factory=dict)


def _is_auto_or_non_negative(v: Any) -> bool:
    if isinstance(v, str):
        return re.fullmatch(r"auto(_\d+(\.\d*)?([eE][-+]?\d+)?)?", v) is not None
    return isinstance(v, int | float) and not isinstance(v, bool) and v >= 0


def _is_auto_or_number(v: Any) -> bool:
    return v == "auto" or (isinstance(v, int | float) and not isinstance(v, bool))


def _is_train_freq(v: Any) -> bool:
    if isinstance(v, int) and not isinstance(v, bool):
        return v > 0
    return (
        isinstance(v, list | tuple)
        and len(v) == 2
        and isinstance(v[0], int)
        and not isinstance(v[0], bool)
        and v[0] > 0
        and v[1] in ("step", "episode")
    )


@dataclass
class SACConfig:
    """``algo=sac``: SB3's SAC as the lab ran it (Table 4; every other argument SB3's default)."""

    name: str = "sac"
    total_timesteps: int = field(default=100_000, metadata=positive("integer"))
    eval_freq: int = field(default=10_000, metadata=positive("integer"))
    eval_episodes: int = field(default=5, metadata=positive("integer"))
    log_interval: int = field(default=4, metadata=positive("integer"))
    policy: str = "MlpPolicy"
    learning_rate: float = field(default=3e-4, metadata=positive())
    buffer_size: int = field(default=1_000_000, metadata=positive("integer"))
    learning_starts: int = field(default=100, metadata=non_negative())
    batch_size: int = field(default=64, metadata=positive("integer"))
    tau: float = field(default=0.005, metadata=check(lambda v: 0 < v <= 1, "a number in (0, 1]"))
    gamma: float = field(default=0.99, metadata=in_unit_interval())
    train_freq: Any = field(
        default=1,
        metadata=check(_is_train_freq, "a positive integer or [n, step|episode]"),
    )
    gradient_steps: int = field(
        default=-1,
        metadata=check(
            lambda v: v >= -1, "-1 (one per env step of the rollout) or an integer >= 0"
        ),
    )
    optimize_memory_usage: bool = False
    n_steps: int = field(default=1, metadata=positive("integer"))
    ent_coef: Any = field(
        default="auto",
        metadata=check(_is_auto_or_non_negative, "auto, auto_<initial value> or a number >= 0"),
    )
    target_update_interval: int = field(default=1, metadata=positive("integer"))
    target_entropy: Any = field(
        default="auto", metadata=check(_is_auto_or_number, "auto or a number")
    )
    use_sde: bool = False
    sde_sample_freq: int = field(default=-1, metadata=_minus_one_or_positive())
    use_sde_at_warmup: bool = False
    stats_window_size: int = field(default=100, metadata=positive("integer"))
    replay_buffer_kwargs: dict[str, Any] = field(default_factory=dict)
    policy_kwargs: dict[str, Any] = field(default_factory=dict)


# ----------------------------------------------------------------------------- SB3 arguments
def sb3_class(name: str) -> type:
    import stable_baselines3

    return {"ppo": stable_baselines3.PPO, "sac": stable_baselines3.SAC}[name]


def _constructor_params(cls: type) -> dict[str, inspect.Parameter]:
    return dict(inspect.signature(cls.__init__).parameters)


def _class_by_name(kwarg: str, value: Any) -> type:
    """``"ReLU"`` -> ``torch.nn.ReLU`` (case-insensitive) for the class-valued policy kwargs."""
    import importlib

    module = importlib.import_module(CLASS_BY_NAME_KWARGS[kwarg])
    base = module.Module if kwarg == "activation_fn" else module.Optimizer
    classes = {
        n.lower(): c
        for n, c in vars(module).items()
        if isinstance(c, type) and issubclass(c, base) and c is not base
    }
    if not isinstance(value, str) or value.lower() not in classes:
        examples = "ReLU, Tanh, ELU, LeakyReLU" if kwarg == "activation_fn" else "Adam, AdamW"
        raise ConfigError(
            f"algo.policy_kwargs.{kwarg}",
            f"got {value!r}, expected the name of a {CLASS_BY_NAME_KWARGS[kwarg]} class "
            f"(e.g. {examples})",
        )
    return classes[value.lower()]


def _check_net_arch(value: Any, algo: str) -> None:
    keys = {"ppo": ("pi", "vf"), "sac": ("pi", "qf")}[algo]

    def layers(v: Any) -> bool:
        return isinstance(v, list) and all(
            isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in v
        )

    ok = value is None or layers(value)
    if isinstance(value, dict):
        ok = set(value) <= set(keys) and all(layers(v) for v in value.values())
    if not ok:
        raise ConfigError(
            "algo.policy_kwargs.net_arch",
            f"got {value!r}, expected a list of layer sizes like [64, 64] or a mapping "
            f"{{{keys[0]}: [64, 64], {keys[1]}: [64, 64]}}",
        )


def _check_scalar_type(key: str, value: Any, annotation: Any) -> None:
    """Booleans, integers, numbers and strings of a signature; other annotations pass."""
    if annotation not in (bool, int, float, str):
        return
    ok = isinstance(value, annotation) and not (annotation is int and isinstance(value, bool))
    if annotation is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok:
        kind = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
        raise ConfigError(key, f"got {value!r}, expected {kind[annotation]}")


def policy_kwargs(algo: Any) -> dict[str, Any]:
    """``algo.policy_kwargs`` for SB3: names checked, class names resolved to classes."""
    cls = sb3_class(algo.name)
    if algo.policy not in cls.policy_aliases:
        raise ConfigError(
            "algo.policy",
            f"got {algo.policy!r}, expected one of {', '.join(cls.policy_aliases)}",
        )
    policy_cls = cls.policy_aliases[algo.policy]
    params = _constructor_params(policy_cls)
    allowed = [p for p in params if p not in POLICY_NOT_FROM_CONFIG]
    out: dict[str, Any] = {}
    for key, value in algo.policy_kwargs.items():
        if key in params and key not in allowed:
            raise ConfigError(
                f"algo.policy_kwargs.{key}",
                f"{policy_cls.__name__}'s {key} takes a Python object; it cannot be set from "
                "a config",
            )
        if key not in allowed:
            raise ConfigError(
                f"algo.policy_kwargs.{key}",
                f"not an argument of {policy_cls.__name__} ({algo.policy}); it takes: "
                + ", ".join(allowed),
            )
        if key == "net_arch":
            _check_net_arch(value, algo.name)
        _check_scalar_type(f"algo.policy_kwargs.{key}", value, params[key].annotation)
        out[key] = _class_by_name(key, value) if key in CLASS_BY_NAME_KWARGS else value
    return out


def sb3_kwargs(algo: Any) -> dict[str, Any]:
    """The keyword arguments of ``PPO(...)`` / ``SAC(...)`` besides policy, env and seed."""
    params = _constructor_params(sb3_class(algo.name))
    out: dict[str, Any] = {}
    for f in dataclasses.fields(algo):
        name, value = f.name, getattr(algo, f.name)
        if name in RLLAB3_KEYS:
            continue
        if name not in params:
            # An older SB3 without this argument: fine while it keeps the schema's default.
            default = f.default_factory() if callable(f.default_factory) else f.default
            if value != default:
                raise ConfigError(
                    f"algo.{name}",
                    f"not an argument of the installed stable-baselines3's "
                    f"{algo.name.upper()}; upgrade stable-baselines3 to set it",
                )
            continue
        out[name] = value
    if isinstance(out.get("train_freq"), list):  # SB3 wants (n, "step"|"episode") as a tuple
        out["train_freq"] = tuple(out["train_freq"])
    if "replay_buffer_kwargs" in out:
        out["replay_buffer_kwargs"] = out["replay_buffer_kwargs"] or None
    out["policy_kwargs"] = policy_kwargs(algo) or None
    return out


def check_sb3(run: Any) -> None:
    """The registry's ``extra_check`` for PPO and SAC (see the module docstring)."""
    from rllab3.algorithms.sb3 import build_model, make_train_env

    sb3_kwargs(run.algo)  # names and class names, with the precise key in the message
    env = make_train_env(run.env)
    try:
        build_model(run, env, seed=None)
    except ConfigError:
        raise
    except (AssertionError, ValueError, TypeError, KeyError, RuntimeError) as err:
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise ConfigError(
            "algo",
            f"stable-baselines3 refused these {run.algo.name.upper()} arguments: {first}",
        ) from None
    finally:
        env.close()
