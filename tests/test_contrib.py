"""sb3-contrib's seven algorithms behind ``algo=``: one short YAML and one registry line each.

The YAMLs write only rllab3's keys and what differs from each class's defaults (the rest is
composed from the constructor), the wrong action space or an env without action masks is one
line, RecurrentPPO's LSTM state and MaskablePPO's masks reach every evaluation exactly as in
SB3's / sb3-contrib's own ``evaluate_policy``, the zips load without pickles, and ARS stops on
request. The slow part: one module fixture runs each algorithm through the CLI, then resumes a
copy of each from its checkpoint; the tests over it check the run directory, ``losses.csv``'s
``loss``, ``python -m rllab3.evaluate`` and ``python -m rllab3.report``.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest
import sb3_contrib
from omegaconf import OmegaConf
from sb3_contrib.common.maskable.evaluation import evaluate_policy as maskable_evaluate_policy
from stable_baselines3.common.evaluation import evaluate_policy as sb3_evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from conftest import run_cli
from inprocess import one_thread, run_config, train_run
from rllab3.algorithms import sb3_io
from rllab3.algorithms.sb3 import build_model, deterministic_actor, load_model, make_train_env
from rllab3.algorithms.sb3_callbacks import total_loss
from rllab3.algorithms.sb3_config import NOT_FROM_CONFIG, RLLAB3_KEYS, algo_class
from rllab3.config import ConfigError
from rllab3.envs import make_env
from rllab3.evaluate import main as evaluate_main
from rllab3.evaluation import evaluate_policy
from rllab3.launch.compose import conf_dir
from rllab3.registry import ALGORITHMS, load_run_config, validate
from test_untrusted import poison_zip

CLASSES = {
    "ars": "ARS",
    "crossq": "CrossQ",
    "maskable_ppo": "MaskablePPO",
    "qrdqn": "QRDQN",
    "recurrent_ppo": "RecurrentPPO",
    "tqc": "TQC",
    "trpo": "TRPO",
}
# rllab3's keys, which every SB3 algorithm's YAML writes (the backend aside: sb3 only here).
RLLAB3_WRITTEN = set(RLLAB3_KEYS) - {"backend"}
# Tiny settings: small networks, a few hundred steps (MaskedChoice-v0: 20-step episodes).
OFF_POLICY = ["algo.learning_starts=100", "algo.batch_size=16", "algo.buffer_size=1000"]
ON_POLICY = ["algo.n_steps=64", "algo.batch_size=32"]
TINY = {
    "ars": ["env=masked_choice", "algo.n_delta=2"],
    "crossq": [*OFF_POLICY, "+algo.policy_kwargs={net_arch:[32,32]}"],
    "maskable_ppo": [
        "env=masked_choice",
        *ON_POLICY,
        "algo.n_epochs=2",
        "+algo.policy_kwargs={net_arch:[32]}",
    ],
    "qrdqn": [
        "env=masked_choice",
        *OFF_POLICY,
        "+algo.policy_kwargs={net_arch:[32],n_quantiles:10}",
    ],
    "recurrent_ppo": [
        "env=cartpole",
        *ON_POLICY,
        "algo.n_epochs=2",
        "+algo.policy_kwargs={lstm_hidden_size:16,net_arch:[16]}",
    ],
    "tqc": [*OFF_POLICY, "+algo.policy_kwargs={net_arch:[32,32],n_quantiles:5,n_critics:2}"],
    "trpo": [*ON_POLICY, "algo.n_critic_updates=2", "+algo.policy_kwargs={net_arch:[32]}"],
}
BUDGET = {name: 256 if "algo.n_steps=64" in args else 300 for name, args in TINY.items()}


@pytest.fixture(autouse=True)
def _torch_on_one_thread():
    with one_thread():  # as the CLI runs (threads: 1); two threads on two busy cores crawl
        yield


def _cls(name: str) -> type:
    return getattr(sb3_contrib, CLASSES[name])


# ----------------------------------------------------------------------------- the YAMLs
@pytest.mark.parametrize("name", CLASSES)
def test_each_yaml_writes_only_what_differs_from_the_class_defaults(name):
    path = conf_dir() / "algo" / f"{name}.yaml"
    text = path.read_text()
    written = OmegaConf.to_container(OmegaConf.load(path))
    defaults = written.pop("defaults")
    assert defaults[0] == {"/sb3_defaults@_here_": name}  # the rest: the class's defaults
    assert set(written) >= RLLAB3_WRITTEN and written["name"] == name
    params = inspect.signature(_cls(name).__init__).parameters
    for key, value in written.items():
        if key in RLLAB3_WRITTEN:
            continue
        assert key in params and key not in NOT_FROM_CONFIG, (name, key)
        assert value != params[key].default, (name, key, "repeats the class's default")
    assert written["policy"] in _cls(name).policy_aliases
    assert "# losses.csv `loss`: " in text and len(written) < 12


@pytest.mark.parametrize("name", CLASSES)
def test_every_constructor_argument_is_composed_at_the_class_default(compose_cfg, name):
    env = [a for a in TINY[name] if a.startswith("env=")]
    cfg = compose_cfg([f"algo={name}", *env])
    algo, run = cfg.algo, validate(cfg)
    assert type(run.algo).spec.sb3 == f"sb3_contrib.{CLASSES[name]}"
    params = inspect.signature(_cls(name).__init__).parameters
    for key, param in params.items():
        if key in NOT_FROM_CONFIG or key == "policy_kwargs" or not hasattr(run.algo, key):
            continue
        default = {} if key.endswith("_kwargs") and param.default is None else param.default
        assert algo[key] == default == getattr(run.algo, key), (name, key)


def test_any_argument_is_set_without_a_plus(compose_cfg):
    run = validate(compose_cfg(["algo=trpo", "algo.gamma=0.9", "algo.cg_damping=0.001"]))
    assert (run.algo.gamma, run.algo.cg_damping) == (0.9, 0.001)
    run = validate(compose_cfg(["algo=tqc", "algo.top_quantiles_to_drop_per_net=5"]))
    assert run.algo.top_quantiles_to_drop_per_net == 5


def test_the_registry_has_every_sb3_contrib_algorithm():
    sb3_contrib_names = {n for n, a in ALGORITHMS.items() if a.learner.endswith("sb3:SB3Learner")}
    assert set(CLASSES) <= sb3_contrib_names
    assert set(sb3_contrib.__all__) == set(CLASSES.values())  # sb3-contrib 2.9's seven
    box_only = {n for n in CLASSES if not ALGORITHMS[n].discrete_actions}
    discrete_only = {n for n in CLASSES if not ALGORITHMS[n].continuous_actions}
    assert box_only == {"crossq", "tqc"} and discrete_only == {"maskable_ppo", "qrdqn"}


# ----------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    ("overrides", "key", "message"),
    [
        (["algo=qrdqn"], "env", "algo=qrdqn needs a discrete (Discrete) action space"),
        (["algo=maskable_ppo"], "env", "algo=maskable_ppo needs a discrete (Discrete)"),
        (["algo=tqc", "env=cartpole"], "env", "algo=tqc needs a continuous (Box) action space"),
        (["algo=crossq", "env=cartpole"], "env", "algo=crossq needs a continuous (Box)"),
        (["algo=maskable_ppo", "env=cartpole"], "env", "needs an env with action_masks()"),
        (["algo=tqc", "algo.backend=sbx"], "algo.backend", "algo=tqc runs only sb3"),
        (["algo=ars", "algo.n_delta=0"], "algo.n_delta", "a positive integer"),
        (["algo=ars", "algo.policy=CnnPolicy"], "algo.policy", "MlpPolicy, LinearPolicy"),
        (["algo=trpo", "algo.line_search_shrinking_factor=1"], "", "(0, 1)"),
        (["algo=recurrent_ppo", "algo.policy=MlpPolicy"], "algo.policy", "MlpLstmPolicy"),
        (["algo=qrdqn", "env=cartpole", "+algo.n_quantiles=5"], "algo.n_quantiles", "takes:"),
        (["algo=recurrent_ppo", "env.frame_stack=2"], "env", "runs on the env without wrappers"),
        (
            ["algo=maskable_ppo", "env=masked_choice", "env.normalize.obs=true"],
            "env",
            "algo=maskable_ppo runs on the env without wrappers",
        ),
    ],
)
def test_what_an_sb3_contrib_algorithm_cannot_run_is_one_line(compose_cfg, overrides, key, message):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(overrides))
    assert err.value.key == (key or overrides[-1].split("=")[0]), str(err.value)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_cli_refuses_an_env_without_action_masks_before_writing(cli, tmp_path):
    res = cli("algo=maskable_ppo", "env=cartpole", "hydra.run.dir=run")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rllab3: error: env: algo=maskable_ppo needs")
    assert "env=masked_choice" in lines[0] and not (tmp_path / "run").exists()


# ----------------------------------------------------------------------------- evaluation
def _vec_env(env_cfg, seed: int) -> DummyVecEnv:
    """SB3's evaluation env of ``env_cfg``, seeded as rllab3 seeds its test env."""
    env = DummyVecEnv([lambda: Monitor(make_env(env_cfg))])
    env.seed(seed)
    return env


