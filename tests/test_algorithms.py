"""A2C, DDPG, DQN and TD3 beside PPO and SAC: one YAML and one registry line each.

Tiny CLI runs of every new algorithm (the run directory, losses.csv's ``loss``), action noise
from the config, ``algo.n_envs`` (the step callbacks with several envs), and the new
algorithms' bad values refused in one line. Training equal to plain SB3 is tests/test_plain_sb3.py,
pickle-free loading tests/test_untrusted.py.
"""

from __future__ import annotations

import json
import math
import re
import sys

import numpy as np
import pandas as pd
import pytest
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv

from conftest import run_cli
from inprocess import run_config, train_run
from rllab3.algorithms.sb3 import build_model, make_train_env
from rllab3.algorithms.sb3_callbacks import reached_multiple, total_loss
from rllab3.config import ConfigError
from rllab3.registry import ALGORITHMS, validate

COMMON = ["eval.episodes=2", "progress=off"]
OFF_POLICY = ["algo.total_timesteps=300", "algo.learning_starts=100", "algo.eval_freq=150"]
TINY = {
    "td3": ["algo=td3", *OFF_POLICY, "algo.action_noise={kind:normal,sigma:0.1}"],
    "ddpg": ["algo=ddpg", *OFF_POLICY],
    "dqn": ["algo=dqn", "env=cartpole", *OFF_POLICY],
    "a2c": ["algo=a2c", "algo.total_timesteps=300", "algo.eval_freq=150", "algo.log_interval=20"],
    "a2c_discrete": [
        "algo=a2c",
        "env=cartpole",
        "algo.total_timesteps=300",
        "algo.eval_freq=150",
        "algo.log_interval=20",
    ],
}
LOSS_COLUMNS = {
    "td3": {"actor_loss", "critic_loss", "learning_rate", "n_updates"},
    "ddpg": {"actor_loss", "critic_loss", "learning_rate", "n_updates"},
    "dqn": {"learning_rate", "n_updates"},
    "a2c": {"policy_loss", "value_loss", "entropy_loss", "explained_variance", "n_updates"},
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("algos")
    for name, args in TINY.items():
        res = run_cli([*args, *COMMON, f"hydra.run.dir={name}"], root)
        assert res.returncode == 0, res.stderr
    return root


@pytest.mark.parametrize("name", list(TINY))
def test_tiny_cli_run_of_every_new_algorithm(runs, name):
    run = runs / name
    algo = name.split("_")[0]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["algo"] == algo
    assert summary["train_timesteps"] == 300 and summary["selection_evaluations"] == 2
    assert list(pd.read_csv(run / "evaluations.csv")["timesteps"]) == [150, 300]
    assert len(pd.read_csv(run / "eval.csv")) == 2
    rewards = pd.read_csv(run / "rewards.csv")
    assert len(rewards) == summary["train_episodes"] > 0

    losses = pd.read_csv(run / "losses.csv")
    assert list(losses.columns[:3]) == ["update", "timesteps", "loss"] and len(losses) >= 1
    assert LOSS_COLUMNS[algo] <= set(losses.columns)
    if algo in ("td3", "ddpg"):
        expected = losses["actor_loss"] + losses["critic_loss"]
    elif algo == "a2c":  # ent_coef 0.0, vf_coef 0.5: a2c.yaml's (SB3's defaults)
        expected = losses["policy_loss"] + 0.0 * losses["entropy_loss"] + 0.5 * losses["value_loss"]
    else:  # DQN: SB3's train/loss
        expected = losses["loss"]
    assert losses["loss"].to_numpy() == pytest.approx(expected.to_numpy())
    assert np.isfinite(losses["loss"]).all()


def test_total_loss_per_algorithm():
    coefficients = {"ent_coef": 0.01, "vf_coef": 0.5}.__getitem__
    assert total_loss({"loss": 1.5, "value_loss": 9.0}, coefficients) == 1.5  # PPO, DQN
    assert total_loss({"actor_loss": -2.0, "critic_loss": 0.5}, coefficients) == -1.5
    a2c = {"policy_loss": 1.0, "entropy_loss": -1.0, "value_loss": 4.0}
    assert total_loss(a2c, coefficients) == pytest.approx(1.0 - 0.01 + 2.0)
    assert math.isnan(total_loss({"critic_loss": 0.5}, coefficients))  # TD3: no actor update
    assert math.isnan(total_loss({"n_updates": 3}, coefficients))


# ----------------------------------------------------------------------------- action noise
@pytest.mark.parametrize(
    ("algo", "noise", "cls"),
    [
        ("td3", "{kind:normal,sigma:0.2}", NormalActionNoise),
        ("ddpg", "{kind:ornstein_uhlenbeck,sigma:0.3,theta:0.2}", OrnsteinUhlenbeckActionNoise),
        ("sac", "{kind:normal,sigma:0.05,mean:0.1}", NormalActionNoise),
    ],
)
def test_action_noise_from_the_config_reaches_the_model(algo, noise, cls):
    run = run_config([f"algo={algo}", f"algo.action_noise={noise}", "algo.buffer_size=1000"])
    model = build_model(run, make_train_env(run.env), seed=0)
    assert type(model.action_noise) is cls
    assert model.action_noise._sigma.shape == (1,)  # the action space's dimension
    assert model.action_noise._sigma[0] == run.algo.action_noise.sigma
    assert model.action_noise._mu[0] == run.algo.action_noise.mean
    if cls is OrnsteinUhlenbeckActionNoise:
        assert model.action_noise._theta == 0.2


def test_no_action_noise_by_default(compose_cfg):
    for algo in ("td3", "ddpg", "sac"):
        run = run_config([f"algo={algo}", "algo.buffer_size=1000"])
        assert run.algo.action_noise is None
        assert build_model(run, make_train_env(run.env), seed=0).action_noise is None
    assert not hasattr(run_config(["algo=ppo"]).algo, "action_noise")  # PPO takes none


# ----------------------------------------------------------------------------- n_envs
def test_reached_multiple_fires_once_per_multiple():
    # one env: exactly num_timesteps % every == 0 (the study's steps)
    assert [t for t in range(1, 31) if reached_multiple(t, 1, 10)] == [10, 20, 30]
    # four envs: the first step at or past each multiple
    assert [t for t in range(4, 41, 4) if reached_multiple(t, 4, 10)] == [12, 20, 32, 40]


def test_several_training_envs(tmp_path):
    args = [
        "algo=ppo",
        "algo.n_envs=4",
        "algo.n_steps=64",
        "algo.batch_size=64",
        "algo.total_timesteps=512",
        "algo.eval_freq=125",
        "checkpoint.every_steps=200",
        "eval.episodes=2",
    ]
    rundir, summary = train_run(args, tmp_path / "run")
    assert summary["status"] == "completed" and summary["train_timesteps"] == 512
    evaluations = pd.read_csv(rundir.file("evaluations.csv"))
    assert list(evaluations["timesteps"]) == [128, 252, 376, 500]
    pointer = json.loads((rundir.checkpoint_dir / "sb3_latest.json").read_text())
    # due at 200 and 400, each taken where it is exact: the next rollout start (256 steps:
    # 4 envs x 64) and the end of training (512); the last one is kept
    assert pointer["timesteps"] == 512
    losses = pd.read_csv(rundir.file("losses.csv"))
    assert list(losses["timesteps"]) == [256, 512]

    run = run_config(args)
    env = make_train_env(run.env, run.algo.n_envs)
    assert isinstance(env, DummyVecEnv) and env.num_envs == 4
    model = build_model(run, env, seed=7)
    assert model.n_envs == 4 and model.rollout_buffer.buffer_size == 64
    first = model.env.reset()  # SB3's seeding: env i with seed + i
    assert len({tuple(row) for row in first.tolist()}) == 4


def test_one_env_is_the_monitor_env_of_the_study():
    run = run_config(["algo=sac"])
    env = make_train_env(run.env, 1)  # the lab's Monitor env, in exact resume's pass-through
    assert type(env).__name__ == "EpisodeReplay" and type(env.env).__name__ == "Monitor"


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("overrides", "key", "message"),
    [
        (["algo=td3", "+algo.policy_dela=2"], "algo.policy_dela", "algo takes: name,"),
        (["algo=td3", "algo.policy_delay=0"], "algo.policy_delay", "a positive integer"),
        (["algo=td3", "algo.tau=1.5"], "algo.tau", "(0, 1]"),
        (["algo=td3", "env=cartpole"], "env", "needs a continuous (Box) action space"),
        (["algo=ddpg", "algo.learning_rate=0"], "algo.learning_rate", "a positive number"),
        (["algo=ddpg", "+algo.policy_delay=2"], "algo.policy_delay", "unknown key"),
        (["algo=dqn"], "env", "needs a discrete (Discrete) action space"),
        (["algo=dqn", "env=cartpole", "algo.exploration_final_eps=2"], "", "[0, 1]"),
        (["algo=dqn", "env=cartpole", "algo.batch_size=0"], "algo.batch_size", "positive"),
        (["algo=dqn", "env=cartpole", "algo.gamma=-0.1"], "algo.gamma", "[0, 1]"),
        (["algo=a2c", "algo.use_rms_prop=2"], "algo.use_rms_prop", "true or false"),
        (["algo=a2c", "algo.n_steps=abc"], "algo.n_steps", "an integer"),
        (["algo=a2c", "algo.backend=sbx"], "algo.backend", "sbx has no A2C"),
        (["algo=a2c", "baseline=constant"], "baseline", "takes no baseline"),
        (["algo=td3", "algo.action_noise={kind:pink}"], "algo.action_noise.kind", "normal"),
        (["algo=td3", "algo.action_noise={sigma:-1}"], "algo.action_noise.sigma", "non-negative"),
        (["algo=td3", "algo.action_noise={sgma:1}"], "algo.action_noise.sgma", "takes: kind,"),
        (["algo=td3", "algo.action_noise=3"], "algo.action_noise", "a mapping of kind"),
        (["algo=ppo", "algo.n_envs=0"], "algo.n_envs", "a positive integer"),
        (["algo=td3", "algo.n_steps=0"], "algo.n_steps", "a positive integer"),
    ],
)
def test_bad_values_of_the_new_algorithms_are_one_line_errors(compose_cfg, overrides, key, message):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(overrides))
    assert err.value.key == (key or overrides[-1].split("=")[0]), str(err.value)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_cli_refuses_the_new_algorithms_bad_values_before_any_run_directory(cli, tmp_path):
    for args in (["algo=td3", "algo.policy_delay=0"], ["algo=dqn"], ["algo=a2c", "+algo.foo=1"]):
        res = cli(*args, "hydra.run.dir=run")
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("rllab3: error: "), res.stderr
        assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("algo", "overrides"),
    [
        (
            "td3",
            ["algo.policy_delay=3", "algo.target_policy_noise=0.1", "algo.train_freq=[1,episode]"],
        ),
        ("td3", ["~algo.policy_kwargs.net_arch", "+algo.policy_kwargs.net_arch={pi:[32],qf:[64]}"]),
        ("ddpg", ["algo.action_noise={kind:ornstein_uhlenbeck,sigma:0.2,dt:0.05}"]),
        ("dqn", ["env=cartpole", "algo.target_update_interval=500", "algo.max_grad_norm=inf"]),
        ("dqn", ["env=cartpole", "algo.policy_kwargs.net_arch=[32]", "algo.n_envs=2"]),
        ("a2c", ["env=cartpole", "algo.use_rms_prop=false", "algo.normalize_advantage=true"]),
        ("a2c", ["~algo.policy_kwargs.net_arch", "+algo.policy_kwargs.net_arch={pi:[8],vf:[16]}"]),
        ("sac", ["algo.action_noise={kind:normal,sigma:0.1}", "algo.n_envs=2"]),
    ],
)
def test_any_argument_of_the_new_algorithms_can_be_set(compose_cfg, algo, overrides):
    run = validate(compose_cfg([f"algo={algo}", *overrides]))
    assert run.algo.name == algo


