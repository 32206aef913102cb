"""The ``hyperparams`` group (``conf/hyperparams/``): where an algorithm's settings come from.

``hyperparams=none`` (the default) runs ``conf/algo/<name>.yaml`` as written: the lab's
settings (REINFORCE's, Table 3/4's PPO and SAC) and SB3's defaults for the rest. A value that is
the lab's own choice for its CartPole (:data:`LAB_VALUES`) is named in a one-line notice when it
runs on another env.

``hyperparams=zoo`` takes rl-zoo3's tuned settings for (algo, env id) from the installed
``rl_zoo3`` package's own files, ``rl_zoo3/hyperparams/<algo>.yml``, read with
``yaml.safe_load``: nothing of rl-zoo3 is imported (its ``__init__`` patches gymnasium's
``TimeLimit`` and imports its training code), and its Python strings (``policy_kwargs:
"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``) are parsed with :mod:`ast`, never
evaluated. :func:`zoo_preset` converts one entry into rllab3's keys (:func:`convert`); the launch
layer (:mod:`rllab3.launch.presets`) applies it under the command line's own values.
"""

from __future__ import annotations

import ast
import difflib
import functools
import importlib.metadata
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rllab3.extras import needs_extra
from rllab3.fields import ConfigError
from rllab3.messages import shorten, shown

KEY = "hyperparams"
# rllab3's algo.name -> rl-zoo's file, where the names differ.
ZOO_FILES = {"recurrent_ppo": "ppo_lstm"}
# rl-zoo keys rllab3 has no equivalent for, and what they are.
UNSUPPORTED = {
    "callback": "training callbacks",
    "vec_env_wrapper": "VecEnv wrappers (rllab3 has env.normalize and env.frame_stack)",
    "replay_buffer_class": "a replay buffer class",
    "monitor_kwargs": "Monitor arguments",
    "model_class": "HER's model class",
}
# rl-zoo's VecNormalize arguments -> env.normalize's keys (gamma is algo.gamma's, as rl-zoo's).
NORMALIZE_KEYS = {
    "norm_obs": "obs",
    "norm_reward": "reward",
    "clip_obs": "clip_obs",
    "clip_reward": "clip_reward",
    "epsilon": "epsilon",
    "gamma": None,
}
NOISE_KINDS = {"normal": "normal", "ornstein-uhlenbeck": "ornstein_uhlenbeck"}
# Module prefixes of the activation classes policy_kwargs strings name (nn.ReLU -> "ReLU").
TORCH_NN = ("nn", "th.nn", "torch.nn")
# The lab's own choices for its CartPole, by algorithm: dotted key -> where it comes from, and
# what to do instead. On another env a run that keeps one (the user did not set it) says so in
# one line (rllab3.launch.presets.lab_notices). PPO's Table 3 values are SB3's defaults.
LAB_VALUES: dict[str, tuple[dict[str, str], str]] = {
    "reinforce": (
        {"baseline.value": "the constant baseline b = 20"},
        "set baseline.value to a return typical of this env, or choose baseline=normalized",
    ),
    "sac": (
        {"algo.batch_size": "Table 4", "algo.gradient_steps": "the lab's code"},
        "set them, or choose hyperparams=zoo for rl-zoo3's tuned settings",
    ),
}


@dataclass(frozen=True)
class Preset:
    """An rl-zoo entry in rllab3's keys: ``values`` is ``{"algo": {...}, "env": {...}}``."""

    source: str  # e.g. "rl-zoo3 2.9.2, rl_zoo3/hyperparams/ppo.yml: CartPole-v1"
    where: str  # "ppo CartPole-v1", as messages name the entry
    values: dict[str, dict[str, Any]] = field(default_factory=dict)


# ----------------------------------------------------------------------------- rl-zoo's files
def zoo_dir() -> Path:
    """``rl_zoo3/hyperparams`` of the installed package, found without importing it."""
    spec = importlib.util.find_spec("rl_zoo3")
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError(KEY, needs_extra("hyperparams=zoo (the rl_zoo3 package)", "zoo"))
    return Path(next(iter(spec.submodule_search_locations))) / "hyperparams"


def zoo_version() -> str:
    return importlib.metadata.version("rl_zoo3")


