"""PPO and SAC through Stable-Baselines3: run directories, plain-SB3 models, validation, seeds."""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from omegaconf import OmegaConf
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.evaluation import evaluate_policy as sb3_evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from conftest import run_cli
from inprocess import train_run
from rllab3.algorithms import sb3_io
from rllab3.algorithms.sb3 import build_model, deterministic_actor, make_train_env
from rllab3.algorithms.sb3_config import NOT_FROM_CONFIG, RLLAB3_KEYS, sb3_base_class, sb3_kwargs
from rllab3.config import ConfigError
from rllab3.evaluation import evaluate_policy, evaluate_sequential
from rllab3.registry import ALGORITHMS, validate
from rllab3.rundir import CsvLog, RunDir, read_csv_rows

SB3_FILES = (
    "config.yaml",
    "command.txt",
    "meta.json",
    "rewards.csv",
    "losses.csv",
    "evaluations.csv",
    "eval.csv",
    "summary.json",
    "best_model.zip",
    "final_model.zip",
)
COMMON = ["eval.episodes=5", "progress=off"]
# Tiny budgets: PPO 4 rollouts of 512 steps, SAC 200 gradient steps; two selection evaluations.
TINY = {
    "ppo": ["algo=ppo", "algo.total_timesteps=2048", "algo.n_steps=512", "algo.eval_freq=1024"],
    "sac": ["algo=sac", "algo.total_timesteps=300", "algo.eval_freq=150"],
}
LOSS_COLUMNS = {
    "ppo": {
        "policy_gradient_loss",
        "value_loss",
        "entropy_loss",
        "approx_kl",
        "clip_fraction",
        "clip_range",
        "explained_variance",
        "learning_rate",
        "n_updates",
    },
    "sac": {"actor_loss", "critic_loss", "ent_coef", "ent_coef_loss", "learning_rate", "n_updates"},
}
CARTPOLE = OmegaConf.create(
    {
        "name": "continuous_cartpole",
        "id": "ContinuousCartPole-v0",
        "kwargs": {},
        "max_episode_steps": 500,
        "time_limit_terminal": True,
    }
)


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    """Each algorithm twice with seed 3: ``a`` through the CLI, ``b`` in the test process (the
    same files: what test_same_seed_same_files checks); the runs several tests read."""
    root = tmp_path_factory.mktemp("sb3")
    runs = {}
    for algo, args in TINY.items():
        res = run_cli([*args, *COMMON, "seed=3", f"hydra.run.dir={algo}_a"], root)
        assert res.returncode == 0, res.stderr
        runs[algo, "a"] = root / f"{algo}_a"
        runs[algo, "b"] = train_run([*args, *COMMON, "seed=3"], root / f"{algo}_b")[0].path
    return runs


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_full_run_directory_and_summary(tiny_runs, algo):
    run = tiny_runs[algo, "a"]
    for name in SB3_FILES:
        assert (run / name).is_file(), name
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert (summary["algo"], summary["baseline"], summary["seed"]) == (algo, "none", 3)
    steps = 2048 if algo == "ppo" else 300
    assert summary["train_timesteps"] == steps
    assert 0 < summary["train_time_s"] <= summary["learn_time_s"]
    assert summary["selection_evaluations"] == 2 and summary["selected_model"] == "best"
    assert summary["best_timesteps"] in (steps // 2, steps)

    rewards = pd.read_csv(run / "rewards.csv")
    assert list(rewards.columns) == ["episode", "timesteps", "return", "length", "wall_time_s"]
    assert len(rewards) == summary["train_episodes"] > 0
    assert (rewards["episode"] == np.arange(len(rewards))).all()
    assert (rewards["return"] == rewards["length"]).all()
    assert (np.diff(rewards["timesteps"]) == rewards["length"].iloc[1:]).all()
    assert rewards["timesteps"].iloc[0] == rewards["length"].iloc[0]
    assert rewards["wall_time_s"].is_monotonic_increasing

    losses = pd.read_csv(run / "losses.csv")
    assert list(losses.columns[:3]) == ["update", "timesteps", "loss"]
    assert LOSS_COLUMNS[algo] <= set(losses.columns)
    assert np.isfinite(losses.drop(columns=["update", "timesteps"]).to_numpy(float)).all()
    if algo == "ppo":  # one row per update, at the step the update ran
        assert list(losses["timesteps"]) == [512, 1024, 1536, 2048]
        assert list(losses["n_updates"]) == [10, 20, 30, 40]
    else:  # SB3 dumps every 4 episodes; the last row is the end of training
        assert losses["timesteps"].iloc[-1] == 300 and losses["n_updates"].iloc[-1] == 200
        assert losses["loss"].to_numpy() == pytest.approx(
            (losses["actor_loss"] + losses["critic_loss"]).to_numpy()
        )

    evaluations = pd.read_csv(run / "evaluations.csv")
    assert list(evaluations["timesteps"]) == [steps // 2, steps]
    best_row = evaluations.loc[evaluations["return_mean"].idxmax()]
    assert best_row["timesteps"] == summary["best_timesteps"]

    ev = pd.read_csv(run / "eval.csv")
    assert len(ev) == 5 == summary["eval_episodes"]
    assert ev["return"].mean() == pytest.approx(summary["eval_return_mean"])
    assert summary["eval_by_model"]["best"]["return_mean"] == summary["eval_return_mean"]
    assert RunDir(run).read_config()["algo"]["name"] == algo


PLAIN_SB3 = """
import sys, gymnasium as gym
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.evaluation import evaluate_policy
for cls, path in ((PPO, sys.argv[1]), (SAC, sys.argv[2])):
    for which in ("best_model.zip", "final_model.zip"):
        model = cls.load(f"{path}/{which}", device="cpu")
        env = gym.make("rllab3:ContinuousCartPole-v0")
        mean, std = evaluate_policy(model, env, n_eval_episodes=3, deterministic=True)
        assert 0 < mean <= 500, mean
        print(cls.__name__, which, model.num_timesteps, mean)
"""


def test_models_are_plain_sb3_zips(tiny_runs):
    res = subprocess.run(
        [sys.executable, "-c", PLAIN_SB3, str(tiny_runs["ppo", "a"]), str(tiny_runs["sac", "a"])],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert "PPO final_model.zip 2048" in res.stdout and "SAC final_model.zip 300" in res.stdout


def _without_wall_time(path):
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in ("wall_time_s",) if c in df.columns]).to_csv(index=False)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_same_seed_same_files(tiny_runs, algo):
    a, b = tiny_runs[algo, "a"], tiny_runs[algo, "b"]
    for name in ("rewards.csv", "losses.csv", "evaluations.csv", "eval.csv"):
        assert _without_wall_time(a / name) == _without_wall_time(b / name), name
    assert (a / "eval.csv").read_bytes() == (b / "eval.csv").read_bytes()


def test_other_seed_differs(tiny_runs, tmp_path):
    train_run([*TINY["ppo"], *COMMON, "seed=4"], tmp_path / "run")
    assert _without_wall_time(tmp_path / "run" / "rewards.csv") != _without_wall_time(
        tiny_runs["ppo", "a"] / "rewards.csv"
    )


@pytest.fixture(scope="module")
def default_runs(tmp_path_factory):
    """PPO (one rollout) and SAC (200 steps) with nothing but the budget changed, seed 0."""
    root = tmp_path_factory.mktemp("sb3_defaults")
    for algo, steps in DEFAULT_BUDGET.items():
        train_run([f"algo={algo}", f"algo.total_timesteps={steps}", *COMMON], root / algo)
    return root


DEFAULT_BUDGET = {"ppo": 2048, "sac": 200}


def test_hyperparameters_in_the_zips_are_tables_3_and_4(default_runs, compose_cfg):
    # Only the budget differs from the defaults; what SB3 saved is what trained.
    tmp_path = default_runs
    ppo = PPO.load(tmp_path / "ppo" / "final_model.zip", device="cpu")
    assert ppo.learning_rate == 3e-4 and ppo.lr_schedule(1.0) == 3e-4
    assert (ppo.n_steps, ppo.batch_size, ppo.n_epochs) == (2048, 64, 10)
    assert (ppo.gae_lambda, ppo.clip_range(1.0), ppo.gamma) == (0.95, 0.2, 0.99)
    assert (ppo.ent_coef, ppo.vf_coef, ppo.max_grad_norm, ppo.clip_range_vf) == (
        0.0,
        0.5,
        0.5,
        None,
    )
    assert ppo.num_timesteps == 2048 and ppo.n_envs == 1
    extractor = ppo.policy.mlp_extractor
    assert [m.out_features for m in extractor.policy_net if hasattr(m, "out_features")] == [64, 64]
    assert [m.out_features for m in extractor.value_net if hasattr(m, "out_features")] == [64, 64]
    assert ppo.policy.activation_fn.__name__ == "Tanh"

    sac = SAC.load(tmp_path / "sac" / "final_model.zip", device="cpu")
    assert sac.learning_rate == 3e-4 and sac.batch_size == 64
    assert (sac.buffer_size, sac.learning_starts) == (1_000_000, 100)
    assert (sac.tau, sac.gamma, sac.target_update_interval) == (0.005, 0.99, 1)
    assert (sac.train_freq.frequency, sac.train_freq.unit.value) == (1, "step")
    assert sac.gradient_steps == -1 and sac.ent_coef == "auto"
    assert sac.num_timesteps == 200
    assert sac.policy.net_arch == [256, 256]

    for algo in ("ppo", "sac"):
        run = validate(compose_cfg([f"algo={algo}"]))
        assert (run.algo.total_timesteps, run.algo.eval_freq, run.algo.eval_episodes) == (
            100_000,
            10_000,
            5,
        )
        assert run.baseline.name == "none" and run.threads == 1 and run.eval.episodes == 100


def test_discrete_cartpole_with_ppo(tmp_path):
    train_run([*TINY["ppo"], "algo.total_timesteps=1024", "env=cartpole", *COMMON], tmp_path / "r")
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["status"] == "completed"


def test_tensorboard_of_sb3s_logger(tmp_path):
    args = [*TINY["sac"], "algo.total_timesteps=150", "logger.tensorboard=true", *COMMON]
    train_run(args, tmp_path / "r")
    assert list((tmp_path / "r" / "tensorboard").glob("events.out.tfevents.*"))


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("overrides", "key", "message"),
    [
        (["algo=ppo", "baseline=constant"], "baseline", "takes no baseline"),
        (["algo=sac", "baseline=normalized"], "baseline", "takes no baseline"),
        (["algo=ppo", "+algo.learning_rat=0.001"], "algo.learning_rat", "unknown key"),
        (["algo=sac", "+algo.clip_range=0.2"], "algo.clip_range", "unknown key"),
        (["algo=ppo", "+algo.seed=3"], "algo.seed", "unknown key"),
        (["algo=ppo", "algo.n_steps=abc"], "algo.n_steps", "an integer"),
        (["algo=ppo", "algo.batch_size=1"], "algo.batch_size", "> 1"),
        (["algo=ppo", "algo.gae_lambda=1.5"], "algo.gae_lambda", "[0, 1]"),
        (["algo=sac", "algo.tau=0"], "algo.tau", "(0, 1]"),
        (["algo=sac", "algo.ent_coef=fancy"], "algo.ent_coef", "auto"),
        (["algo=sac", "algo.train_freq=[2,epoch]"], "algo.train_freq", "step|episode"),
        (["algo=sac", "algo.gradient_steps=-2"], "algo.gradient_steps", "-1"),
        (["algo=sac", "env=cartpole"], "env", "needs a continuous (Box) action space"),
        (["algo=ppo", "algo.policy=Mlp"], "algo.policy", "MlpPolicy"),
        (["algo=ppo", "+algo.policy_kwargs.net_arc=[8]"], "algo.policy_kwargs.net_arc", "takes:"),
        (["algo=ppo", "algo.policy_kwargs.net_arch=[0]"], "algo.policy_kwargs.net_arch", "sizes"),
        (
            ["algo=sac", "algo.policy_kwargs.activation_fn=Foo"],
            "algo.policy_kwargs.activation_fn",
            "torch.nn",
        ),
        (
            ["algo=ppo", "+algo.policy_kwargs.ortho_init=maybe"],
            "algo.policy_kwargs.ortho_init",
            "true or false",
        ),
    ],
)
def test_bad_sb3_settings_are_one_line_errors(compose_cfg, overrides, key, message):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(overrides))
    assert err.value.key == key, str(err.value)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "overrides", [["algo.optimize_memory_usage=true"], ["+algo.replay_buffer_kwargs.bogus=1"]]
)
@pytest.mark.parametrize("sweep", [False, True])
def test_what_sb3s_constructor_refuses_is_one_line_before_anything_is_written(
    tmp_path, overrides, sweep
):
    """A single run's pre-flight builds the model that will train, a sweep's one per setting
    on a spare env: SB3's own refusal is a one-line error naming ``algo``, nothing written."""
    from rllab3.launch.preflight import prevalidate

    out = [f"hydra.sweep.dir={tmp_path}/s", "-m", "seed=0,1"] if sweep else []
    argv = ["algo=sac", *overrides, *out, f"hydra.run.dir={tmp_path}/r"]
    with pytest.raises(ConfigError) as err:
        prevalidate(argv)
    assert err.value.key == "algo" and "stable-baselines3 refused these SAC arguments" in str(
        err.value
    )
    assert "\n" not in str(err.value) and not any(tmp_path.iterdir())


