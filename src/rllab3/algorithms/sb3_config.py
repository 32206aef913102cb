"""Config schemas of the SB3 algorithms, typed from each class's constructor signature.

:func:`sb3_schema` builds one when the algorithm is chosen: rllab3's own keys
(:data:`RLLAB3_KEYS`), then every constructor argument under its SB3 name, typed from its
annotation and default and passed as is (``algo.gamma=0.95`` is ``PPO(..., gamma=0.95)``);
``policy_kwargs`` goes to the policy class, with ``activation_fn``/``optimizer_class`` by name.
Validation: OmegaConf's types and keys, each field's range check (:data:`CHECKS`, or the
registry line's), then the names against the installed class's signature (sbx's with
``algo.backend=sbx``). What SB3's constructor itself refuses is found where the model is built
(:func:`rllab3.algorithms.sb3.build_checked`). Nothing here imports SB3 before an SB3 algorithm
is chosen.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib.util
import inspect
import os
import types
import typing
from dataclasses import dataclass, field
from typing import Any

from rllab3.algorithms.sb3_schedules import SCHEDULE, schedule_metadata, takes_schedule, to_sb3
from rllab3.extras import needs_extra
from rllab3.fields import (
    ConfigError,
    check,
    episode_count,
    in_unit_interval,
    in_words,
    is_auto_or_non_negative,
    is_auto_or_number,
    is_train_freq,
    minus_one_or_positive,
    non_negative,
    optional_positive,
    positive,
)
from rllab3.messages import shown
from rllab3.threads import pin_jax_threads

# Keys of the algo section that are rllab3's, not SB3 constructor arguments.
RLLAB3_KEYS = (
    "name",
    "total_timesteps",
    "eval_freq",
    "eval_episodes",
    "log_interval",
    "policy",
    "backend",
    "n_envs",
)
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
# algo.backend=sbx: the same names resolve to flax.linen / optax functions (ReLU -> nn.relu).
SBX_FUNCTION_BY_NAME_KWARGS = {"activation_fn": "flax.linen", "optimizer_class": "optax"}
SBX_MISSING = needs_extra("algo.backend=sbx", "jax")


class Backend(enum.StrEnum):
    """Which library trains the algorithm: Stable-Baselines3 (torch) or sbx (its JAX port)."""

    sb3 = "sb3"
    sbx = "sbx"


# Range checks of the SB3 arguments that several algorithms share, by argument name; a
# registry line can replace one for its algorithm (PPO's batch_size > 1).
CHECKS: dict[str, dict[str, Any]] = {
    "learning_rate": positive(),
    "gamma": in_unit_interval(),
    "gae_lambda": in_unit_interval(),
    "batch_size": positive("integer"),
    "buffer_size": positive("integer"),
    "learning_starts": non_negative(),
    "tau": check(lambda v: 0 < v <= 1, "a number in (0, 1]"),
    "n_steps": positive("integer"),
    "n_epochs": positive("integer"),
    "clip_range": positive(),
    "clip_range_vf": optional_positive(),
    "ent_coef": non_negative("number"),
    "vf_coef": non_negative("number"),
    # inf is torch's way to turn gradient clipping off (clip_grad_norm_ then scales by 1).
    "max_grad_norm": check(lambda v: v > 0, "a positive number or inf", finite=False),
    "sde_sample_freq": minus_one_or_positive(),
    "target_kl": optional_positive(),
    "stats_window_size": positive("integer"),
    "train_freq": check(is_train_freq, "a positive integer or [n, step|episode]"),
    "gradient_steps": check(
        lambda v: v >= -1, "-1 (one per env step of the rollout) or an integer >= 0"
    ),
    "target_update_interval": positive("integer"),
    "target_entropy": check(is_auto_or_number, "auto or a number"),
    "policy_delay": positive("integer"),
    "target_policy_noise": non_negative("number"),
    "target_noise_clip": non_negative("number"),
    "exploration_fraction": in_unit_interval(),
    "exploration_initial_eps": in_unit_interval(),
    "exploration_final_eps": in_unit_interval(),
    "rms_prop_eps": positive(),
}
# Where the argument is not a plain number (SAC's "auto" temperature), its own check.
CHECKS_OF_ANY = {
    "ent_coef": check(is_auto_or_non_negative, "auto, auto_<initial value> or a number >= 0"),
}


# ----------------------------------------------------------------------------- action noise
class NoiseKind(enum.StrEnum):
    normal = "normal"
    ornstein_uhlenbeck = "ornstein_uhlenbeck"


@dataclass
class ActionNoiseConfig:
    """``algo.action_noise``: SB3's NormalActionNoise / OrnsteinUhlenbeckActionNoise, the same
    ``mean`` and ``sigma`` in every action dimension (``theta``, ``dt``: Ornstein-Uhlenbeck's)."""

    kind: NoiseKind = NoiseKind.normal
    sigma: float = field(default=0.1, metadata=non_negative("number"))
    mean: float = 0.0
    theta: float = field(default=0.15, metadata=positive())
    dt: float = field(default=1e-2, metadata=positive())


def make_action_noise(noise: ActionNoiseConfig | None, action_space: Any) -> Any:
    """The SB3 noise object of ``algo.action_noise`` for ``action_space`` (None: no noise)."""
    if noise is None:
        return None
    import numpy as np
    from stable_baselines3.common import noise as sb3_noise

    dim = int(np.prod(action_space.shape))
    mean, sigma = np.full(dim, noise.mean), np.full(dim, noise.sigma)
    if noise.kind is NoiseKind.normal:
        return sb3_noise.NormalActionNoise(mean=mean, sigma=sigma)
    return sb3_noise.OrnsteinUhlenbeckActionNoise(
        mean=mean, sigma=sigma, theta=noise.theta, dt=noise.dt
    )


# ----------------------------------------------------------------------------- schemas
@dataclass(frozen=True)
class SB3Spec:
    """An SB3 algorithm as its registry line names it (see ``rllab3.algorithms``).

    ``sb3`` / ``sbx``: the classes by dotted name (``hydra.utils.get_class``); ``checks``:
    range checks replacing :data:`CHECKS`' for this algorithm; ``sbx_fixed``: the value
    ``algo.backend=sbx`` runs of an SB3 argument sbx has not (or does not implement), when it is
    not SB3's default.
    """

    name: str
    sb3: str
    sbx: str | None = None
    checks: tuple[tuple[str, Any], ...] = ()
    sbx_fixed: tuple[tuple[str, Any], ...] = ()


_SCHEMAS: dict[tuple[str, str], type] = {}


def sb3_schema(spec: SB3Spec) -> type:
    """The config dataclass of ``algo=<spec.name>``: rllab3's keys, then one field per argument
    of the SB3 class's constructor (type and default from its signature). Built once; imports
    SB3, so only an SB3 run asks for it."""
    if (spec.name, spec.sb3) in _SCHEMAS:
        return _SCHEMAS[spec.name, spec.sb3]
    from hydra.utils import get_class

    cls = get_class(spec.sb3)
    params = _constructor_params(cls)
    learn_log_interval = inspect.signature(cls.learn).parameters["log_interval"].default
    fields: list[tuple[str, Any, Any]] = [
        ("name", str, field(default=spec.name)),
        ("total_timesteps", int, field(default=100_000, metadata=positive("integer"))),
        ("eval_freq", int, field(default=10_000, metadata=positive("integer"))),
        ("eval_episodes", int, field(default=5, metadata=episode_count())),
        ("log_interval", int, field(default=learn_log_interval, metadata=positive("integer"))),
        ("policy", str, field(default="MlpPolicy")),
        ("backend", Backend, field(default=Backend.sb3)),
        ("n_envs", int, field(default=1, metadata=positive("integer"))),
    ]
    checks = {**CHECKS, **dict(spec.checks)}
    for name, param in params.items():
        if name in NOT_FROM_CONFIG:
            continue
        if name == "action_noise":
            fields.append((name, typing.Optional[ActionNoiseConfig], field(default=None)))  # noqa: UP045
            continue
        tp = _config_type(param)
        if tp is None:
            continue  # a Python object (a class, a callable): not from a YAML value
        metadata = (CHECKS_OF_ANY.get(name) if tp is Any else None) or checks.get(name, {})
        if typing.get_origin(tp) is dict:
            fields.append((name, tp, field(default_factory=dict, metadata=metadata)))
            continue
        default = param.default
        if _scalar(tp) is float and isinstance(default, int) and not isinstance(default, bool):
            default = float(default)
        if takes_schedule(param):  # a number or lin_<number> (sb3_schedules)
            tp, metadata = Any, schedule_metadata(metadata)
        fields.append((name, tp, field(default=default, metadata=metadata)))
    schema = dataclasses.make_dataclass(
        f"{cls.__name__}Config",
        fields,
        namespace={"spec": spec, "__doc__": f"``algo={spec.name}``: {spec.sb3}'s arguments."},
    )
    schema.__module__ = __name__  # picklable by name, as a class written here
    globals()[schema.__name__] = schema
    _SCHEMAS[spec.name, spec.sb3] = schema
    return schema


SCALARS = (bool, int, float, str)


def _scalar(tp: Any) -> Any:
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    return args[0] if typing.get_origin(tp) in (typing.Union, types.UnionType) else tp


def _config_type(param: inspect.Parameter) -> Any:
    """The YAML type of a constructor argument: its annotation without the members a YAML value
    cannot be (callables, classes); ``Any`` for a union of several (checked by name); None when
    nothing is left."""
    annotation = param.annotation
    if annotation is inspect.Parameter.empty or isinstance(annotation, str):
        default = param.default
        return type(default) if isinstance(default, SCALARS) else Any
    union = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    members = typing.get_args(annotation) if union else (annotation,)
    optional = type(None) in members
    kept = []
    for member in members:
        origin = typing.get_origin(member) or member
        if member in SCALARS or origin in (dict, tuple, list):
            kept.append(origin if origin in (dict, tuple, list) else member)
    if not kept:
        return None
    if dict in kept:
        return dict[str, Any]
    if len(kept) > 1 or kept[0] in (tuple, list):
        return Any
    return typing.Optional[kept[0]] if optional else kept[0]  # noqa: UP045


# ----------------------------------------------------------------------------- SB3 arguments
def backend_of(algo: Any) -> Backend:
    """``algo.backend`` (PPO has none: SB3); also takes a config mapping (``config.yaml``)."""
    value = algo.get("backend") if isinstance(algo, dict) else getattr(algo, "backend", None)
    return Backend(value or Backend.sb3)


def sbx_available() -> bool:
    return importlib.util.find_spec("sbx") is not None


def spec_of(algo: Any) -> SB3Spec:
    """The registry's :class:`SB3Spec` of a validated ``algo`` section (its schema carries it)."""
    return type(algo).spec


def algo_class(algo: Any, threads: int | None = None) -> type:
    """The class that trains this ``algo`` section: its SB3 class, or sbx's for ``backend=sbx``."""
    from hydra.utils import get_class

    spec = spec_of(algo)
    if backend_of(algo) is Backend.sbx:
        if spec.sbx is None:
            cls_name = spec.sb3.rsplit(".", 1)[-1]  # sb3-contrib's: sb3 only in rllab3
            why = "" if spec.sb3.startswith("sb3_contrib.") else f"sbx has no {cls_name}; "
            raise ConfigError("algo.backend", f"got 'sbx', but {why}algo={spec.name} runs only sb3")
        if not sbx_available():
            raise ConfigError("algo.backend", SBX_MISSING)
        pin_jax_threads(threads or int(os.environ.get("OMP_NUM_THREADS", "1")))
        try:
            import sbx  # noqa: F401
        except ImportError as err:  # installed but broken (e.g. a jaxlib that does not load)
            raise ConfigError("algo.backend", f"{SBX_MISSING} ({err})") from None
        return get_class(spec.sbx)
    return get_class(spec.sb3)


def sb3_base_class(algo: Any) -> type:
    """The SB3 class of ``algo`` whatever its backend (what its schema was derived from)."""
    from hydra.utils import get_class

    return get_class(spec_of(algo).sb3)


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
            f"got {shown(value)}, expected the name of a {CLASS_BY_NAME_KWARGS[kwarg]} class "
            f"(e.g. {examples})",
        )
    return classes[value.lower()]


