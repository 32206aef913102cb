"""What rllab3 attaches to SB3's ``model.learn``: an output format of SB3's logger that writes
``losses.csv`` rows, and callbacks that report episodes, select the best model, checkpoint and
stop on request, all through the Runner's context (:mod:`rllab3.algorithms.sb3`'s docstring)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

from rllab3 import rundir as rd
from rllab3.algorithms import sb3_io
from rllab3.algorithms.sb3_envs import save_normalization
from rllab3.evaluation import evaluate_policy
from rllab3.run_context import RunContext

SELECTION_SEED = 2_000_000  # selection evaluation k: seed + SELECTION_SEED + k


@dataclass
class SB3State:
    """What an SB3 checkpoint carries besides the model and the Runner's :class:`Counters`:
    the selection's best, SB3's logger values not yet written, the timing columns."""

    learn_time_s: float = 0.0
    selection_time_s: float = 0.0
    best_return: float = float("-inf")
    best_timesteps: int | None = None
    last_n_updates: int | None = None
    pending_train_values: dict[str, float] = field(default_factory=dict)


def total_loss(train: dict[str, Any], coefficient: Callable[[str], float]) -> float:
    """``losses.csv``'s ``loss``: what the algorithm minimises, from SB3's ``train/*`` values.

    SB3's own ``loss`` where it logs one (PPO, DQN, QR-DQN, MaskablePPO, RecurrentPPO);
    ``actor_loss + critic_loss`` (SAC, TD3, DDPG, TQC, CrossQ; nan in a TD3 or CrossQ row whose
    dump saw no delayed actor update); A2C's ``policy_loss + ent_coef * entropy_loss + vf_coef *
    value_loss`` (its a2c.py's ``loss``, with the config's coefficients, ``coefficient(name)``);
    TRPO's ``value_loss - policy_objective`` (the critic's MSE, and the surrogate objective its
    constrained step maximises, negated); ARS's ``-candidate_return`` (no gradient: the mean
    return of its candidates, which its update ascends; :class:`CandidateEpisodes`); nan for
    anything else.
    """
    if "loss" in train:
        return float(train["loss"])
    if "actor_loss" in train or "critic_loss" in train:
        return float(train.get("actor_loss", math.nan)) + float(train.get("critic_loss", math.nan))
    if {"policy_loss", "entropy_loss", "value_loss"} <= set(train):
        return (
            float(train["policy_loss"])
            + coefficient("ent_coef") * float(train["entropy_loss"])
            + coefficient("vf_coef") * float(train["value_loss"])
        )
    if {"policy_objective", "value_loss"} <= set(train):
        return float(train["value_loss"]) - float(train["policy_objective"])
    if "candidate_return" in train:
        return -float(train["candidate_return"])
    return math.nan


class LossesWriter(KVWriter):
    """An SB3 logger output: ``losses.csv`` rows (through the Runner) from the dumps that
    carry ``train/*`` values.

    Columns: ``update`` (row number), ``timesteps`` (env steps when the logged ``train()`` ran),
    ``loss`` (:func:`total_loss`), then SB3's ``train/*`` keys without the prefix, whatever the
    algorithm logs. The columns are fixed by the first row (a resumed run keeps the file's
    header). The run's ``algo`` section gives A2C's loss coefficients.

    SB3 dumps PPO's values of update ``k`` at the end of rollout ``k + 1`` (and never the last
    update's: the learner dumps once more after ``learn``), so the step of the dump is not the
    step of the update; :class:`TrainTimesteps` tracks the latter.
    """

    def __init__(self, ctx: RunContext, state: SB3State) -> None:
        self.ctx, self.state = ctx, state
        self.train_timesteps = 0  # set by TrainTimesteps

    def coefficient(self, name: str) -> float:
        return float(getattr(self.ctx.run.algo, name))

    def write(self, key_values: dict[str, Any], key_excluded: Any, step: int = 0) -> None:
        train = {k[len("train/") :]: v for k, v in key_values.items() if k.startswith("train/")}
        updates = train.get("n_updates", train.get("iterations"))  # ARS: iterations
        if not train or updates == self.state.last_n_updates:
            return  # no update since the last row (e.g. PPO's first dump)
        loss = total_loss(train, self.coefficient)
        train.pop("loss", None)
        self.ctx.losses({"timesteps": self.train_timesteps, "loss": loss, **train})
        self.state.last_n_updates = updates

    def close(self) -> None:
        pass  # the Runner closes losses.csv


class TrainTimesteps(BaseCallback):
    """The env steps at SB3's last ``train()``: learn alternates rollouts and ``train()``, so
    it is the step count when the current rollout started."""

    def __init__(self, losses: LossesWriter):
        super().__init__()
        self.losses = losses

    def _on_rollout_start(self) -> None:
        self.losses.train_timesteps = self.model.num_timesteps

    def _on_step(self) -> bool:
        return True


def collects_rollouts(model: Any) -> bool:
    """SB3's on- and off-policy algorithms step the env in ``collect_rollouts``, which gives the
    callbacks each step's infos and ends ``learn`` when one returns False. ARS does neither: it
    evaluates candidate policies in SB3's ``evaluate_policy`` (:class:`CandidateEpisodes`)."""
    return isinstance(model, OnPolicyAlgorithm | OffPolicyAlgorithm)


class CandidateEpisodes(BaseCallback):
    """ARS's training episodes, its candidates' evaluations, to the Runner at each rollout's
    end (from its episode buffer, which it empties as a rollout starts; each at the step count
    of its last step with one env, counted one after another with several), and their mean
    return (``alive_bonus_offset`` per step included: what ARS's update ascends) as
    ``train/candidate_return``. ARS updates right after the rollout, at its step count."""

    def __init__(self, ctx: RunContext, losses: LossesWriter):
        super().__init__()
        self.ctx, self.losses = ctx, losses
        self.start = 0

    def _on_rollout_start(self) -> None:
        self.start = self.model.num_timesteps

    def _on_rollout_end(self) -> None:
        model, timesteps, returns = self.model, self.start, []
        for episode in model.ep_info_buffer:
            reward, length = float(episode["r"]), int(episode["l"])
            timesteps += length
            self.ctx.episode(reward, length, timesteps)
            returns.append(reward + model.alive_bonus_offset * length)
        if returns:
            model.logger.record("train/candidate_return", float(np.mean(returns)))
        self.losses.train_timesteps = model.num_timesteps

    def _on_step(self) -> bool:
        return True


class OnPolicyDumps(BaseCallback):
    """An on-policy algorithm's logger dumps (``losses.csv``'s rows) every ``log_interval``
    rollouts counted from the run's start. SB3's ``learn`` counts them from its own start, so
    a resumed run would dump elsewhere; ``learn`` runs with ``log_interval=None`` and this
    dumps as each rollout ends, right where SB3's loop would (``dump_logs`` after it)."""

    def __init__(self, log_interval: int):
        super().__init__()
        self.log_interval = log_interval

    def _on_rollout_end(self) -> None:
        model = self.model
        rollouts = model.num_timesteps // (model.n_steps * model.n_envs)
        if rollouts % self.log_interval == 0:
            model.dump_logs(rollouts)

    def _on_step(self) -> bool:
        return True


class EpisodeLog(BaseCallback):
    """Each finished training episode (Monitor's episode info) to the Runner."""

    def __init__(self, ctx: RunContext):
        super().__init__()
        self.ctx = ctx

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            episode = info.get("episode")
            if episode is not None:
                self.ctx.episode(float(episode["r"]), int(episode["l"]), self.num_timesteps)
        return True


def reached_multiple(num_timesteps: int, n_envs: int, every: int) -> bool:
    """True at the step that passed a multiple of ``every``: ``num_timesteps`` advances by
    ``n_envs`` per step (with one env: ``num_timesteps % every == 0``)."""
    return num_timesteps // every > (num_timesteps - n_envs) // every


class ModelSelection(BaseCallback):
    """The lab's ``EvalCallback``: keep the model with the strictly best evaluation mean."""

    def __init__(self, ctx: RunContext, state: SB3State, actor: Callable[[Any], Callable]):
        super().__init__()
        self.ctx, self.run, self.state, self.actor = ctx, ctx.run, state, actor

    def _on_step(self) -> bool:
        if not reached_multiple(self.num_timesteps, self.model.n_envs, self.run.algo.eval_freq):
            return True
        with self.ctx.clock.paused("selection"):
            returns, lengths = evaluate_policy(
                self.actor(self.model),
                self.run.env,
                self.run.algo.eval_episodes,
                seed=self.run.seed + SELECTION_SEED + self.ctx.counters.evaluations,
            )
            mean = float(np.mean(returns))
            best = mean > self.state.best_return
            if best:
                self.state.best_return, self.state.best_timesteps = mean, self.num_timesteps
                best_path = self.ctx.rundir.model_path("best", ".zip")
                with rd.atomic_path(best_path) as tmp:
                    sb3_io.save_model(self.model, tmp)
                save_normalization(self.model, best_path)  # the statistics it was selected with
            self.ctx.evaluation(self.num_timesteps, returns, lengths, best)
        return True


class Checkpointer(BaseCallback):
    """At the Runner's checkpoint schedule (``checkpoint.every_steps``): a checkpoint, taken as
    the next rollout starts (or training ends), where SB3's loop has nothing in flight (the
    last ``train()`` done, no step of the new rollout taken): what exact resume restarts from
    (:mod:`rllab3.algorithms.sb3_resume`). ARS, which has no such loop, checkpoints at the step."""

    def __init__(self, ctx: RunContext):
        super().__init__()
        self.ctx = ctx
        self.due = False

    def _on_rollout_start(self) -> None:
        if self.due:
            self.due = False
            self.ctx.checkpoint()

    def _on_training_end(self) -> None:  # the loop's end is such a point too
        self._on_rollout_start()

    def _on_step(self) -> bool:
        self.ctx.counters.timesteps = self.num_timesteps
        if self.ctx.checkpoint_due():
            if collects_rollouts(self.model):
                self.due = True
            else:
                self.ctx.checkpoint()
        return True


class LearnStopped(Exception):
    """A stop request ending ``learn`` as a rollout starts (and ARS's, which ignores a
    callback's False: its weights stay those of its last update, the candidates' evaluation it
    interrupts is dropped)."""


class StopOnRequest(BaseCallback):
    """Ends ``learn`` once the Runner's stop flag is set: as the next rollout starts (the
    rollout in progress and its ``train()`` finish first: the point a checkpoint resumes from
    exactly), ARS at the next step."""

    def __init__(self, ctx: RunContext):
        super().__init__()
        self.ctx = ctx
        self.stopped = False

    def _on_rollout_start(self) -> None:
        if self.ctx.stopping:
            self.stopped = True
            raise LearnStopped

    def _on_step(self) -> bool:
        if self.ctx.stopping and not collects_rollouts(self.model):
            self.stopped = True
            raise LearnStopped
        return True
