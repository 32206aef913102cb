"""Config schemas of ``algo=ppo`` and ``algo=sac``: Stable-Baselines3's constructor, typed.

Every field that is not one of rllab3's own keys (:data:`RLLAB3_KEYS`) is an argument of the SB3
class's constructor with the same name, passed as is (``algo.gamma=0.95`` is
``PPO(..., gamma=0.95)``); ``conf/algo/{ppo,sac}.yaml`` write each one out with the value the
lab ran (the report's Tables 3 and 4, SB3's defaults for the rest). ``policy_kwargs`` goes to
the policy class (``MlpPolicy``), e.g. ``algo.policy_kwargs.net_arch=[128,128]``;
``activation_fn`` and ``optimizer_class`` are given by name (``ReLU``, ``AdamW``).

Validation, before any training (the registry's check, :func:`rllab3.algorithms.sb3.check_config`):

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

import contextlib
import dataclasses
import enum
import importlib.util
import inspect
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rllab3.config import (
    ConfigError,
    check,
    episode_count,
    in_unit_interval,
    non_negative,
    positive,
)

# Keys of the algo section that are rllab3's, not SB3 constructor arguments.
RLLAB3_KEYS = (
    "name",
    "total_timesteps",
    "eval_freq",
    "eval_episodes",
    "log_interval",
    "policy",
    "backend",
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
# algo.backend=sbx: the same names resolve to flax.linen / optax functions (ReLU -> nn.relu).
SBX_FUNCTION_BY_NAME_KWARGS = {"activation_fn": "flax.linen", "optimizer_class": "optax"}
SBX_MISSING = "algo.backend=sbx needs the optional jax extra: pip install -e '.[jax]'"


class Backend(enum.StrEnum):
    """Which library trains ``algo=sac``: Stable-Baselines3 (torch) or sbx (its JAX port)."""

    sb3 = "sb3"
    sbx = "sbx"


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
    eval_episodes: int = field(default=5, metadata=episode_count())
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
    # inf is torch's way to turn gradient clipping off (clip_grad_norm_ then scales by 1).
    max_grad_norm: float = field(
        default=0.5, metadata=check(lambda v: v > 0, "a positive number or inf", finite=False)
    )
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
    backend: Backend = Backend.sb3
    total_timesteps: int = field(default=100_000, metadata=positive("integer"))
    eval_freq: int = field(default=10_000, metadata=positive("integer"))
    eval_episodes: int = field(default=5, metadata=episode_count())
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
def backend_of(algo: Any) -> Backend:
    """``algo.backend`` (PPO has none: SB3); also takes a config mapping (``config.yaml``)."""
    value = algo.get("backend") if isinstance(algo, dict) else getattr(algo, "backend", None)
    return Backend(value or Backend.sb3)


def pin_jax_threads(threads: int) -> None:
    """JAX on the CPU with ``threads`` threads: the environment jax reads at its first import.

    ``JAX_PLATFORMS=cpu`` and ``XLA_FLAGS`` (multi-threaded Eigen off for one thread; values
    already in the environment win). These alone do not hold XLA to one core: it sizes its
    intra-op pool by the CPUs the process may run on; the trainer confines the job with
    :func:`confine_to_cpus`.
    """
    if "jax" in sys.modules:
        return  # too late to change anything; the first caller's setting holds
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    os.environ.setdefault(
        "XLA_FLAGS",
        f"--xla_cpu_multi_thread_eigen={str(threads > 1).lower()}"
        f" intra_op_parallelism_threads={threads}",
    )


def confine_to_cpus(threads: int) -> list[int] | None:
    """Run this process (all its threads, XLA's pool included) on ``threads`` of its CPUs.

    Called by the job itself (never by a sweep's launcher, whose workers would inherit it).
    Each CPU is claimed with a lock file that concurrent rllab3 jobs on the machine skip,
    released when the process ends; with all claimed, jobs share, spread by process id.
    Nothing happens when the process may use no more than ``threads`` CPUs already (e.g. under
    ``taskset`` or a scheduler's binding) or with ``RLLAB3_JAX_AFFINITY=0``. Returns the CPUs.
    """
    if os.environ.get("RLLAB3_JAX_AFFINITY", "1") == "0" or not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    if threads >= len(allowed):
        return None
    cpus = _claim_cpus(allowed, threads)
    for task in Path("/proc/self/task").iterdir():  # sched_setaffinity(0) is one thread's
        with contextlib.suppress(OSError, ValueError):
            os.sched_setaffinity(int(task.name), cpus)
    os.sched_setaffinity(0, cpus)
    return cpus


_CPU_LOCKS: list[Any] = []  # held open for the life of the process


def _claim_cpus(allowed: list[int], n: int) -> list[int]:
    """``n`` of ``allowed``: those no other rllab3 process has claimed first (by lock file)."""
    import fcntl
    import tempfile

    claimed: list[int] = []
    for cpu in allowed:
        if len(claimed) == n:
            break
        try:
            fh = open(Path(tempfile.gettempdir()) / f"rllab3-cpu{cpu}.lock", "a")  # noqa: SIM115
        except OSError:
            continue
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _CPU_LOCKS.append(fh)
        claimed.append(cpu)
    rest = [c for c in allowed if c not in claimed]  # all taken: share, spread by process id
    start = os.getpid() % len(rest) if rest else 0
    claimed += (rest[start:] + rest[:start])[: n - len(claimed)]
    return claimed


def sbx_available() -> bool:
    return importlib.util.find_spec("sbx") is not None


def sb3_class(name: str, backend: Backend | str = Backend.sb3, threads: int | None = None) -> type:
    """``stable_baselines3.PPO`` / ``.SAC``, or ``sbx.SAC`` for ``backend=sbx``."""
    if Backend(backend) is Backend.sbx:
        if not sbx_available():
            raise ConfigError("algo.backend", SBX_MISSING)
        pin_jax_threads(threads or int(os.environ.get("OMP_NUM_THREADS", "1")))
        try:
            import sbx
        except ImportError as err:  # installed but broken (e.g. a jaxlib that does not load)
            raise ConfigError("algo.backend", f"{SBX_MISSING} ({err})") from None

        return {"sac": sbx.SAC}[name]
    import stable_baselines3

    return {"ppo": stable_baselines3.PPO, "sac": stable_baselines3.SAC}[name]


def algo_class(algo: Any, threads: int | None = None) -> type:
    """The class that trains this ``algo`` section (by name and backend)."""
    return sb3_class(algo.name, backend_of(algo), threads)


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
            f"got {value!r}, expected the name of a {SBX_FUNCTION_BY_NAME_KWARGS[kwarg]} "
            f"function with algo.backend=sbx (e.g. {examples})",
        )
    return functions[key]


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
    cls = algo_class(algo)
    sbx = backend_of(algo) is Backend.sbx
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
        if key in CLASS_BY_NAME_KWARGS:
            value = _sbx_function_by_name(key, value) if sbx else _class_by_name(key, value)
        out[key] = value
    return out


def sb3_kwargs(algo: Any) -> dict[str, Any]:
    """The keyword arguments of ``PPO(...)`` / ``SAC(...)`` besides policy, env and seed.

    With ``algo.backend=sbx``, ``sbx.SAC``'s: an SB3 argument sbx's SAC does not have is
    dropped while it keeps the value that means SB3's behaviour that sbx has built in
    (``target_update_interval: 1``, ``optimize_memory_usage: false``) and refused otherwise.
    """
    sbx = backend_of(algo) is Backend.sbx
    params = _constructor_params(algo_class(algo))
    out: dict[str, Any] = {}
    for f in dataclasses.fields(algo):
        name, value = f.name, getattr(algo, f.name)
        if name in RLLAB3_KEYS:
            continue
        if name not in params:
            # An older SB3 without this argument: fine while it keeps the schema's default.
            default = f.default_factory() if callable(f.default_factory) else f.default
            if value != default and sbx:
                raise ConfigError(
                    f"algo.{name}",
                    f"got {value!r}, but sbx's SAC has no {name}: algo.backend=sbx runs only "
                    f"{default!r} (use algo.backend=sb3 to set it)",
                )
            if value != default:
                raise ConfigError(
                    f"algo.{name}",
                    f"not an argument of the installed stable-baselines3's "
                    f"{algo.name.upper()}; upgrade stable-baselines3 to set it",
                )
            continue
        out[name] = value
    if sbx:
        if out.get("use_sde"):
            raise ConfigError(
                "algo.use_sde",
                "got true, but sbx's SAC has no gSDE exploration: algo.backend=sbx runs only "
                "false (use algo.backend=sb3 for gSDE)",
            )
        if isinstance(out.get("ent_coef"), int | float):  # sbx asserts a float
            out["ent_coef"] = float(out["ent_coef"])
    if isinstance(out.get("train_freq"), list):  # SB3 wants (n, "step"|"episode") as a tuple
        out["train_freq"] = tuple(out["train_freq"])
    if "replay_buffer_kwargs" in out:
        out["replay_buffer_kwargs"] = out["replay_buffer_kwargs"] or None
    out["policy_kwargs"] = policy_kwargs(algo) or None
    return out