def _sbx_function_by_name(kwarg: str, value: Any) -> Any:
    """``"ReLU"`` -> ``flax.linen.relu``, ``"AdamW"`` -> ``optax.adamw`` (case-insensitive;
    SB3's torch class names read the same, ``LeakyReLU`` -> ``leaky_relu``)."""
    import importlib

    module = importlib.import_module(SBX_FUNCTION_BY_NAME_KWARGS[kwarg])
    functions = {
        n.lower().replace("_", ""): f
        for n, f in vars(module).items()
        if callable(f) and not isinstance(f, type) and not n.startswith("_")
    }
    key = value.lower().replace("_", "") if isinstance(value, str) else None
    if key not in functions:
        examples = "ReLU, Tanh, ELU, LeakyReLU" if kwarg == "activation_fn" else "Adam, AdamW"
        raise ConfigError(
            f"algo.policy_kwargs.{kwarg}",
            f"got {shown(value)}, expected the name of a {SBX_FUNCTION_BY_NAME_KWARGS[kwarg]} "
            f"function with algo.backend=sbx (e.g. {examples})",
        )
    return functions[key]


def _net_arch_keys(algo: Any) -> tuple[str, str]:
    """SB3's split net_arch: actor-critic policies ``pi``/``vf``, off-policy ones ``pi``/``qf``."""
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    return ("pi", "vf") if issubclass(sb3_base_class(algo), OnPolicyAlgorithm) else ("pi", "qf")