def test_recurrent_ppo_evaluation_carries_the_lstm_state_as_sb3_does():
    # The lab's CartPole: its batched test would call the actor on a shrinking batch, statelessly.
    run = run_config(
        ["algo=recurrent_ppo", *ON_POLICY, "+algo.policy_kwargs={lstm_hidden_size:16}"]
    )
    model = build_model(run, make_train_env(run.env), seed=0)
    model.learn(64)
    for seed in (3, 4):
        ours, _ = evaluate_policy(deterministic_actor(model), run.env, 5, seed=seed)
        sb3s, _ = sb3_evaluate_policy(
            model, _vec_env(run.env, seed), 5, deterministic=True, return_episode_rewards=True
        )
        assert list(ours) == sb3s
        stateless, _ = evaluate_policy(
            lambda obs: model.predict(obs, deterministic=True)[0], run.env, 5, seed=seed
        )
        assert list(stateless) != sb3s  # the state matters: this comparison can fail


def test_maskable_ppo_evaluation_passes_the_masks_as_sb3_contrib_does():
    run = run_config(["algo=maskable_ppo", "env=masked_choice", *ON_POLICY])
    model = build_model(run, make_train_env(run.env), seed=0)  # untrained: it needs the masks
    for seed in (3, 4):
        ours, _ = evaluate_policy(deterministic_actor(model), run.env, 5, seed=seed)
        theirs, _ = maskable_evaluate_policy(
            model, _vec_env(run.env, seed), 5, deterministic=True, return_episode_rewards=True
        )
        assert list(ours) == theirs and min(ours) >= 0  # a masked action costs a point
        unmasked, _ = evaluate_policy(
            lambda obs: model.predict(obs, deterministic=True)[0], run.env, 5, seed=seed
        )
        assert min(unmasked) < 0


