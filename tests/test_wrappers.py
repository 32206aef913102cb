"""Wrappers from config (issue #30, item 3): ``env.wrappers`` (gymnasium wrappers, allow-listed),
``env.normalize`` (SB3's VecNormalize, its statistics saved pickle-free beside each model and
used by the test, ``evaluate``, model selection and resume), ``env.frame_stack``
(VecFrameStack), the Atari preset, and the refusals: one line, exit 2, nothing written.

One module-scoped PPO run with every kind of wrapper (512 steps of Pendulum) serves the
statistics tests; the rest compose, validate and build envs without training.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from gymnasium.wrappers import ClipAction, TimeAwareObservation
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

from conftest import run_cli
from inprocess import one_thread, run_config, train_run
from rllab3 import rundir as rd
from rllab3.algorithms.reinforce import load_policy
from rllab3.algorithms.reinforce_compiled import Lockstep
from rllab3.algorithms.sb3 import build_model, deterministic_actor, load_actor, make_train_env
from rllab3.algorithms.sb3_callbacks import SELECTION_SEED
from rllab3.algorithms.sb3_envs import frozen_observation
from rllab3.config import ConfigError, to_container, with_added_keys
from rllab3.envs import is_bare_lab_cartpole, make_env
from rllab3.envs.replay import EpisodeReplay
from rllab3.evaluate import main as evaluate_main
from rllab3.evaluation import evaluate_policy, first_observation, make_test_vec_env
from rllab3.launch import plan
from rllab3.launch.preflight import prevalidate
from rllab3.registry import ALGORITHMS, load_run_config
from rllab3.runner import Runner

TIME_AWARE = "env.wrappers=[{name: TimeAwareObservation, kwargs: {flatten: true}}]"
TINY_PPO = [
    "algo=ppo",
    "env=pendulum",
    "algo.n_steps=64",
    "algo.batch_size=32",
    "algo.n_epochs=1",
    "algo.total_timesteps=512",
    "algo.eval_freq=128",
    "algo.eval_episodes=2",
    "eval.episodes=3",
    "checkpoint.every_steps=256",
]
EVERY_WRAPPER = [
    *TINY_PPO,
    "env.normalize.obs=true",
    "env.normalize.reward=true",
    "env.frame_stack=2",
    TIME_AWARE,
]
VECNORMALIZE_EPS = 1e-4  # SB3's RunningMeanStd starts its count at epsilon=1e-4
ALE = importlib.util.find_spec("ale_py") is not None


def _stats(path: Path) -> dict:
    return json.loads(path.read_text())


def _vec_normalize(venv):
    while not isinstance(venv, VecNormalize):
        venv = venv.venv
    return venv


def _same_bits(vec_normalize: VecNormalize, stats: dict) -> bool:
    """The running statistics of ``vec_normalize`` are those of ``stats``, bit for bit."""
    return all(
        np.asarray(stats[name][part], np.float64).tobytes()
        == np.asarray(getattr(getattr(vec_normalize, name), part), np.float64).tobytes()
        for name in ("obs_rms", "ret_rms")
        for part in ("mean", "var", "count")
    )


# ----------------------------------------------------------------------------- env.wrappers
def test_a_gymnasium_wrapper_gets_its_kwargs_in_order_above_the_monitor():
    run = run_config(
        [
            "env=pendulum",
            "env.wrappers=[{name: TimeAwareObservation, kwargs: {flatten: true, "
            "normalize_time: true}}, {name: gymnasium.wrappers.ClipAction}]",
        ]
    )
    env = make_env(run.env)
    assert type(env) is ClipAction and type(env.env) is TimeAwareObservation
    assert env.env.normalize_time is True and env.observation_space.shape == (4,)
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.zeros(1, np.float32))
    assert obs[-1] == pytest.approx(1 / 200)  # the time, normalised by Pendulum's 200 steps
    # SB3's Monitor records the env's own episodes beneath the wrappers (as rl-zoo puts it)
    for train_env in (make_train_env(run.env), make_train_env(run.env, 2).envs[1]):
        assert type(train_env) is EpisodeReplay  # outside everything: exact resume's replay
        assert type(train_env.env) is ClipAction and type(train_env.env.env.env) is Monitor
    # the lab's CartPole with a wrapper leaves its fast paths: its episodes go through the env
    lab = run_config(["env.wrappers=[{name: ClipAction}]"])
    assert not is_bare_lab_cartpole(lab.env) and not Lockstep(lab).lab
    assert type(make_env(lab.env)) is ClipAction


def test_reinforce_trains_and_reevaluates_through_a_wrapper(tmp_path):
    rundir, summary = train_run(
        ["env=pendulum", TIME_AWARE, "algo.episodes=2", "algo.update=autograd", "eval.episodes=2"],
        tmp_path / "run",
    )
    assert summary["status"] == "completed"
    assert load_policy(rundir.model_path("best", ".pt")).obs_dim == 4  # the wrapped observations
    original = rundir.file(rd.EVAL).read_bytes()
    rundir.file(rd.EVAL).unlink()
    assert evaluate_main([str(rundir.path), "--write"]) == 0
    assert rundir.file(rd.EVAL).read_bytes() == original


# ----------------------------------------------------------------------------- env.frame_stack
def test_frame_stack_stacks_along_the_last_axis_in_training_and_in_the_test():
    run = run_config([*TINY_PPO, "env.frame_stack=3"])
    venv = make_train_env(run.env, 2)
    assert isinstance(venv, VecFrameStack) and venv.observation_space.shape == (9,)
    venv.seed(0)
    first = venv.reset()
    assert first.shape == (2, 9) and not first[:, :6].any()  # zeros before the first frame
    model = build_model(run, venv, seed=0)
    assert model.observation_space.shape == (9,)
    act = deterministic_actor(model, frozen_observation(model, run.env))
    obs = first_observation(act, run.env)
    plain, _ = make_env(run.env).reset(seed=0)
    assert obs.shape == (1, 9) and not obs[0, :6].any() and (obs[0, 6:] == plain).all()
    returns, lengths = evaluate_policy(act, run.env, 1, seed=0)
    assert lengths.tolist() == [200] and returns[0] < 0


# ----------------------------------------------------------------------------- env.normalize
@pytest.fixture(scope="module")
def normalized_run(tmp_path_factory):
    """One PPO run with every wrapper kind; its learner kept (the training env's statistics)."""
    run = run_config(EVERY_WRAPPER)
    rundir = rd.RunDir(tmp_path_factory.mktemp("normalized") / "run")
    rundir.ensure_writable()
    rundir.write_start(to_container(run), ["pytest", *EVERY_WRAPPER])
    learner = ALGORITHMS["ppo"].make_learner(run)
    with one_thread():
        summary = Runner(run, rundir, learner).train()
    rundir.write_summary(summary)
    assert summary["status"] == "completed"
    return run, rundir, learner, summary


def test_statistics_are_saved_beside_each_model_as_the_training_env_had_them(normalized_run):
    _, rundir, learner, summary = normalized_run
    final = _stats(rundir.file("final_model.vecnormalize.json"))
    assert _same_bits(learner.model.get_vec_normalize_env(), final)
    assert (final["norm_obs"], final["norm_reward"], final["gamma"]) == (True, True, 0.99)
    assert (final["clip_obs"], final["clip_reward"], final["epsilon"]) == (10.0, 10.0, 1e-8)
    # one observation per step and one at the first reset: counted when it was saved
    assert final["obs_rms"]["count"] == pytest.approx(512 + 1 + VECNORMALIZE_EPS)
    best = _stats(rundir.file("best_model.vecnormalize.json"))
    assert best["obs_rms"]["count"] == pytest.approx(
        summary["best_timesteps"] + 1 + VECNORMALIZE_EPS
    )
    folder = next(rundir.checkpoint_dir.glob("sb3_*"))
    assert (folder / "model.vecnormalize.json").is_file()
    assert (folder / "best_model.vecnormalize.json").read_bytes() == (
        rundir.file("best_model.vecnormalize.json").read_bytes()
    )


def test_evaluate_reloads_the_statistics_bit_for_bit(normalized_run, tmp_path, capsys):
    run, rundir, _, summary = normalized_run
    copy = Path(shutil.copytree(rundir.path, tmp_path / "run"))
    original = (copy / rd.EVAL).read_bytes()
    (copy / rd.EVAL).unlink()
    assert evaluate_main([str(copy), "--write"]) == 0  # the run's own test, re-run
    assert (copy / rd.EVAL).read_bytes() == original
    assert evaluate_main([str(copy), "--model", "final"]) == 0
    final = summary["eval_by_model"]["final"]["return_mean"]
    assert f"return {final:.2f} +-" in capsys.readouterr().out
    # the test's VecNormalize: frozen, rewards as the env gives them, the saved arrays exactly
    for which in ("best", "final"):
        act = load_actor(load_run_config(copy), rd.RunDir(copy), which)
        vec_normalize = _vec_normalize(make_test_vec_env(act, run.env))
        assert not vec_normalize.training and not vec_normalize.norm_reward
        assert _same_bits(vec_normalize, _stats(copy / f"{which}_model.vecnormalize.json"))


def test_model_selection_evaluates_with_the_training_statistics_frozen(normalized_run):
    run, rundir, _, _ = normalized_run
    rows = pd.read_csv(rundir.file(rd.EVALUATIONS))
    k = int(rows.index[rows["best"] == 1][-1])  # the evaluation that saved best_model.zip
    act = load_actor(run, rundir, "best")
    seed = run.seed + SELECTION_SEED + k
    returns, _ = evaluate_policy(act, run.env, run.algo.eval_episodes, seed=seed)
    assert float(np.mean(returns)) == rows.loc[k, "return_mean"]


def test_missing_statistics_are_one_line(normalized_run, tmp_path, capsys):
    _, rundir, _, _ = normalized_run
    copy = Path(shutil.copytree(rundir.path, tmp_path / "run"))
    (copy / "best_model.vecnormalize.json").unlink()
    assert evaluate_main([str(copy)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "best_model.vecnormalize.json: missing" in err


def test_resume_restores_the_statistics_exactly(normalized_run, tmp_path):
    run, rundir, _, _ = normalized_run
    copy = rd.RunDir(shutil.copytree(rundir.path, tmp_path / "copy"))
    learner = ALGORITHMS["ppo"].make_learner(run)
    learner.restore(SimpleNamespace(rundir=copy))
    folder = next(copy.checkpoint_dir.glob("sb3_*"))
    restored = learner.model.get_vec_normalize_env()
    assert restored is _vec_normalize(learner.env)  # the env that goes on training
    assert _same_bits(restored, _stats(folder / "model.vecnormalize.json"))
    # an interrupted run, resumed: its statistics count every observation of both parts
    path = tmp_path / "resumed"
    pointer = path / rd.CHECKPOINTS / rd.SB3_CHECKPOINT_POINTER
    _, summary = train_run(EVERY_WRAPPER, path, stop_requested=pointer.exists)
    assert summary["status"] == "interrupted" and summary["train_timesteps"] < 512
    _, summary = train_run(EVERY_WRAPPER, path, resume=True)
    assert summary["status"] == "completed"
    final = _stats(path / "final_model.vecnormalize.json")  # + the resumed env's first reset
    expected = summary["train_timesteps"] + 2 + VECNORMALIZE_EPS
    assert final["obs_rms"]["count"] == pytest.approx(expected)


# ----------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    ("overrides", "key", "words"),
    [
        (
            ["env=pendulum", "env.wrappers=[{name: os.system}]"],
            "env.wrappers[0].name",
            "expected a gymnasium.Wrapper class of gymnasium.wrappers, ",
        ),
        (
            ["env=pendulum", "env.wrappers=[{name: payload.Evil}]"],
            "env.wrappers[0].name",
            "expected a gymnasium.Wrapper class of",
        ),
        (
            [
                "env=pendulum",
                "env.wrappers=[{name: stable_baselines3.common.atari_wrappers.SupportsFloat}]",
            ],
            "env.wrappers[0].name",
            "not a subclass of gymnasium.Wrapper",
        ),
        (
            ["env=pendulum", "env.wrappers=[{name: ClipAction}, {name: TransformReward}]"],
            "env.wrappers[1].name",
            "takes a Python function",
        ),
        (
            ["env=pendulum", "env.wrappers=[{name: TimeAwareObservation, kwargs: {flaten: 1}}]"],
            "env.wrappers[0].kwargs",
            "unexpected keyword argument 'flaten'); it takes flatten, normalize_time",
        ),
        (["env.wrappers=[{name: TimeAwareObservation}]"], "env.wrappers[0]", "TimeLimit"),
        (["env=pendulum", "env.wrappers=[{nme: ClipAction}]"], "env.wrappers[0].nme", "takes"),
        (["env=pendulum", "env.frame_stack=4"], "env.frame_stack", "FrameStackObservation"),
        (["env=pendulum", "env.normalize.reward=true"], "env.normalize", "VecNormalize"),
        (["algo=ppo", "env=pendulum", "env.frame_stack=0"], "env.frame_stack", ">= 1"),
    ],
)
def test_a_refused_wrapper_is_one_line_naming_its_key(tmp_path, overrides, key, words):
    with pytest.raises(ConfigError) as err:
        prevalidate([*overrides, f"hydra.run.dir={tmp_path}/run"])
    assert err.value.key == key and words in str(err.value), str(err.value)
    assert not any(tmp_path.iterdir())


def test_the_cli_refuses_a_wrapper_in_one_line_and_writes_nothing(tmp_path):
    res = run_cli(["env=pendulum", "env.wrappers=[{name: builtins.exec}]"], tmp_path)
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.startswith("rllab3: error: env.wrappers[0].name: got 'builtins.exec'")
    assert not (tmp_path / "outputs").exists()


@pytest.mark.parametrize("trust", [False, True])
def test_a_run_directory_cannot_name_its_own_wrapper_even_trusted(
    tmp_path, monkeypatch, capsys, trust
):
    """config.yaml is untrusted: a wrapper it names in a module it ships is never imported
    (trust opens pickles and env.id's module, not the allow-list)."""
    run, marker = tmp_path / "run", tmp_path / "ran"
    config = to_container(run_config(["env=pendulum"]))
    config["env"]["wrappers"] = [{"name": "payload.Evil", "kwargs": {}}]
    run.mkdir()
    (run / rd.CONFIG).write_text(rd.dump_yaml(config))
    (run / "payload.py").write_text(f"import pathlib\npathlib.Path({str(marker)!r}).touch()\n")
    monkeypatch.chdir(run)
    monkeypatch.syspath_prepend(str(run))
    assert evaluate_main([str(run), *(["--trust"] if trust else [])]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "env.wrappers[0].name: got 'payload.Evil'" in err
    assert not marker.exists()


def test_an_old_config_runs_without_wrappers_and_is_the_same_config(tmp_path):
    run = run_config(["env=pendulum", "algo.episodes=2"])
    config = to_container(run)
    old = {k: v for k, v in config["env"].items() if k not in ("wrappers", "normalize")}
    old.pop("frame_stack")
    assert with_added_keys({**config, "env": old}) == config
    rundir = rd.RunDir(tmp_path / "old")
    rundir.ensure_writable()
    rundir.write_start({**config, "env": old}, ["python", "-m", "rllab3"])
    rundir.write_summary({"status": "completed"})
    assert plan.plan_job(rundir, config).action is plan.Action.skip


# ----------------------------------------------------------------------------- Atari
@pytest.mark.skipif(not ALE, reason="ale-py (the atari extra) is not installed")
def test_the_atari_preset_is_rl_zoos_preprocessing_for_any_game(tmp_path):
    run = run_config(["algo=ppo", "env=atari"])
    assert (run.env.id, run.algo.policy, run.env.frame_stack) == ("ALE/Pong-v5", "CnnPolicy", 4)
    assert [w.name for w in run.env.wrappers] == [
        "stable_baselines3.common.atari_wrappers.AtariWrapper"
    ]
    venv = make_train_env(run.env)
    assert venv.observation_space.shape == (84, 84, 4)
    chain, env = [], venv.venv.envs[0]
    while hasattr(env, "env"):
        chain, env = [*chain, type(env).__name__], env.env
    # SB3's Monitor beneath AtariWrapper's reward clipping and life-loss episode ends
    assert chain.index("AtariWrapper") < chain.index("ClipRewardEnv") < chain.index("Monitor")
    out = f"hydra.run.dir={tmp_path}/run"
    assert prevalidate(["algo=ppo", "env=atari", "env.id=ALE/Breakout-v5", out])
    with pytest.raises(ConfigError) as err:
        prevalidate(["env=atari", out])  # REINFORCE
    assert err.value.key == "env.frame_stack"
    with pytest.raises(ConfigError) as err:
        prevalidate(["algo=ppo", "env=atari", "env.normalize.obs=true", out])
    assert err.value.key == "env.normalize.obs" and "images" in str(err.value)


@pytest.mark.skipif(not ALE, reason="ale-py (the atari extra) is not installed")
def test_ppo_with_a_cnn_policy_trains_on_pong_and_reevaluates(tmp_path):
    """A few hundred steps of PPO's CnnPolicy on 4 stacked 84x84 frames (slow: 30-60 s)."""
    res = run_cli(
        [
            "algo=ppo",
            "env=atari",
            "algo.n_steps=64",
            "algo.batch_size=32",
            "algo.n_epochs=1",
            "algo.total_timesteps=192",
            "algo.eval_freq=128",
            "algo.eval_episodes=1",
            "eval.episodes=1",
            "env.max_episode_steps=400",  # frames: 100 agent steps (4-frame skip)
            "progress=off",
            "hydra.run.dir=run",
        ],
        tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert "A.L.E" not in res.stderr  # ale-py's banner is off
    run = tmp_path / "run"
    evals = pd.read_csv(run / rd.EVAL)
    assert evals["length"].tolist() == [400]  # the game's own frames, beneath the wrappers
    original = (run / rd.EVAL).read_bytes()
    (run / rd.EVAL).unlink()
    assert evaluate_main([str(run), "--write"]) == 0
    assert (run / rd.EVAL).read_bytes() == original
