"""The Runner with a toy learner: what any algorithm plugin gets without writing it.

``Coin`` is a learner of a dozen lines (a fixed random policy on the continuous CartPole that
"updates" nothing); everything else a run has (CSV logs, checkpoints on schedule and on a stop
request, resume with the rows after the checkpoint dropped, models, the test, the summary, the
failure record) comes from :mod:`rllab3.runner`.
"""

from __future__ import annotations

import json
import random

import numpy as np
import pytest
import torch

from inprocess import run_config
from rllab3 import rundir as rd
from rllab3.envs import make_env
from rllab3.run_context import Counters
from rllab3.runner import Runner, seed_everything


class Coin:
    """A toy learner: actions N(0, 1) from its own generator; its "model" is a number."""

    unit = "episode"
    budget_key = "algo.episodes"
    resume_slack = 0
    selects_by_evaluation = False

    def __init__(self, run, fail_at: int | None = None):
        self.run, self.budget, self.fail_at = run, run.algo.episodes, fail_at
        self.checkpoints: list[int] = []

    def build(self, ctx):
        self.rng = np.random.default_rng(self.run.seed)
        self.env = make_env(self.run.env)
        self.env.reset(seed=self.run.seed)

    def restore(self, ctx):
        path = ctx.rundir.checkpoint_dir / "coin.json"
        if not path.exists():
            return None
        saved = json.loads(path.read_text())
        self.build(ctx)
        self.rng.bit_generator.state = saved["rng"]
        self.env.unwrapped.np_random.bit_generator.state = saved["env"]
        return Counters(**saved["counters"])

    def after_restore(self, ctx):
        pass

    def learn(self, ctx):
        c = ctx.counters
        while c.episodes < self.budget:
            if c.episodes == self.fail_at:
                raise RuntimeError("the toy learner fails on purpose")
            self.env.reset()
            done, length, total = False, 0, 0.0
            while not done:
                _, r, term, trunc, _ = self.env.step(float(self.rng.normal()))
                done, length, total = term or trunc, length + 1, total + r
            ctx.losses({"timesteps": c.timesteps + length, "loss": -total})
            ctx.episode(total, length, c.timesteps + length)
            if ctx.checkpoint_due():
                ctx.checkpoint()
            if ctx.stopping:
                break

    def save_checkpoint(self, ctx):
        c = ctx.counters
        self.checkpoints.append(c.episodes)
        ctx.rundir.checkpoint_dir.mkdir(exist_ok=True)
        state = {
            "counters": {
                "episodes": c.episodes,
                "timesteps": c.timesteps,
                "loss_rows": c.loss_rows,
                "train_time_s": c.train_time_s,
            },
            "rng": self.rng.bit_generator.state,
            "env": self.env.unwrapped.np_random.bit_generator.state,
        }
        (ctx.rundir.checkpoint_dir / "coin.json").write_text(json.dumps(state))

    def save_models(self, ctx):
        for which in ("best", "final"):
            ctx.rundir.model_path(which, ".pt").write_text("coin")

    def test_actor(self, ctx, which):
        return lambda obs: np.zeros(len(obs))

    def summary(self, ctx):
        return {"coin": True}


def _run(tmp_path, name, episodes=12, every=5):
    run = run_config([f"algo.episodes={episodes}", "eval.episodes=3"])
    run.checkpoint.every_episodes = every
    rundir = rd.RunDir(tmp_path / name)
    rundir.ensure_writable()
    return run, rundir


def _rows(rundir, name):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rundir.read_csv(name)]


def test_a_toy_learner_gets_logs_checkpoints_models_test_and_summary(tmp_path):
    run, rundir = _run(tmp_path, "full")
    learner = Coin(run)
    summary = Runner(run, rundir, learner).train()
    assert summary["status"] == "completed"
    assert summary["train_episodes"] == 12 and summary["coin"] is True
    assert summary["eval_episodes"] == 3 and summary["selected_model"] == "best"
    rewards = _rows(rundir, rd.REWARDS)
    assert [int(r["episode"]) for r in rewards] == list(range(12))
    assert summary["train_timesteps"] == sum(int(r["length"]) for r in rewards)
    losses = _rows(rundir, rd.LOSSES)
    assert [int(r["update"]) for r in losses] == list(range(12))
    assert [float(r["loss"]) for r in losses] == [-float(r["return"]) for r in rewards]
    assert learner.checkpoints == [5, 10]  # checkpoint.every_episodes=5
    assert len(rundir.read_csv(rd.EVAL)) == 3
    assert not rundir.file(rd.EVALUATIONS).exists()  # it selects by training return