# ----------------------------------------------------------------------------- untrusted zips
@pytest.mark.parametrize("name", CLASSES)
def test_safe_load_equals_plain_load(tmp_path, name):
    # Off-policy: 16 random steps, then gradient steps (their optimisers' states are saved too).
    tiny = [a.replace("=100", "=16") if "learning_starts" in a else a for a in TINY[name]]
    run = run_config([f"algo={name}", *tiny])
    model = build_model(run, make_train_env(run.env), seed=0)
    model.learn(64)
    path = tmp_path / "model.zip"
    sb3_io.save_model(model, path)
    plain = algo_class(run.algo).load(path, device="cpu")
    safe = load_model(run, path)
    obs = np.stack([make_env(run.env).reset(seed=s)[0] for s in range(6)])
    assert np.array_equal(
        plain.predict(obs, deterministic=True)[0], safe.predict(obs, deterministic=True)[0]
    )
    for key, tensor in plain.get_parameters()["policy"].items():
        assert np.array_equal(tensor.numpy(), safe.get_parameters()["policy"][key].numpy()), key
    assert sorted(vars(safe)) == sorted(vars(plain))
    if name == "ars":  # its weight vector: from the loaded parameters, not the pickle
        assert {"weights", "delta_std_schedule"} <= set(sb3_io.serialised_keys(path))
        assert np.array_equal(safe.weights.numpy(), plain.weights.numpy())
        assert safe.delta_std_schedule(1.0) == plain.delta_std_schedule(1.0) == 0.05