def test_every_sb3_algorithm_is_one_yaml_and_one_registry_line(compose_cfg):
    sb3 = [name for name, entry in ALGORITHMS.items() if entry.learner.endswith("sb3:SB3Learner")]
    contrib = {"ars", "crossq", "maskable_ppo", "qrdqn", "recurrent_ppo", "tqc", "trpo"}
    assert set(sb3) - contrib == {"ppo", "sac", "a2c", "ddpg", "dqn", "td3"}  # + test_contrib.py
    sb3 = [name for name in sb3 if name not in contrib]
    for name in sb3:
        env = [] if ALGORITHMS[name].continuous_actions else ["env=cartpole"]
        run = validate(compose_cfg([f"algo={name}", *env]))
        assert type(run.algo).__name__ == f"{name.upper()}Config"
        assert type(run.algo).spec.sb3 == f"stable_baselines3.{name.upper()}"
    assert ALGORITHMS["dqn"].discrete_actions and not ALGORITHMS["dqn"].continuous_actions
    assert not ALGORITHMS["td3"].discrete_actions and not ALGORITHMS["ddpg"].discrete_actions


VALIDATE_REINFORCE = """
import sys
from hydra import compose, initialize_config_dir
from rllab3.launch.compose import conf_dir
from rllab3.registry import validate
with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="t"):
    validate(compose("config"))
print("stable_baselines3" in sys.modules)
"""


