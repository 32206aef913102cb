"""Every SB3 algorithm's training is exactly plain Stable-Baselines3, model selection included.

The plain side is SB3 alone: ``PPO``/``SAC`` with the lab's hyperparameters
(``benchmarks/plain_sb3.py``), A2C/DDPG/DQN/TD3 with SB3's defaults (TD3 with a
``NormalActionNoise``, as ``algo.action_noise`` builds it), SB3's own ``EvalCallback`` (the lab's
model selection) and an SB3 logger whose dumps are kept in memory. The rllab3 side is
``algo=<name>`` with the same seed and budget. PPO runs four rollouts of 512 steps (three updates
come before later episodes) with two selection evaluations, so a callback that disturbed training
would show in the episodes, the final weights or the losses. The final zips load with plain
SB3's ``<Class>.load`` (no rllab3 code).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import stable_baselines3
import torch
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise

from inprocess import one_thread, train_run

SEED = 3
NOISE = "algo.action_noise={kind:normal,sigma:0.3}"
CASES = {
    # algo: (rllab3 overrides, plain-SB3 arguments besides the lab's, steps, eval_freq)
    "ppo": (["algo.n_steps=512"], {"n_steps": 512}, 2048, 1024),
    "sac": ([], {}, 300, 150),
    "a2c": (["algo.log_interval=20"], {}, 300, 150),
    "ddpg": ([], {}, 300, 150),
    "dqn": (["env=cartpole"], {}, 400, 200),
    "td3": ([NOISE], {"action_noise": NormalActionNoise(np.zeros(1), np.full(1, 0.3))}, 300, 150),
}
LOG_INTERVAL = {"ppo": 1, "a2c": 20}  # the rllab3 side's; 4 for the others
ENV_ID = {"dqn": "CartPole-v1"}  # env=cartpole; the others rllab3's continuous CartPole


def _cls(algo: str) -> type:
    return getattr(stable_baselines3, algo.upper())


def _lab_hyperparameters(algo: str) -> dict[str, Any]:
    if algo not in ("ppo", "sac"):
        return {}  # SB3's defaults, as conf/algo/<algo>.yaml writes them out
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "plain_sb3.py"
    spec = importlib.util.spec_from_file_location("plain_sb3", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.lab_hyperparameters(algo)


class _Dumps(KVWriter):
    """Every dump of SB3's logger, kept as a dict."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def write(self, key_values: dict[str, Any], key_excluded: Any, step: int = 0) -> None:
        self.rows.append(dict(key_values))


def _plain_sb3(algo: str, log_path: Path) -> dict[str, Any]:
    _, extra, steps, eval_freq = CASES[algo]
    # One torch thread from the start, as the CLI (the orthogonal init's QR depends on it).
    with one_thread():
        env_id = ENV_ID.get(algo, "rllab3:ContinuousCartPole-v0")
        env = Monitor(gym.make(env_id))
        cls = _cls(algo)
        model = cls(
            "MlpPolicy",
            env,
            seed=SEED,
            device="cpu",
            verbose=0,
            **{**_lab_hyperparameters(algo), **extra},
        )
        dumps = _Dumps()
        model.set_logger(Logger(folder=None, output_formats=[dumps]))
        selection = EvalCallback(
            Monitor(gym.make(env_id)),
            eval_freq=eval_freq,
            n_eval_episodes=5,
            log_path=str(log_path),
            best_model_save_path=str(log_path),
            deterministic=True,
            verbose=0,
        )
        model.learn(
            total_timesteps=steps, callback=selection, log_interval=LOG_INTERVAL.get(algo, 4)
        )
    # Training values by update count: every dump, and what the last train() recorded.
    train = {}
    for values in [*dumps.rows, dict(model.logger.name_to_value)]:
        values = {k[len("train/") :]: v for k, v in values.items() if k.startswith("train/")}
        if values:
            train[values["n_updates"]] = values
    return {
        "returns": env.get_episode_rewards(),
        "lengths": env.get_episode_lengths(),
        "weights": model.policy.state_dict(),
        "train": train,
        "evaluated_at": selection.evaluations_timesteps,
        "timesteps": model.num_timesteps,
    }


# TD3 and DDPG share SAC's off-policy code path in SB3 and rllab3: checked with the slow tests.
_SLOW = ("td3", "ddpg")


@pytest.fixture(
    scope="module",
    params=[pytest.param(a, marks=pytest.mark.slow) if a in _SLOW else a for a in CASES],
)
def both_sides(request, tmp_path_factory):
    algo = request.param
    overrides, _, steps, eval_freq = CASES[algo]
    args = [f"algo={algo}", f"algo.total_timesteps={steps}", f"algo.eval_freq={eval_freq}"]
    rundir, summary = train_run(
        [*args, *overrides, f"seed={SEED}", "eval.episodes=1"], tmp_path_factory.mktemp(algo)
    )
    return algo, rundir, summary, _plain_sb3(algo, tmp_path_factory.mktemp(f"plain_{algo}"))


def test_same_training_episodes(both_sides):
    _, rundir, summary, plain = both_sides
    ours = pd.read_csv(rundir.file("rewards.csv"))
    assert len(ours) == len(plain["returns"]) == summary["train_episodes"] > 5
    np.testing.assert_array_equal(ours["return"].to_numpy(), plain["returns"])
    np.testing.assert_array_equal(ours["length"].to_numpy(), plain["lengths"])


def test_same_model_selection_steps(both_sides):
    _, rundir, summary, plain = both_sides
    evaluations = pd.read_csv(rundir.file("evaluations.csv"))
    assert (
        evaluations["timesteps"].tolist() == plain["evaluated_at"]
        and len(plain["evaluated_at"]) == 2
    )
    assert summary["train_timesteps"] == plain["timesteps"]


def test_same_final_weights(both_sides):
    algo, rundir, _, plain = both_sides
    cls = _cls(algo)
    final = cls.load(rundir.model_path("final", ".zip"), device="cpu").policy.state_dict()
    assert list(final) == list(plain["weights"])
    for key, value in plain["weights"].items():
        assert torch.equal(final[key], value), key


def test_same_losses(both_sides):
    algo, rundir, _, plain = both_sides
    losses = pd.read_csv(rundir.file("losses.csv"))
    updates = losses["n_updates"].astype(int).tolist()
    if algo == "ppo":  # one row per update, each of the four
        assert updates == sorted(plain["train"]) == [10, 20, 30, 40]
    assert set(updates) <= set(plain["train"]) and len(updates) >= 2
    for _, row in losses.iterrows():
        want = plain["train"][int(row["n_updates"])]
        if "loss" in want:  # PPO, DQN
            total = want["loss"]
        elif algo == "a2c":  # ent_coef 0.0, vf_coef 0.5 (SB3's defaults)
            total = want["policy_loss"] + 0.0 * want["entropy_loss"] + 0.5 * want["value_loss"]
        else:
            total = want["actor_loss"] + want["critic_loss"]
        assert row["loss"] == float(total), row["update"]
        for key, value in want.items():
            if key != "loss":
                assert row[key] == float(value), (row["update"], key)


def test_action_noise_from_the_config_is_in_the_plain_sb3_zip(both_sides):
    algo, rundir, _, _ = both_sides
    model = _cls(algo).load(rundir.model_path("best", ".zip"), device="cpu")
    if algo != "td3":
        assert model.action_noise is None
        return
    assert isinstance(model.action_noise, NormalActionNoise)
    assert np.array_equal(model.action_noise._sigma, [0.3])
    assert np.array_equal(model.action_noise._mu, [0.0])