def test_poisoned_ars_entries_are_rebuilt_never_run(tmp_path):
    run = run_config(["algo=ars", *TINY["ars"]])
    model = build_model(run, make_train_env(run.env), seed=0)
    model.learn(100)
    path, marker = tmp_path / "model.zip", tmp_path / "ran"
    sb3_io.save_model(model, path)
    for key in ("weights", "delta_std_schedule"):
        poison_zip(path, key, marker)
    safe = load_model(run, path)
    assert not marker.exists() and safe.delta_std_schedule(0.5) == 0.05
    assert np.array_equal(safe.weights.numpy(), model.weights.numpy())


# ----------------------------------------------------------------------------- losses, ARS
def test_total_loss_of_trpo_and_ars():
    coefficients = {"ent_coef": 0.0, "vf_coef": 0.5}.__getitem__
    trpo = {"policy_objective": 0.25, "value_loss": 4.0, "kl_divergence_loss": 0.01}
    assert total_loss(trpo, coefficients) == pytest.approx(3.75)
    assert total_loss({"candidate_return": 12.5, "step_size": 0.1}, coefficients) == -12.5
    assert total_loss({"loss": 2.0, "n_updates": 3}, coefficients) == 2.0  # QR-DQN, the PPOs
    assert total_loss({"actor_loss": -1.0, "critic_loss": 0.5}, coefficients) == -0.5  # TQC


def test_ars_stops_on_request_and_resumes(tmp_path):
    args = ["algo=ars", *TINY["ars"], "algo.total_timesteps=400", "algo.eval_freq=200"]
    polls = []

    def stop_after_250_polls() -> bool:
        polls.append(1)
        return len(polls) > 250

    rundir, summary = train_run(args, tmp_path / "run", stop_requested=stop_after_250_polls)
    assert summary["status"] == "interrupted"  # ARS ignores a callback's False: raised instead
    pointer = json.loads((rundir.checkpoint_dir / "sb3_latest.json").read_text())
    assert 0 < pointer["timesteps"] < 400
    rundir, summary = train_run(args, tmp_path / "run", resume=True)
    assert summary["status"] == "completed" and summary["train_timesteps"] >= 400