_COUNTED_RUN = """
import functools, sys
import stable_baselines3
from rllab3 import registry

built, validated = [], []
init, validate_run = stable_baselines3.PPO.__init__, registry.validate_run

@functools.wraps(init)  # its signature too: PPO's schema is read from it
def counted_init(self, *args, **kwargs):
    if kwargs.get("_init_setup_model", True):  # built, not loaded from a zip (the best model)
        built.append(1)
    init(self, *args, **kwargs)

def counted_validation(*args, **kwargs):
    validated.append(1)
    return validate_run(*args, **kwargs)

stable_baselines3.PPO.__init__, registry.validate_run = counted_init, counted_validation
from rllab3 import cli

sys.argv = ["rllab3", *sys.argv[1:]]
cli.main()
print(f"built {len(built)} validated {len(validated)}")
"""


def test_a_fresh_ppo_run_builds_one_model_and_validates_once(tmp_path):
    """Pre-flight's validated config and the model it built are what trains: no second
    validation in Hydra's job, no throwaway model to check the arguments."""
    args = [*TINY["ppo"], "algo.total_timesteps=512", "algo.n_steps=256", *COMMON]
    res = subprocess.run(
        [sys.executable, "-c", _COUNTED_RUN, *args, "hydra.run.dir=run"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "built 1 validated 1", res.stdout
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] == "completed"


@pytest.mark.parametrize(
    "overrides",
    [
        ["algo=ppo", "algo.policy_kwargs.net_arch=[128,128]", "algo.gamma=0.95"],
        [
            "algo=ppo",
            "~algo.policy_kwargs.net_arch",
            "+algo.policy_kwargs.net_arch={pi:[32],vf:[64]}",
        ],
        [
            "algo=ppo",
            "algo.clip_range_vf=0.1",
            "algo.target_kl=0.02",
            "+algo.policy_kwargs.ortho_init=false",
        ],
        [
            "algo=sac",
            "algo.ent_coef=auto_0.1",
            "algo.train_freq=[1,episode]",
            "algo.batch_size=256",
        ],
        [
            "algo=sac",
            "algo.ent_coef=0.2",
            "+algo.policy_kwargs.optimizer_class=AdamW",
            "+algo.policy_kwargs.n_critics=1",
        ],
    ],
)
def test_any_sb3_argument_can_be_set(compose_cfg, overrides):
    """Every value the config sets reaches the SB3 model built from it (the learning rate set
    off SB3's default too, since a dropped argument keeps the default and would pass)."""
    run = validate(compose_cfg([*overrides, "algo.learning_rate=0.00123"]))
    kwargs = sb3_kwargs(run.algo)
    model = build_model(run, make_train_env(run.env), seed=0)
    assert model.learning_rate == 0.00123
    optimizers = [m.optimizer for m in model.policy.modules() if hasattr(m, "optimizer")]
    assert optimizers and all(o.param_groups[0]["lr"] == 0.00123 for o in optimizers)
    checked = 0
    for name, value in kwargs.items():
        held = getattr(model, name, None)
        if isinstance(value, bool | int | float | str) and isinstance(held, type(value)):
            assert held == value, name
            checked += 1
    assert checked >= 4, kwargs
    if kwargs.get("policy_kwargs"):
        for key, value in kwargs["policy_kwargs"].items():
            assert model.policy_kwargs[key] == value, key


def test_cli_refuses_before_any_run_directory(cli, tmp_path):
    for args in (["algo=ppo", "baseline=constant"], ["algo=sac", "+algo.buffer=10"]):
        res = cli(*args, "hydra.run.dir=run")
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("rllab3: error: "), res.stderr
        assert "Traceback" not in res.stderr + res.stdout
        assert not (tmp_path / "run").exists()


SB3_ALGOS = [name for name, entry in ALGORITHMS.items() if entry.check is not None]


@pytest.mark.parametrize("algo", SB3_ALGOS)
def test_schema_covers_the_sb3_constructor(compose_cfg, algo):
    discrete = "env=masked_choice" if algo == "maskable_ppo" else "env=cartpole"  # action masks
    env = [] if ALGORITHMS[algo].continuous_actions else [discrete]
    cls = sb3_base_class(validate(compose_cfg([f"algo={algo}", *env])).algo)
    schema = ALGORITHMS[algo].schema
    fields = {f.name for f in dataclasses.fields(schema)} - set(RLLAB3_KEYS)
    params = set(inspect.signature(cls.__init__).parameters) - NOT_FROM_CONFIG
    assert fields == params, cls.__name__
    # the composed config has every argument, with SB3's default where the lab's is not set
    # (the SB3 YAMLs write them out; sb3-contrib's compose them from /sb3_defaults)
    yaml_keys = set(compose_cfg([f"algo={algo}", *env]).algo)
    assert yaml_keys == {f.name for f in dataclasses.fields(schema)}, algo


# ----------------------------------------------------------------------------- evaluation
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_batched_evaluation_equals_sequential_for_sb3_policies(tiny_runs, algo):
    # Batched predict agrees with one-at-a-time predict to float rounding (~1e-9), which does
    # not change an episode: the three evaluations give the same returns and lengths. The
    # models are trained ones (tiny budgets), whose episodes end at many different steps.
    cls = PPO if algo == "ppo" else SAC
    model = cls.load(tiny_runs[algo, "a"] / "final_model.zip", device="cpu")
    act = deterministic_actor(model)  # the test phase's own actor, not a copy of it
    obs = np.random.default_rng(0).uniform(-0.05, 0.05, size=(64, 4)).astype(np.float32)
    np.testing.assert_array_equal(act(obs), model.predict(obs, deterministic=True)[0])
    assert not np.array_equal(act(obs), model.predict(obs, deterministic=False)[0])

    seq_returns, seq_lengths = evaluate_sequential(act, CARTPOLE, 10, seed=7)
    batched_returns, batched_lengths = evaluate_policy(act, CARTPOLE, 10, seed=7)
    np.testing.assert_array_equal(seq_returns, batched_returns)
    np.testing.assert_array_equal(seq_lengths, batched_lengths)
    assert len(set(seq_lengths.tolist())) >= 4, seq_lengths  # the batch shrinks step by step

    # SB3's own: one reset with the seed, then the auto-resetting env continues the stream.
    vec = DummyVecEnv([lambda: Monitor(gym.make("rllab3:ContinuousCartPole-v0"))])
    vec.seed(7)
    sb3_returns, sb3_lengths = sb3_evaluate_policy(
        model, vec, n_eval_episodes=10, deterministic=True, return_episode_rewards=True
    )
    np.testing.assert_array_equal(np.asarray(sb3_returns), seq_returns)
    np.testing.assert_array_equal(np.asarray(sb3_lengths), seq_lengths)


# ----------------------------------------------------------------------------- plain SB3
def _plain_script():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "plain_sb3.py"
    spec = importlib.util.spec_from_file_location("plain_sb3", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return path, module


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_plain_script_builds_the_same_model_as_the_config(compose_cfg, algo):
    _, plain_sb3 = _plain_script()
    run = validate(
        compose_cfg(
            [f"algo={algo}", "algo.buffer_size=1000"] if algo == "sac" else [f"algo={algo}"]
        )
    )
    cls = PPO if algo == "ppo" else SAC
    env = Monitor(gym.make("rllab3:ContinuousCartPole-v0"))
    hyper = {
        **plain_sb3.lab_hyperparameters(algo),
        **({"buffer_size": 1000} if algo == "sac" else {}),
    }
    plain = cls("MlpPolicy", env, seed=0, device="cpu", **hyper)
    ours = build_model(run, make_train_env(run.env), seed=0)
    for name in sb3_kwargs(run.algo):
        if name in ("policy_kwargs", "replay_buffer_kwargs"):
            continue
        a, b = (getattr(m, name if hasattr(m, name) else f"_{name}") for m in (plain, ours))
        if callable(a):
            a, b = a(1.0), b(1.0)
        assert a == b, name
    theirs, mine = plain.policy.state_dict(), ours.policy.state_dict()
    assert list(theirs) == list(mine)
    for key in theirs:  # same architecture, same initial weights
        assert torch.equal(theirs[key], mine[key]), key


def test_training_is_exactly_plain_sb3(tiny_runs, default_runs, tmp_path):
    # The callbacks (model selection included) only listen: plain SB3 with the same seed
    # experiences the same training episodes.
    path, _ = _plain_script()
    cases = [
        ("sac", 300, 3, tiny_runs["sac", "a"]),
        ("ppo", DEFAULT_BUDGET["ppo"], 0, default_runs / "ppo"),
    ]
    for algo, steps, seed, run in cases:
        out = tmp_path / f"{algo}.csv"
        res = subprocess.run(
            [
                sys.executable,
                str(path),
                "--algo",
                algo,
                "--timesteps",
                str(steps),
                "--seed",
                str(seed),
                "--episodes-csv",
                str(out),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert res.returncode == 0, res.stderr
        assert "learn" in res.stdout
        plain = pd.read_csv(out)
        ours = pd.read_csv(run / "rewards.csv")
        assert len(plain) == len(ours) > 0, algo
        np.testing.assert_array_equal(plain["return"].to_numpy(), ours["return"].to_numpy())
        np.testing.assert_array_equal(plain["length"].to_numpy(), ours["length"].to_numpy())


# ----------------------------------------------------------------------------- stop and resume
def _start(args, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "rllab3", *args],
        cwd=cwd,
        env={**os.environ, "MPLBACKEND": "Agg"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _interrupt_after_rows(proc, rewards, rows, signum):
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if rewards.exists() and len(rewards.read_text().splitlines()) > rows:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    return err


@pytest.mark.parametrize(
    ("algo", "args", "rows", "signame"),
    [
        ("ppo", [*TINY["ppo"], "algo.total_timesteps=4096"], 10, "SIGINT"),
        (
            "sac",
            [
                *TINY["sac"],
                "algo.total_timesteps=400",
                "algo.buffer_size=1000",
                "checkpoint.every_steps=100",
            ],
            3,
            "SIGTERM",
        ),
    ],
)
def test_interrupt_checkpoints_and_resume_completes(tmp_path, algo, args, rows, signame):
    run = tmp_path / "run"
    signum = getattr(signal, signame)
    err = _interrupt_after_rows(
        _start([*args, *COMMON, "hydra.run.dir=run"], tmp_path), run / "rewards.csv", rows, signum
    )
    assert "resume with" in err
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    pointer = json.loads((run / "checkpoints" / "sb3_latest.json").read_text())
    folder = run / "checkpoints" / pointer["folder"]
    assert pointer["timesteps"] == summary["train_timesteps"]
    assert [p.name for p in (run / "checkpoints").iterdir() if p.is_dir()] == [folder.name]
    cls = PPO if algo == "ppo" else SAC
    saved = cls.load(folder / "model.zip", device="cpu")
    assert saved.num_timesteps == pointer["timesteps"]
    if algo == "sac":
        sb3_io.load_replay_buffer(saved, folder)  # replay_buffer.npz + .json, no pickle
        # The transition of the step that saw the stop flag is not stored yet.
        assert saved.replay_buffer.size() in (pointer["timesteps"] - 1, pointer["timesteps"])
    episodes_at_stop = summary["train_episodes"]

    res = run_cli(["resume=true", "hydra.run.dir=run", "progress=off"], tmp_path)
    assert res.returncode == 0, res.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed"
    total = 4096 if algo == "ppo" else 400
    assert summary["train_timesteps"] >= total
    rewards = pd.read_csv(run / "rewards.csv")
    assert (rewards["episode"] == np.arange(len(rewards))).all()
    assert rewards["timesteps"].is_monotonic_increasing and len(rewards) > episodes_at_stop
    assert len(rewards) == summary["train_episodes"]
    losses = pd.read_csv(run / "losses.csv")
    assert (losses["update"] == np.arange(len(losses))).all()
    assert losses["timesteps"].is_monotonic_increasing
    assert cls.load(run / "final_model.zip").num_timesteps == summary["train_timesteps"]


def test_periodic_checkpoint_keeps_only_the_latest(tiny_runs, tmp_path):
    train_run([*TINY["ppo"], "checkpoint.every_steps=512", *COMMON, "seed=3"], tmp_path / "r")
    checkpoints = tmp_path / "r" / "checkpoints"
    pointer = json.loads((checkpoints / "sb3_latest.json").read_text())
    assert pointer["timesteps"] == 2048 and pointer["state"]["evaluations"] == 2
    assert sorted(p.name for p in checkpoints.iterdir()) == ["sb3_2048", "sb3_latest.json"]
    saved = {p.name for p in (checkpoints / "sb3_2048").iterdir()}
    assert saved == {"model.zip", "best_model.zip", "run_state.json", "run_state.npz"}
    # Checkpointing does not touch training.
    for name in ("rewards.csv", "losses.csv", "evaluations.csv"):
        assert _without_wall_time(tmp_path / "r" / name) == _without_wall_time(
            tiny_runs["ppo", "a"] / name
        ), name


def test_csv_rows_write_numpy_floats_as_plain_numbers(tmp_path):
    # SB3 logs np.float64 (a float subclass that numpy 2 reprs as "np.float64(...)").
    with CsvLog(tmp_path / "x.csv", ["a", "b"]) as log:
        log.write({"a": np.float64(0.1), "b": np.float32(0.5)})
    assert (tmp_path / "x.csv").read_text() == "a,b\n0.1,0.5\n"
    assert read_csv_rows(tmp_path / "x.csv") == [{"a": "0.1", "b": "0.5"}]


# ----------------------------------------------------------------------------- backends
def test_sbx_backend_without_the_jax_extra_is_a_one_line_error(compose_cfg, monkeypatch):
    from rllab3.algorithms import sb3_config

    monkeypatch.setattr(sb3_config, "sbx_available", lambda: False)
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(["algo=sac", "algo.backend=sbx"]))
    assert err.value.key == "algo.backend"
    assert "needs the jax extra: make setup EXTRAS=jax" in str(err.value)
    assert "\n" not in str(err.value)
    assert validate(compose_cfg(["algo=sac"])).algo.backend == "sb3"  # the default


def test_report_labels_the_sbx_backend():
    from rllab3.report.runs import Group, label_groups, setting_key

    old = {"algo": {"name": "sac"}, "baseline": {"name": "none"}}  # a run from before backends
    sb3 = {"algo": {"name": "sac", "backend": "sb3"}, "baseline": {"name": "none"}}
    sbx = {"algo": {"name": "sac", "backend": "sbx"}, "baseline": {"name": "none"}}
    assert setting_key(old) == setting_key(sb3) != setting_key(sbx)
    groups = [Group(dict(setting_key(c))) for c in (sb3, sbx)]
    label_groups(groups)
    assert [g.label for g in groups] == ["SAC", "SAC (sbx)"]


def test_fixed_batch_shapes_pads_to_powers_of_two_and_returns_only_the_real_rows():
    """sbx's actor: JAX compiles once per shape, so the shrinking test batch is padded."""
    from rllab3.algorithms.sb3 import fixed_batch_shapes

    seen = []

    def act(obs):
        seen.append(len(obs))
        return obs[:, :1] * 2.0  # one action per row, from that row alone

    padded = fixed_batch_shapes(act)
    for n in (100, 64, 37, 5, 1):
        obs = np.arange(n * 4, dtype=np.float32).reshape(n, 4)
        np.testing.assert_array_equal(padded(obs), obs[:, :1] * 2.0)
    assert seen == [128, 64, 64, 8, 1]