@functools.cache
def zoo_file(name: str) -> dict[str, Any]:
    """``rl_zoo3/hyperparams/<name>.yml``, read once per process."""
    import yaml

    return yaml.safe_load((zoo_dir() / f"{name}.yml").read_text(encoding="utf-8"))


def zoo_algos() -> list[str]:
    return sorted(p.stem for p in zoo_dir().glob("*.yml"))


def zoo_preset(
    algo: str, env_id: str, entry: str | None = None, atari: Callable[[], bool] = lambda: False
) -> Preset:
    """rl-zoo3's settings for ``algo`` on ``env_id`` (``entry``: another entry of its file, e.g.
    ``Hopper-v4`` or ``default``; ``atari()``: the env is an ALE one, whose entry is ``atari``
    unless the file names it), converted; a missing file or entry is one ConfigError line."""
    name = ZOO_FILES.get(algo, algo)
    version = zoo_version()
    if not (zoo_dir() / f"{name}.yml").is_file():
        raise ConfigError(
            KEY,
            f"rl-zoo3 {version} has no hyperparameters for algo={algo} (it has files for "
            f"{', '.join(zoo_algos())}); drop hyperparams=zoo",
        )
    table = zoo_file(name)
    wanted = entry or env_id
    if wanted not in table and entry is None and "atari" in table and atari():
        wanted = "atari"
    if wanted not in table:
        raise ConfigError(KEY, _missing(algo, name, wanted, table, version))
    source = f"rl-zoo3 {version}, rl_zoo3/hyperparams/{name}.yml: {wanted}"
    where = f"{algo} {wanted}"
    return Preset(source, where, convert(table[wanted], where))


def _missing(algo: str, name: str, wanted: str, table: dict[str, Any], version: str) -> str:
    ids = sorted(k for k in table if k not in ("default", "atari"))
    close = difflib.get_close_matches(wanted, ids, n=3, cutoff=0.6)
    shown_ids = close + [i for i in ids if i not in close][: 6 - len(close)]
    more = f" and {len(ids) - len(shown_ids)} more" if len(ids) > len(shown_ids) else ""
    return (
        f"rl-zoo3 {version} has no {algo} hyperparameters for {wanted}; its {name}.yml has "
        f"{', '.join(shown_ids)}{more} (hyperparams.env_id=<one of them> takes that entry)"
    )


# ----------------------------------------------------------------------------- conversion
def convert(hp: dict[str, Any], where: str) -> dict[str, dict[str, Any]]:
    """One rl-zoo entry in rllab3's keys: ``n_timesteps`` -> ``algo.total_timesteps``,
    ``normalize`` / ``frame_stack`` / ``env_wrapper`` / ``env_kwargs`` -> ``env.*``, noise ->
    ``algo.action_noise``, Python strings parsed; every other key is the algorithm's argument
    of the same name (its schema checks it). Schedules (``lin_7.3e-4``) stay strings."""
    algo: dict[str, Any] = {}
    env: dict[str, Any] = {}
    for key, value in hp.items():
        if key in UNSUPPORTED:
            raise ConfigError(
                KEY,
                f"rl-zoo3's {where} sets {key} ({UNSUPPORTED[key]}), which rllab3 does not "
                "support; drop hyperparams=zoo and set the keys yourself",
            )
        if key == "n_timesteps":
            algo["total_timesteps"] = int(float(value))
        elif key == "policy" and "." in str(value):
            raise ConfigError(KEY, f"rl-zoo3's {where} names a policy class {shown(value)}")
        elif key in ("policy_kwargs", "replay_buffer_kwargs"):
            algo[key] = parse_kwargs(value, f"{where} {key}")
        elif key == "normalize":
            normalize = _normalize(value, where)
            if normalize:
                env["normalize"] = normalize
        elif key == "frame_stack":
            env["frame_stack"] = int(value)
        elif key == "env_wrapper":
            env["wrappers"] = wrappers(value, where)
        elif key == "env_kwargs":
            env["kwargs"] = parse_kwargs(value, f"{where} {key}")
        elif key in ("noise_type", "noise_std"):
            noise = _noise(hp, where)
            if noise is not None:
                algo["action_noise"] = noise
        else:
            algo[key] = value
    return {k: v for k, v in (("algo", algo), ("env", env)) if v}