def test_a_stopped_toy_run_checkpoints_and_resumes_to_the_same_rows(tmp_path):
    run, full = _run(tmp_path, "full")
    Runner(run, full, Coin(run)).train()

    run, part = _run(tmp_path, "part")
    learner = Coin(run)
    runner = Runner(run, part, learner, stop_requested=lambda: runner.ctx.counters.episodes >= 7)
    summary = runner.train()
    assert summary["status"] == "interrupted" and summary["train_episodes"] == 7
    assert learner.checkpoints == [5, 7]  # on schedule, then on the stop request
    with open(part.file(rd.REWARDS), "a") as fh:  # a row written after the checkpoint
        fh.write("7,999,1.0,1,0.1\n")

    summary = Runner(run, part, Coin(run), resume=True).train()
    assert summary["status"] == "completed" and summary["train_episodes"] == 12
    for name in (rd.REWARDS, rd.LOSSES, rd.EVAL):
        assert _rows(part, name) == _rows(full, name)


def test_a_resume_past_the_budget_is_refused(tmp_path):
    run, rundir = _run(tmp_path, "r", episodes=6)
    Runner(run, rundir, Coin(run)).train()  # checkpoint at 5
    small = run_config(["algo.episodes=4", "eval.episodes=3"])
    with pytest.raises(rd.ResumeError, match=r"algo\.episodes=4"):
        Runner(small, rundir, Coin(small), resume=True).train()


def test_a_failing_learner_is_recorded(tmp_path):
    run, rundir = _run(tmp_path, "f")
    summary = Runner(run, rundir, Coin(run, fail_at=3)).execute()
    assert summary["status"] == "failed"
    assert "fails on purpose" in summary["error"]
    assert rundir.read_summary()["status"] == "failed"
    assert "RuntimeError" in rundir.file(rd.ERROR_LOG).read_text()
    assert len(rundir.read_csv(rd.REWARDS)) == 3  # the rows up to the failure stay


def test_seed_everything_is_sb3s_set_random_seed():
    from stable_baselines3.common.utils import set_random_seed

    def draws():
        return random.random(), float(np.random.rand()), float(torch.rand(1))

    seed_everything(7)
    ours = draws()
    set_random_seed(7)
    assert draws() == ours


class _Pruner:
    """A tuning trial's reporter that prunes at its second report."""

    every = 5

    def __init__(self):
        self.reports: list[tuple[int, float]] = []

    def report(self, progress, value):
        self.reports.append((progress, value))
        return len(self.reports) == 2


def test_a_run_its_trial_prunes_stops_untested_as_pruned(tmp_path):
    run, rundir = _run(tmp_path, "pruned", episodes=30, every=100)
    learner = Coin(run)
    runner = Runner(run, rundir, learner)
    runner.ctx.reporter = pruner = _Pruner()
    summary = runner.execute()
    assert summary["status"] == "pruned" and summary["train_episodes"] == 10
    assert [p for p, _ in pruner.reports] == [5, 10]  # every 5 episodes, then no more
    returns = [float(r["return"]) for r in rundir.read_csv(rd.REWARDS)]
    assert pruner.reports[1][1] == pytest.approx(np.mean(returns))  # the moving average
    assert learner.checkpoints == [] and rundir.read_summary()["status"] == "pruned"
    assert not rundir.file(rd.EVAL).exists()  # a pruned run is not tested


def test_a_learner_that_selects_by_evaluation_reports_each_evaluation(tmp_path):
    run, rundir = _run(tmp_path, "evaluations")
    learner = Coin(run)
    learner.selects_by_evaluation, learner.unit = True, "step"
    runner = Runner(run, rundir, learner)
    runner.ctx.reporter = pruner = _Pruner()
    runner.ctx.open_logs()
    runner.ctx.episode(1.0, 10, 10)  # training episodes are not reported
    for steps, mean in ((500, 3.0), (1000, 4.0)):
        runner.ctx.evaluation(steps, np.array([mean - 1, mean + 1]), np.array([5, 5]), False)
    runner.ctx.close_logs()
    assert pruner.reports == [(500, 3.0), (1000, 4.0)] and runner.ctx.stopping