# ----------------------------------------------------------------------------- the CLI (slow)
REFERENCE_EVALUATION = {
    "maskable_ppo": maskable_evaluate_policy,
    "recurrent_ppo": sb3_evaluate_policy,
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each algorithm through the CLI (two at a time), then a copy of each resumed from its
    checkpoint at step 200: ``runs/<name>`` and ``resumed/<name>``."""
    root = tmp_path_factory.mktemp("contrib")
    (root / "runs").mkdir()

    def train(name: str):
        args = [f"algo={name}", *TINY[name], f"algo.total_timesteps={BUDGET[name]}"]
        common = ["algo.eval_freq=128", "checkpoint.every_steps=200", "eval.episodes=3"]
        return run_cli([*args, *common, "progress=off", f"hydra.run.dir=runs/{name}"], root)

    def resume(name: str):
        copy = root / "resumed" / name
        shutil.copytree(root / "runs" / name, copy)
        (copy / "summary.json").write_text(json.dumps({"status": "interrupted"}))
        return run_cli(["resume=true", f"hydra.run.dir={copy}", "progress=off"], root)

    with ThreadPoolExecutor(max_workers=2) as pool:
        for step in (train, resume):
            for res in pool.map(step, CLASSES):
                assert res.returncode == 0, res.stderr
    return root


@pytest.mark.parametrize("name", CLASSES)
def test_tiny_cli_run_of_each_algorithm(runs, name):
    run = runs / "runs" / name
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["algo"] == name
    assert summary["train_timesteps"] >= BUDGET[name] and summary["selection_evaluations"] == 2
    assert len(pd.read_csv(run / "eval.csv")) == 3
    rewards = pd.read_csv(run / "rewards.csv")
    assert len(rewards) == summary["train_episodes"] > 0
    assert rewards["timesteps"].is_monotonic_increasing

    losses = pd.read_csv(run / "losses.csv")
    assert list(losses.columns[:3]) == ["update", "timesteps", "loss"] and len(losses) >= 2
    loss = losses["loss"]
    if name in ("tqc", "crossq"):
        expected = losses["actor_loss"] + losses["critic_loss"]
    elif name == "trpo":
        expected = losses["value_loss"] - losses["policy_objective"]
    elif name == "ars":
        expected = -losses["candidate_return"]
        assert {"step_size", "delta_std", "iterations"} <= set(losses.columns)
        assert list(losses["iterations"]) == list(range(len(losses)))  # a row per update
    else:  # QR-DQN, MaskablePPO, RecurrentPPO: sb3-contrib's train/loss
        expected = loss
    assert loss.to_numpy() == pytest.approx(expected.to_numpy(), nan_ok=True)
    assert np.isfinite(loss).all() or name == "crossq"  # CrossQ: a dump without actor update
    assert np.isfinite(loss).sum() >= 1


@pytest.mark.parametrize("name", CLASSES)
def test_evaluate_reproduces_the_runs_test(runs, name):
    run = runs / "runs" / name
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert evaluate_main([str(run)]) == 0  # without --trust: the pickle-free load
    returns = pd.read_csv(run / "eval.csv")["return"]
    assert f"return {returns.mean():.2f} +- " in out.getvalue()
    if name in REFERENCE_EVALUATION:  # the test phase is sb3-contrib's / SB3's own evaluation
        config = load_run_config(run)
        model = _cls(name).load(run / "best_model.zip", device="cpu")  # the trusted loader
        env = _vec_env(config.env, config.seed + config.eval.seed)
        theirs, _ = REFERENCE_EVALUATION[name](
            model, env, len(returns), deterministic=True, return_episode_rewards=True
        )
        assert list(returns) == theirs


@pytest.mark.parametrize("name", CLASSES)
def test_resume_continues_from_the_checkpoint(runs, name):
    first, resumed = runs / "runs" / name, runs / "resumed" / name
    summary = json.loads((resumed / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["train_timesteps"] >= BUDGET[name]
    pointer = json.loads((first / "checkpoints" / "sb3_latest.json").read_text())
    # at the first rollout start from step 200 (checkpoint.every_steps), where it is exact:
    # the on-policy ones' rollouts are 64 steps (their last ends at 256)
    assert pointer["timesteps"] == (256 if "algo.n_steps=64" in TINY[name] else 200)
    state = pointer["state"]
    for csv, rows in (("rewards.csv", state["episodes"]), ("losses.csv", state["loss_rows"])):
        before = pd.read_csv(first / csv).drop(columns="wall_time_s", errors="ignore")
        after = pd.read_csv(resumed / csv).drop(columns="wall_time_s", errors="ignore")
        # Kept up to the checkpoint (a later row may hold a float where the first had an int).
        pd.testing.assert_frame_equal(before[:rows], after[:rows], check_dtype=False)
    assert len(pd.read_csv(resumed / "eval.csv")) == 3


def test_report_over_the_runs(runs, tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "rllab3.report", str(runs / "runs"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "report.md").read_text()
    for label in ("ARS", "CrossQ", "MaskablePPO", "QR-DQN", "RecurrentPPO", "TQC", "TRPO"):
        assert f"| {label} |" in text, label
    for env_id in ("MaskedChoice-v0", "CartPole-v1", "ContinuousCartPole-v0"):
        # the report of any experiment: a results table per env and algorithm
        tables = list(tmp_path.glob(f"results_{env_id}_*.csv"))
        algos = {a for t in tables for a in pd.read_csv(t)["algo"]}
        assert tables and algos <= set(CLASSES), (env_id, algos)
