"""Command-line overrides reach the model that trains: asserted on the built SB3 / sbx objects.

Each override is checked on what the library built from it (the discount the algorithm holds, the
layer sizes of the networks, the activation modules, the optimiser instance), next to the
defaults, so an override dropped on its way from the config to ``PPO(...)``/``SAC(...)`` fails.
"""

from __future__ import annotations

import pytest
import torch
from stable_baselines3 import PPO
from torch import nn

from inprocess import run_config, train_run
from rllab3.algorithms.sb3 import build_model, make_train_env
from rllab3.algorithms.sb3_config import sbx_available

CHANGED = [
    "algo.gamma=0.9",
    "algo.policy_kwargs.net_arch=[32,16]",
    "+algo.policy_kwargs.optimizer_class=AdamW",
]


def _build(overrides: list[str]):
    run = run_config(overrides)
    return build_model(run, make_train_env(run.env), seed=0)


def _sizes(net: nn.Module) -> list[int]:
    return [m.out_features for m in net.modules() if isinstance(m, nn.Linear)]


def _activations(net: nn.Module) -> set[type]:
    leaves = [m for m in net.modules() if not list(m.children())]
    return {type(m) for m in leaves if not isinstance(m, nn.Linear | nn.Flatten)}


def _ppo_built(model) -> dict:
    extractor = model.policy.mlp_extractor
    return {
        "gamma": model.gamma,
        "pi": _sizes(extractor.policy_net),
        "vf": _sizes(extractor.value_net),
        "activations": _activations(extractor),
        "optimizer": type(model.policy.optimizer),
    }


def test_ppo_overrides_reach_the_model():
    default = _ppo_built(_build(["algo=ppo"]))
    assert default == {
        "gamma": 0.99,
        "pi": [64, 64],
        "vf": [64, 64],
        "activations": {nn.Tanh},
        "optimizer": torch.optim.Adam,
    }
    changed = _build(["algo=ppo", *CHANGED, "algo.policy_kwargs.activation_fn=ReLU"])
    assert _ppo_built(changed) == {
        "gamma": 0.9,
        "pi": [32, 16],
        "vf": [32, 16],
        "activations": {nn.ReLU},
        "optimizer": torch.optim.AdamW,
    }
    assert changed.rollout_buffer.gamma == 0.9  # where GAE reads it
    split_arch = ["~algo.policy_kwargs.net_arch", "+algo.policy_kwargs.net_arch={pi:[8],vf:[24]}"]
    split = _build(["algo=ppo", *split_arch])
    assert (_ppo_built(split)["pi"], _ppo_built(split)["vf"]) == ([8], [24])


def _sac_built(model) -> dict:
    return {
        "gamma": model.gamma,
        "actor": _sizes(model.actor.latent_pi),
        "critics": [_sizes(q) for q in model.critic.q_networks],
        "activations": _activations(model.actor.latent_pi) | _activations(model.critic),
        "optimizers": {type(model.actor.optimizer), type(model.critic.optimizer)},
    }


def test_sac_overrides_reach_the_model():
    small = ["algo=sac", "algo.buffer_size=1000"]
    assert _sac_built(_build(small)) == {
        "gamma": 0.99,
        "actor": [256, 256],
        "critics": [[256, 256, 1], [256, 256, 1]],
        "activations": {nn.ReLU},
        "optimizers": {torch.optim.Adam},
    }
    changed = _build([*small, *CHANGED, "algo.policy_kwargs.activation_fn=Tanh"])
    assert _sac_built(changed) == {
        "gamma": 0.9,
        "actor": [32, 16],
        "critics": [[32, 16, 1], [32, 16, 1]],
        "activations": {nn.Tanh},
        "optimizers": {torch.optim.AdamW},
    }


def test_overrides_reach_the_trained_and_saved_model(tmp_path):
    # Through the trainer: a tiny PPO run, then the zip it saved (plain SB3's load).
    budget = ["algo.total_timesteps=64", "algo.n_steps=64", "algo.batch_size=32", "eval.episodes=1"]
    overrides = ["algo=ppo", *budget, *CHANGED, "algo.policy_kwargs.activation_fn=ReLU"]
    rundir, summary = train_run(overrides, tmp_path / "run")
    assert summary["status"] == "completed"
    model = PPO.load(rundir.model_path("final", ".zip"), device="cpu")
    assert _ppo_built(model) == {
        "gamma": 0.9,
        "pi": [32, 16],
        "vf": [32, 16],
        "activations": {nn.ReLU},
        "optimizer": torch.optim.AdamW,
    }


@pytest.mark.skipif(not sbx_available(), reason="sbx-rl is not installed (the jax extra)")
def test_sbx_overrides_reach_the_model():
    import flax.linen
    import jax

    def built(model) -> dict:
        policy = model.policy
        shapes = jax.tree_util.tree_map(lambda x: x.shape, policy.actor_state.params)["params"]
        critic = policy.qf_state.params["params"]["VmapContinuousCritic_0"]
        return {
            "gamma": model.gamma,
            "actor": [shapes[f"Dense_{i}"]["kernel"][1] for i in range(2)],
            "critic": [critic[f"Dense_{i}"]["kernel"].shape[2] for i in range(2)],
            "activations": {policy.actor.activation_fn, policy.qf.activation_fn},
            "adamw": [
                "weight_decay" in state.opt_state.hyperparams
                for state in (policy.actor_state, policy.qf_state)
            ],
        }

    sbx = ["algo=sac", "algo.backend=sbx", "algo.buffer_size=1000"]
    # Every value below differs from sbx's default (relu, adam, 256-256, 0.99).
    changed = _build([*sbx, *CHANGED, "algo.policy_kwargs.activation_fn=Tanh"])
    assert type(changed).__module__.startswith("sbx")
    assert built(changed) == {
        "gamma": 0.9,
        "actor": [32, 16],
        "critic": [32, 16],
        "activations": {flax.linen.tanh},
        "adamw": [True, True],  # optax.adamw
    }