def test_validating_reinforce_does_not_import_sb3():
    import subprocess

    res = subprocess.run(
        [sys.executable, "-c", VALIDATE_REINFORCE], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"


def test_report_has_a_section_per_env_and_algorithm(runs, tmp_path):
    from rllab3.report.build import build_report

    out = tmp_path / "report"
    report = build_report([runs], out, progress=False, figures=False)
    names = {t.name for t in report.tables}
    # Runs outside the lab's study: per env (never sharing a table), a test-return table and a
    # hyperparameter table per algorithm, then every method of the env compared.
    discrete, continuous = "CartPole-v1", "ContinuousCartPole-v0"
    want = {("a2c", discrete), ("dqn", discrete), ("a2c", continuous), ("ddpg", continuous)}
    want |= {("td3", continuous)}
    assert names == {f"{kind}_{env}_{algo}" for algo, env in want for kind in _KINDS} | {
        f"comparisons_{env}" for env in (discrete, continuous)
    }
    assert not any(n.startswith("table") for n in names)  # none of the lab's tables
    by_name = {t.name: t for t in report.tables}
    a2c = pd.read_csv(out / f"hyperparameters_{discrete}_a2c.csv", dtype=str, keep_default_na=False)
    a2c = a2c.set_index("key")
    assert len([c for c in a2c.columns if c.startswith("A2C")]) == 1
    assert a2c.loc["use_rms_prop", "hyperparameter"] == "RMSprop"
    td3 = f"hyperparameters_{continuous}_td3"
    frame = pd.read_csv(out / f"{td3}.csv", dtype=str, keep_default_na=False).set_index("key")
    assert "report" not in frame.columns and "Report" not in by_name[td3].header
    assert frame.loc["action_noise.kind", "TD3"] == "normal"
    assert frame.loc["action_noise.sigma", "TD3"] == "0.1"
    assert frame.loc["policy_delay", "TD3"] == "2"
    assert "$\\sigma$" in (out / f"{td3}.tex").read_text()
    results = pd.read_csv(out / f"results_{continuous}_td3.csv")
    assert results["algo"].tolist() == ["td3"] and results["seeds"].tolist() == [1]
    md = report.report_md.read_text()
    assert "### TD3 on ContinuousCartPole-v0" in md
    assert re.search(r"\blab\b", md, re.IGNORECASE) is None  # none of the lab's wording


_KINDS = ("results", "hyperparameters")


@pytest.mark.parametrize("algo", ["a2c", "ddpg", "dqn", "td3"])
def test_the_new_yamls_write_out_sb3s_defaults(compose_cfg, algo):
    import inspect

    import stable_baselines3
    from omegaconf import OmegaConf

    from rllab3.algorithms.sb3_config import NOT_FROM_CONFIG

    cls = getattr(stable_baselines3, algo.upper())
    written = OmegaConf.to_container(compose_cfg([f"algo={algo}"]).algo)
    for name, param in inspect.signature(cls.__init__).parameters.items():
        if name in NOT_FROM_CONFIG or name == "policy_kwargs":
            continue
        default = {} if name.endswith("_kwargs") and param.default is None else param.default
        assert written[name] == default, (algo, name)
    log_interval = inspect.signature(cls.learn).parameters["log_interval"].default
    assert written["log_interval"] == log_interval and written["n_envs"] == 1


def test_runs_from_before_the_new_keys_group_with_new_ones():
    from rllab3.report.runs import setting_key

    base = {"baseline": {"name": "none"}}
    old_ppo = {"algo": {"name": "ppo", "gamma": 0.99}, **base}
    new_ppo = {"algo": {"name": "ppo", "gamma": 0.99, "backend": "sb3", "n_envs": 1}, **base}
    assert setting_key(old_ppo) == setting_key(new_ppo)
    old_sac = {"algo": {"name": "sac", "backend": "sb3"}, **base}
    new_sac = {"algo": {"name": "sac", "backend": "sb3", "n_envs": 1, "action_noise": None}}
    assert setting_key(old_sac) == setting_key({**new_sac, **base})
    noisy = {"algo": {**new_sac["algo"], "action_noise": {"kind": "normal", "sigma": 0.1}}}
    assert setting_key({**noisy, **base}) != setting_key(old_sac)
