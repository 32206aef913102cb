"""Re-evaluation of saved runs and headless rollout GIFs."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from conftest import run_cli
from inprocess import train_run
from rllab3.algorithms.reinforce import Policy
from rllab3.config import EnvConfig
from rllab3.evaluate import main as evaluate_main
from rllab3.evaluation import evaluate_batched_cartpole, evaluate_sequential


@pytest.fixture(scope="module")
def trained_once(tmp_path_factory):
    root = tmp_path_factory.mktemp("evaluate")
    args = ["algo.episodes=60", "eval.episodes=7", "progress=off", "hydra.run.dir=run"]
    res = run_cli(args, root)
    assert res.returncode == 0, res.stderr
    return root / "run"


@pytest.fixture
def reinforce_run(trained_once, tmp_path):
    """A copy of one CLI run for each test (they delete and rewrite its files)."""
    return shutil.copytree(trained_once, tmp_path / "run")


def test_reevaluation_reproduces_eval_csv(reinforce_run, tmp_path):
    original = (reinforce_run / "eval.csv").read_bytes()
    (reinforce_run / "eval.csv").unlink()
    assert evaluate_main([str(reinforce_run), "--write"]) == 0
    assert (reinforce_run / "eval.csv").read_bytes() == original


def test_write_is_refused_while_a_run_holds_the_directory(reinforce_run, capsys):
    from rllab3.rundir import locked

    original = (reinforce_run / "eval.csv").read_bytes()
    with locked(reinforce_run):  # as a training run into this directory would
        assert evaluate_main([str(reinforce_run), "--episodes", "3", "--write"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rllab3.evaluate: error: --write: ")
    assert "is in use by another rllab3 run" in err[0]
    assert (reinforce_run / "eval.csv").read_bytes() == original


def test_gif_has_frames_of_the_right_size(reinforce_run, tmp_path):
    gif = tmp_path / "rollout.gif"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rllab3.evaluate",
            str(reinforce_run),
            "--episodes",
            "2",
            "--model",
            "final",
            "--gif",
            str(gif),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "wrote" in out.stdout
    with Image.open(gif) as im:
        assert im.size == (600, 400)
        assert im.n_frames >= 5
        first = np.asarray(im.convert("RGB"))
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, last)  # the cart-pole moved


def test_not_a_run_dir_is_a_clear_error(tmp_path, capsys):
    assert evaluate_main([str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().err


@pytest.mark.parametrize("squash", ["none", "tanh"])
def test_batched_evaluation_equals_sequential_for_reinforce(squash):
    import torch

    torch.manual_seed(0)
    policy = Policy(4, None, hidden_size=64, init="default", squash=squash)
    # Scale the weights so some episodes fail early and some reach the limit, and (raw means)
    # so that the actions go past the env's +-1 N clip.
    with torch.no_grad():
        policy.fc2.weight.mul_(3.0 if squash == "tanh" else 40.0)
    env_cfg = EnvConfig(max_episode_steps=500, time_limit_terminal=True)
    actions = []

    def act(obs):
        out = policy.deterministic_action(obs)
        actions.append(np.ravel(out))
        return out

    seq = evaluate_sequential(act, env_cfg, 30, seed=123)
    bat = evaluate_batched_cartpole(policy.deterministic_action, 500, 30, seed=123)
    np.testing.assert_array_equal(seq[0], bat[0])
    np.testing.assert_array_equal(seq[1], bat[1])
    assert len(set(seq[1].tolist())) > 1
    # The raw means go past the env's +-1 N clip, often and by far: a batched evaluator that
    # clipped elsewhere (+-2 N, say) or not at all would step other states.
    if squash == "none":
        magnitude = np.abs(np.concatenate(actions))
        assert (magnitude > 1).mean() > 0.3 and (magnitude > 2).mean() > 0.1, magnitude.mean()


def test_reevaluation_reproduces_a_ppo_run(tmp_path):
    args = ["algo=ppo", "algo.total_timesteps=1024", "algo.n_steps=512", "algo.eval_freq=512"]
    run = train_run([*args, "eval.episodes=5"], tmp_path / "ppo")[0].path
    original = (run / "eval.csv").read_bytes()
    (run / "eval.csv").unlink()
    assert evaluate_main([str(run), "--write"]) == 0
    assert (run / "eval.csv").read_bytes() == original


@pytest.mark.parametrize(("signum", "name"), [(15, "SIGTERM"), (2, "SIGINT")])
def test_a_signal_during_a_reevaluation_is_one_line(monkeypatch, capsys, tmp_path, signum, name):
    """SIGTERM or Ctrl-C while evaluate tests (a 100000-episode test takes minutes): one line,
    exit 128 + the signal, nothing written (eval.csv is written whole, after the test)."""
    import os
    import time

    from rllab3 import evaluate as evaluate_module

    def long_test(args):
        os.kill(os.getpid(), signum)
        time.sleep(5)  # the signal arrives during the test
        raise AssertionError("the signal did not stop the test")

    monkeypatch.setattr(evaluate_module, "evaluate", long_test)
    assert evaluate_main([str(tmp_path)]) == 128 + signum
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"rllab3.evaluate: error: interrupted by {name}; nothing was written"]