def parse_kwargs(value: Any, where: str) -> Any:
    """rl-zoo's ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"`` as a plain mapping:
    literals, ``dict(...)``, ``{...}`` and ``nn.<Name>`` (-> ``"<Name>"``); anything else is
    refused. A value that is no string is taken as it is."""
    if not isinstance(value, str):
        return value
    try:
        node = ast.parse(value.strip(), mode="eval").body
    except SyntaxError:
        raise ConfigError(KEY, f"rl-zoo3's {where}: cannot parse {shown(value)}") from None
    return _literal(node, value, where)


def _literal(node: ast.AST, text: str, where: str) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        inner = _literal(node.operand, text, where)
        if isinstance(inner, int | float) and not isinstance(inner, bool):
            return -inner if isinstance(node.op, ast.USub) else inner
    elif isinstance(node, ast.List | ast.Tuple):
        return [_literal(e, text, where) for e in node.elts]
    elif isinstance(node, ast.Dict) and None not in node.keys:
        keys = [_literal(k, text, where) for k in node.keys]  # type: ignore[arg-type]
        if all(isinstance(k, str) for k in keys):
            return {k: _literal(v, text, where) for k, v in zip(keys, node.values, strict=True)}
    elif (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "dict"
        and not node.args
        and all(k.arg is not None for k in node.keywords)
    ):
        return {k.arg: _literal(k.value, text, where) for k in node.keywords}
    elif isinstance(node, ast.Attribute) and ast.unparse(node.value) in TORCH_NN:
        return node.attr  # a torch.nn class by name, as algo.policy_kwargs takes it
    raise ConfigError(
        KEY,
        f"rl-zoo3's {where}: {shorten(ast.unparse(node))} in {shown(text)} is not a literal, "
        "dict(...) or nn.<Name>; rllab3 reads these strings, it never runs them",
    )


def _normalize(value: Any, where: str) -> dict[str, Any] | None:
    """rl-zoo's ``normalize`` (true, or VecNormalize's arguments) as ``env.normalize``."""
    if isinstance(value, bool):
        return {"obs": True, "reward": True} if value else None
    given = parse_kwargs(value, f"{where} normalize")
    if not isinstance(given, dict):
        raise ConfigError(KEY, f"rl-zoo3's {where} normalize: got {shown(value)}")
    out: dict[str, Any] = {"obs": True, "reward": True}  # VecNormalize's defaults
    for key, v in given.items():
        if key not in NORMALIZE_KEYS:
            raise ConfigError(
                KEY,
                f"rl-zoo3's {where} normalize sets {key}; env.normalize takes "
                f"{', '.join(k for k in NORMALIZE_KEYS if NORMALIZE_KEYS[k])}",
            )
        if NORMALIZE_KEYS[key]:
            out[NORMALIZE_KEYS[key]] = v
    return out


def wrappers(value: Any, where: str) -> list[dict[str, Any]]:
    """rl-zoo's ``env_wrapper`` (a name, or a list of names and one-key ``{name: kwargs}``
    mappings) as ``env.wrappers``: ``[{name: ..., kwargs: {...}}]``, in order."""
    items = value if isinstance(value, list) else [value]
    out = []
    for item in items:
        if isinstance(item, str):
            out.append({"name": item, "kwargs": {}})
        elif isinstance(item, dict) and len(item) == 1:
            (name, kwargs), *_ = item.items()
            out.append({"name": str(name), "kwargs": dict(kwargs or {})})
        else:
            raise ConfigError(KEY, f"rl-zoo3's {where} env_wrapper: cannot read {shown(item)}")
    return out


def _noise(hp: dict[str, Any], where: str) -> dict[str, Any] | None:
    """rl-zoo's ``noise_type`` / ``noise_std`` as ``algo.action_noise``."""
    kind = hp.get("noise_type")
    if kind is None:
        return None
    kind = str(kind).strip()
    found = next((ours for theirs, ours in NOISE_KINDS.items() if theirs in kind), None)
    sigma = hp.get("noise_std")
    if found is None or not isinstance(sigma, int | float) or isinstance(sigma, bool):
        raise ConfigError(
            KEY,
            f"rl-zoo3's {where}: noise_type {shown(kind)} with noise_std {shown(sigma)}; "
            "algo.action_noise takes normal or ornstein-uhlenbeck with one number",
        )
    return {"kind": found, "sigma": float(sigma)}
