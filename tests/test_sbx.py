"""``algo=sac algo.backend=sbx``: sbx's JAX SAC writing the same run directory as SB3's.

Needs the optional jax extra (``make setup EXTRAS=jax``); without it every test here skips.
The tests that need no sbx (the missing-extra error, the report label) are in test_sb3.py.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("sbx", reason="sbx-rl is not installed (the jax extra: make setup EXTRAS=jax)")

from conftest import run_cli
from rllab3.config import ConfigError
from rllab3.registry import ALGORITHMS, load_run_config, validate
from rllab3.rundir import RunDir
from test_sb3 import COMMON, SB3_FILES, _interrupt_after_rows, _start, _without_wall_time

SBX = ["algo=sac", "algo.backend=sbx"]
TINY = [*SBX, "algo.total_timesteps=300", "algo.eval_freq=150"]


@pytest.fixture(scope="module")
def sbx_runs(tmp_path_factory):
    """Two tiny sbx runs with seed 3 (``a``, ``b``)."""
    root = tmp_path_factory.mktemp("sbx")
    for name in ("a", "b"):
        res = run_cli([*TINY, *COMMON, "seed=3", f"hydra.run.dir={name}"], root)
        assert res.returncode == 0, res.stderr
    return root


def test_full_run_directory_and_summary(sbx_runs):
    run = sbx_runs / "a"
    for name in SB3_FILES:
        assert (run / name).is_file(), name
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["backend"] == "sbx"
    assert summary["train_timesteps"] == 300 and summary["selection_evaluations"] == 2
    assert summary["steps_per_s"] > 0
    assert RunDir(run).read_config()["algo"]["backend"] == "sbx"

    rewards = pd.read_csv(run / "rewards.csv")
    assert list(rewards.columns) == ["episode", "timesteps", "return", "length", "wall_time_s"]
    assert len(rewards) == summary["train_episodes"] > 0
    assert (rewards["return"] == rewards["length"]).all()

    losses = pd.read_csv(run / "losses.csv")
    assert list(losses.columns[:3]) == ["update", "timesteps", "loss"]
    # sbx logs the actor's and the critic's learning rates apart (learning_rate_actor/_critic)
    assert {"actor_loss", "critic_loss", "ent_coef", "ent_coef_loss", "n_updates"} <= set(
        losses.columns
    )
    assert losses["timesteps"].iloc[-1] == 300 and losses["n_updates"].iloc[-1] == 200
    assert losses["loss"].to_numpy() == pytest.approx(
        (losses["actor_loss"] + losses["critic_loss"]).to_numpy()
    )
    assert np.isfinite(losses.drop(columns=["update", "timesteps"]).to_numpy(float)).all()

    evaluations = pd.read_csv(run / "evaluations.csv")
    assert list(evaluations["timesteps"]) == [150, 300]
    assert len(pd.read_csv(run / "eval.csv")) == 5


def test_models_load_with_sbx_and_carry_table_4(sbx_runs):
    from sbx import SAC

    run = sbx_runs / "a"
    for which in ("best", "final"):
        model = SAC.load(run / f"{which}_model.zip", device="cpu")
        assert isinstance(model, SAC)
        assert model.learning_rate == 3e-4 and model.batch_size == 64
        assert (model.buffer_size, model.learning_starts) == (1_000_000, 100)
        assert (model.tau, model.gamma, model.gradient_steps) == (0.005, 0.99, -1)
        assert (model.train_freq.frequency, model.train_freq.unit.value) == (1, "step")
        assert model.ent_coef_init == "auto"
        assert model.policy.net_arch_pi == model.policy.net_arch_qf == [256, 256]
    assert SAC.load(run / "final_model.zip").num_timesteps == 300
    # The registry's loader (python -m rllab3.evaluate) picks sbx's class from config.yaml.
    act = ALGORITHMS["sac"].load_actor(load_run_config(run), RunDir(run), "best")
    actions = np.asarray(act(np.zeros((3, 4), dtype=np.float32)))
    assert actions.shape == (3, 1) and np.all(np.abs(actions) <= 1)


def test_same_seed_same_files(sbx_runs):
    # JAX on the CPU is deterministic for a fixed seed here: the files match to the bit.
    for name in ("rewards.csv", "losses.csv", "evaluations.csv", "eval.csv"):
        assert _without_wall_time(sbx_runs / "a" / name) == _without_wall_time(
            sbx_runs / "b" / name
        ), name


@pytest.mark.parametrize(
    ("overrides", "key", "message"),
    [
        (["algo.target_update_interval=2"], "algo.target_update_interval", "only 1"),
        (["algo.optimize_memory_usage=true"], "algo.optimize_memory_usage", "only False"),
        (["algo.use_sde=true"], "algo.use_sde", "gSDE"),
        (["algo.policy_kwargs.activation_fn=Foo"], "algo.policy_kwargs.activation_fn", "flax"),
        (["+algo.policy_kwargs.ortho_init=true"], "algo.policy_kwargs.ortho_init", "takes:"),
        (["algo.backend=jax"], "algo.backend", "sb3, sbx"),
    ],
)
def test_what_sbx_cannot_run_is_a_one_line_error(compose_cfg, overrides, key, message):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg([*SBX, *overrides]))
    assert err.value.key == key, str(err.value)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "overrides",
    [
        ["algo.policy_kwargs.activation_fn=Tanh", "algo.ent_coef=0.1", "algo.batch_size=256"],
        ["algo.ent_coef=auto_0.5", "algo.train_freq=[1,episode]", "algo.n_steps=3"],
        ["+algo.policy_kwargs.layer_norm=true", "+algo.policy_kwargs.optimizer_class=AdamW"],
        ["~algo.policy_kwargs.net_arch", "+algo.policy_kwargs.net_arch={pi:[32],qf:[64]}"],
    ],
)
def test_sbx_arguments_that_map(compose_cfg, overrides):
    run = validate(compose_cfg([*SBX, *overrides]))
    assert run.algo.backend == "sbx"


CONFINED = """
import os, sys
from rllab3.threads import confine_to_cpus
before = len(os.sched_getaffinity(0))
cpus = confine_to_cpus(1)
import jax.numpy as jnp
jnp.ones(3).block_until_ready()
tasks = os.listdir("/proc/self/task")
print(before, cpus, {len(os.sched_getaffinity(int(t))) for t in tasks})
"""


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs a machine with >= 2 CPUs")
def test_one_thread_job_is_confined_to_one_cpu():
    res = subprocess.run(
        [sys.executable, "-c", CONFINED], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    before, cpus, per_thread = res.stdout.strip().split(" ", 2)
    assert int(before) >= 2 and len(json.loads(cpus)) == 1
    assert per_thread == "{1}"  # every thread of the process, XLA's pool included


def test_interrupt_checkpoints_and_resume_completes(tmp_path):
    args = [
        *SBX,
        "algo.total_timesteps=400",
        "algo.eval_freq=150",
        "algo.buffer_size=1000",
        "checkpoint.every_steps=100",
    ]
    run = tmp_path / "run"
    err = _interrupt_after_rows(
        _start([*args, *COMMON, "hydra.run.dir=run"], tmp_path),
        run / "rewards.csv",
        3,
        signal.SIGTERM,
    )
    assert "resume with" in err
    assert json.loads((run / "summary.json").read_text())["status"] == "interrupted"
    res = run_cli(["resume=true", "hydra.run.dir=run", "progress=off"], tmp_path)
    assert res.returncode == 0, res.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["backend"] == "sbx"
    assert summary["train_timesteps"] >= 400
    rewards = pd.read_csv(run / "rewards.csv")
    assert (rewards["episode"] == np.arange(len(rewards))).all()
    from sbx import SAC

    assert SAC.load(run / "final_model.zip").num_timesteps == summary["train_timesteps"]


# ----------------------------------------------------------------------------- other algorithms
@pytest.mark.parametrize(
    ("overrides", "key", "message"),
    [
        (["algo=dqn", "env=cartpole"], "algo.max_grad_norm", "only inf"),
        (["algo=ppo", "algo.use_sde=true"], "algo.use_sde", "gSDE"),
        (["algo=td3", "algo.optimize_memory_usage=true"], "algo.optimize_memory_usage", "False"),
        (["algo=ddpg", "algo.optimize_memory_usage=true"], "algo.optimize_memory_usage", "False"),
        (
            ["algo=ppo", "algo.policy_kwargs.activation_fn=Foo"],
            "algo.policy_kwargs.activation_fn",
            "flax",
        ),
    ],
)
def test_what_sbx_cannot_run_of_the_other_algorithms(compose_cfg, overrides, key, message):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg([*overrides, "algo.backend=sbx"]))
    assert err.value.key == key, str(err.value)
    assert message in str(err.value) and "\n" not in str(err.value)


BUFFER = ["algo.learning_starts=1000", "algo.buffer_size=1000"]  # no gradient step
SBX_TINY = {
    "td3": ["algo=td3", *BUFFER, "algo.action_noise={kind:normal,sigma:0.1}"],
    "ddpg": ["algo=ddpg", *BUFFER],
    "dqn": ["algo=dqn", "env=cartpole", *BUFFER, "algo.max_grad_norm=inf"],
    "ppo": ["algo=ppo", "algo.n_steps=16", "algo.batch_size=16", "algo.n_epochs=1"],
}


@pytest.mark.parametrize("algo", list(SBX_TINY))
def test_sbx_zips_of_the_other_algorithms_load_without_pickles(compose_cfg, tmp_path, algo):
    import jax

    from rllab3.algorithms import sb3_io
    from rllab3.algorithms.sb3 import build_model, load_model, make_train_env
    from rllab3.algorithms.sb3_config import algo_class

    run = validate(compose_cfg([*SBX_TINY[algo], "algo.backend=sbx"]))
    model = build_model(run, make_train_env(run.env), seed=0)
    model.learn(16)
    path = tmp_path / "model.zip"
    sb3_io.save_model(model, path)
    assert "policy" in sb3_io.serialised_keys(path)  # sbx pickles the whole policy
    safe, plain = load_model(run, path), algo_class(run.algo).load(path, device="cpu")
    leaves = [jax.tree_util.tree_leaves(sb3_io._jax_tree(m)) for m in (plain, safe)]
    assert len(leaves[0]) == len(leaves[1]) > 0
    assert all(np.array_equal(a, b) for a, b in zip(*leaves, strict=True))
    obs = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    for other in (model, plain):  # the trained weights, not a fresh reference's
        np.testing.assert_array_equal(
            other.predict(obs, deterministic=True)[0], safe.predict(obs, deterministic=True)[0]
        )
    if algo == "td3":
        assert type(safe.action_noise).__name__ == "NormalActionNoise"