def _check_net_arch(value: Any, keys: tuple[str, str]) -> None:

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
            f"got {shown(value)}, expected a list of layer sizes like [64, 64] or a mapping "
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
        raise ConfigError(key, f"got {shown(value)}, expected {in_words(annotation)}")


def policy_kwargs(algo: Any) -> dict[str, Any]:
    """``algo.policy_kwargs`` for SB3: names checked, class names resolved to classes."""
    cls = algo_class(algo)
    sbx = backend_of(algo) is Backend.sbx
    if algo.policy not in cls.policy_aliases:
        raise ConfigError(
            "algo.policy",
            f"got {shown(algo.policy)}, expected one of {', '.join(cls.policy_aliases)}",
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
            _check_net_arch(value, _net_arch_keys(algo))
        _check_scalar_type(f"algo.policy_kwargs.{key}", value, params[key].annotation)
        if key in CLASS_BY_NAME_KWARGS:
            value = _sbx_function_by_name(key, value) if sbx else _class_by_name(key, value)
        out[key] = value
    return out


# What ``algo.backend=sbx`` cannot run, in the words of its one-line error.
SBX_LACKS = {"use_sde": "gSDE exploration"}


def sb3_kwargs(algo: Any) -> dict[str, Any]:
    """The keyword arguments of the SB3 class besides policy, env, seed and ``action_noise``
    (an object of the env's action space: :func:`make_action_noise`).

    With ``algo.backend=sbx``, the sbx class's: an SB3 argument sbx does not have is dropped
    while it keeps the value sbx has built in (SB3's default, or the registry line's
    ``sbx_fixed``: SAC's ``target_update_interval: 1``, DQN's ``max_grad_norm: inf``) and
    refused otherwise; so is an argument sbx has but does not implement (``use_sde``).
    """
    sbx = backend_of(algo) is Backend.sbx
    cls = algo_class(algo)
    params = _constructor_params(cls)
    fixed = dict(spec_of(algo).sbx_fixed) if sbx else {}
    what = f"sbx's {cls.__name__}"
    out: dict[str, Any] = {}
    for f in dataclasses.fields(algo):
        name, value = f.name, getattr(algo, f.name)
        if name in RLLAB3_KEYS or name == "action_noise":
            continue
        default = f.default_factory() if callable(f.default_factory) else f.default
        runs = fixed.get(name, default)
        if name not in params:
            # sbx, or an older SB3 without this argument: fine while it keeps that value.
            if value != runs and sbx:
                raise ConfigError(
                    f"algo.{name}",
                    f"got {shown(value)}, but {what} has no {name}: algo.backend=sbx runs only "
                    f"{runs!r} (use algo.backend=sb3 to set it)",
                )
            if value != runs:
                raise ConfigError(
                    f"algo.{name}",
                    f"not an argument of the installed stable-baselines3's "
                    f"{cls.__name__}; upgrade stable-baselines3 to set it",
                )
            continue
        if f.metadata.get(SCHEDULE):
            value = to_sb3(value, f"algo.{name}", sbx)
        if name in fixed and value != fixed[name]:
            raise ConfigError(
                f"algo.{name}",
                f"got {shown(value)}, but {what} has no {SBX_LACKS.get(name, name)}: "
                f"algo.backend=sbx runs only {fixed[name]!r} (use algo.backend=sb3 to set it)",
            )
        out[name] = value
    if sbx and isinstance(out.get("ent_coef"), int | float):  # sbx asserts a float
        out["ent_coef"] = float(out["ent_coef"])
    if isinstance(out.get("train_freq"), list):  # SB3 wants (n, "step"|"episode") as a tuple
        out["train_freq"] = tuple(out["train_freq"])
    if "replay_buffer_kwargs" in out:
        out["replay_buffer_kwargs"] = out["replay_buffer_kwargs"] or None
    out["policy_kwargs"] = policy_kwargs(algo) or None
    return out
