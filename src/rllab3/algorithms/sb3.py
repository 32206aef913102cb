"""Every SB3 algorithm (PPO, SAC, A2C, DDPG, DQN, TD3; sbx's where it has one): build,
attach callbacks, learn.

Training is plain SB3: ``PPO("MlpPolicy", Monitor(env), seed=seed, device="cpu", **algo)``
(any other class likewise) with the arguments of ``conf/algo/<name>.yaml``, then
``model.learn``; with ``algo.n_envs`` > 1 the env is SB3's ``make_vec_env`` of Monitor-wrapped
envs. rllab3 only listens, through callbacks that write the run directory (``rllab3.rundir``):

* :class:`EpisodeLog`: one ``rewards.csv`` row per training episode (Monitor's episode info);
  progress.
* :class:`ModelSelection`: the lab's ``EvalCallback``: every ``algo.eval_freq`` steps (with
  several envs, at the first step past each multiple: :func:`reached_multiple`),
  ``algo.eval_episodes`` deterministic episodes on a separate env; a strictly better mean
  replaces ``best_model.zip``; one ``evaluations.csv`` row per evaluation.
* :class:`Checkpointer`: on the Runner's schedule (every ``checkpoint.every_steps`` steps) the
  model (and an off-policy replay buffer) into ``checkpoints/``, so ``resume=true`` continues.
* :class:`StopOnRequest`: SIGINT/SIGTERM ends ``learn`` at the next step; checkpoint, then
  status ``interrupted``.
* :class:`TrainTimesteps`: the env step of SB3's last ``train()``, for ``losses.csv``.
* :class:`LossesWriter`, an output format of SB3's own logger: one ``losses.csv`` row per SB3 log
  dump that carries training values (PPO: once per rollout update; SAC: every ``log_interval``
  episodes), every ``train/*`` value SB3 records as a column. ``loss`` means:

  - PPO: SB3's ``train/loss``, the total minimised objective
    ``policy_gradient_loss + ent_coef * entropy_loss + vf_coef * value_loss`` (last minibatch
    of the update); DQN: SB3's ``train/loss`` (the Huber loss, mean over the gradient steps
    of its last ``train`` call);
  - SAC, TD3, DDPG: ``actor_loss + critic_loss`` (SB3's means over the last ``train`` call), the
    sum of the two networks' objectives; SAC's temperature ``ent_coef_loss`` is its own column;
  - A2C: ``policy_loss + ent_coef * entropy_loss + vf_coef * value_loss`` (what its a2c.py
    minimises; SB3 logs the three terms, not their sum).

Timing: ``train_time_s`` is the wall time of ``learn`` minus the time spent in the model
selection evaluations and checkpoint saves (learning alone); ``learn_time_s`` is all of
``learn``, the lab's measurement (it timed ``model.learn`` with its ``EvalCallback`` inside).

Selection evaluation ``k`` uses the initial states of ``seed + SELECTION_SEED + k`` and the
final test ``seed + eval.seed``, so model selection never sees the test episodes. Episodes are
stepped as one batch (``rllab3.evaluation``); their returns equal SB3's sequential
``evaluate_policy`` on the same initial states (tested).

Resuming restores the model, SAC's replay buffer, the best model and the counters, and drops
the CSV rows written after the checkpoint. It continues SB3's training but is not bit-identical
to an uninterrupted run (SB3 checkpoints hold no env or RNG state, PPO's partial rollout is
lost): the resumed part is reseeded with ``seed + timesteps``.

Every model zip and replay buffer is read without unpickling anything (:mod:`.sb3_io`):
pickled entries are rebuilt from the run's validated config; ``trust_pickles=true`` (or
``python -m rllab3.evaluate --trust``) uses SB3's own loading instead.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from rllab3 import rundir as rd
from rllab3.algorithms import sb3_io
from rllab3.algorithms.sb3_config import (
    Backend,
    algo_class,
    backend_of,
    confine_to_cpus,
    make_action_noise,
    sb3_kwargs,
)
from rllab3.checkpoint import CheckpointError
from rllab3.config import MAX_SEED, ConfigError
from rllab3.envs import make_env
from rllab3.evaluation import evaluate_policy
from rllab3.run_context import Counters

SELECTION_SEED = 2_000_000
CHECKPOINT_STATE = rd.SB3_CHECKPOINT_POINTER
CHECKPOINT_FORMAT = "rllab3-sb3-checkpoint/1"


# ----------------------------------------------------------------------------- the model
def make_train_env(env_cfg: Any, n_envs: int = 1) -> Monitor | DummyVecEnv:
    """The training env as the lab had it: the env wrapped in SB3's ``Monitor``; with
    ``algo.n_envs`` > 1, SB3's ``make_vec_env``: a ``DummyVecEnv`` of ``n_envs`` Monitor-wrapped
    envs, which the model's seed seeds as SB3 does (env ``i`` with ``seed + i``)."""
    if n_envs == 1:
        return Monitor(make_env(env_cfg))
    return make_vec_env(lambda: make_env(env_cfg), n_envs=n_envs, vec_env_cls=DummyVecEnv)


def build_model(run: Any, env: Any, seed: int | None) -> BaseAlgorithm:
    """The SB3 (or sbx) model of the validated config (also used by validation, on a spare
    env); ``algo.action_noise`` becomes SB3's noise object for the env's action space."""
    algo = run.algo
    cls = algo_class(algo, run.threads)
    kwargs = sb3_kwargs(algo)
    if hasattr(algo, "action_noise"):
        kwargs["action_noise"] = make_action_noise(algo.action_noise, env.action_space)
    return cls(algo.policy, env, seed=seed, device="cpu", verbose=0, **kwargs)


def deterministic_actor(model: BaseAlgorithm) -> Callable[[np.ndarray], np.ndarray]:
    """``act(obs_batch)`` for ``rllab3.evaluation``: SB3's deterministic ``predict``."""

    def act(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    if type(model).__module__.split(".")[0] == "sbx":
        return fixed_batch_shapes(act)
    return act


def fixed_batch_shapes(act: Callable[[np.ndarray], np.ndarray]) -> Callable:
    """``act`` called only with batches of a power-of-two size (rows padded, then dropped).

    JAX compiles a jitted function once per input shape, and the batched test phase passes the
    shrinking batch of live episodes: up to one compilation per episode that ends (12 s of a
    100-episode test). Padding to the next power of two caps it at log2(n) + 1 shapes. Each row's
    action depends on that row alone (an MLP); XLA's kernels differ per batch shape, so actions
    can differ in the last float bits, as between any two batch sizes (the returns of the study's
    ten sbx models are the same with and without the padding: 100 test episodes each).
    """

    def padded(obs: np.ndarray) -> np.ndarray:
        n = len(obs)
        size = 1 << max(n - 1, 0).bit_length()
        if size == n:
            return act(obs)
        fill = np.repeat(obs[-1:], size - n, axis=0)
        return np.asarray(act(np.concatenate([obs, fill])))[:n]

    return padded


def reference_model(run: Any) -> BaseAlgorithm:
    """A model built from the validated config on a spare env: what a loaded zip's
    config-dependent entries are rebuilt from (``sb3_io``), instead of unpickling them."""
    env = make_train_env(run.env, run.algo.n_envs)
    try:
        return build_model(run, env, seed=None)
    finally:
        env.close()


def load_model(run: Any, path: Path, env: Any = None) -> BaseAlgorithm:
    """A model zip of this run, loaded without unpickling (SB3's loader with trust_pickles)."""
    return sb3_io.load_model(
        algo_class(run.algo, run.threads),
        path,
        lambda: reference_model(run),
        env=env,
        trust=run.trust_pickles,
    )


def load_actor(
    run: Any, rundir: rd.RunDir, which: str, trust: bool = False
) -> Callable[[np.ndarray], np.ndarray]:
    """The deterministic policy of a run's ``best`` / ``final`` model zip."""
    path = rundir.model_path(which, ".zip")
    # The command's --trust, never the trust_pickles of the run's own config.yaml.
    return deterministic_actor(load_model(dataclasses.replace(run, trust_pickles=trust), path))


def check_config(run: Any) -> None:
    """The registry's check for SB3 algorithms (``sb3_config``'s docstring, step 4): the
    names and class names, then the model built as training builds it, on a spare env."""
    algo_class(run.algo, run.threads)  # sbx: installed? JAX pinned before its first import
    sb3_kwargs(run.algo)  # names and class names, with the precise key in the message
    env = make_train_env(run.env, run.algo.n_envs)
    try:
        build_model(run, env, seed=None)
    except ConfigError:
        raise
    except (AssertionError, ValueError, TypeError, KeyError, RuntimeError) as err:
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        library = "sbx" if backend_of(run.algo) is Backend.sbx else "stable-baselines3"
        raise ConfigError(
            "algo",
            f"{library} refused these {algo_class(run.algo).__name__} arguments: {first}",
        ) from None
    finally:
        env.close()


# ----------------------------------------------------------------------------- bookkeeping
@dataclass
class TrainState:
    """The counters a checkpoint carries (besides the SB3 model itself)."""

    episodes: int = 0
    train_time_s: float = 0.0
    learn_time_s: float = 0.0
    selection_time_s: float = 0.0
    best_return: float = float("-inf")
    best_timesteps: int | None = None
    evaluations: int = 0
    loss_rows: int = 0
    last_n_updates: int | None = None
    pending_train_values: dict[str, float] = dataclasses.field(default_factory=dict)


def total_loss(train: dict[str, Any], coefficient: Callable[[str], float]) -> float:
    """``losses.csv``'s ``loss``: what the algorithm minimises, from SB3's ``train/*`` values.

    SB3's own ``loss`` where it logs one (PPO, DQN); ``actor_loss + critic_loss`` (SAC, TD3,
    DDPG; nan in a TD3 row whose dump saw no delayed actor update); A2C's
    ``policy_loss + ent_coef * entropy_loss + vf_coef * value_loss`` (its a2c.py's ``loss``,
    with the config's coefficients, ``coefficient(name)``); nan for anything else.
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

    def __init__(self, ctx: Any, state: TrainState) -> None:
        self.ctx, self.state = ctx, state
        self.train_timesteps = 0  # set by TrainTimesteps

    def coefficient(self, name: str) -> float:
        return float(getattr(self.ctx.run.algo, name))

    def write(self, key_values: dict[str, Any], key_excluded: Any, step: int = 0) -> None:
        train = {k[len("train/") :]: v for k, v in key_values.items() if k.startswith("train/")}
        if not train or train.get("n_updates") == self.state.last_n_updates:
            return  # no update since the last row (e.g. PPO's first dump)
        loss = total_loss(train, self.coefficient)
        train.pop("loss", None)
        self.ctx.losses({"timesteps": self.train_timesteps, "loss": loss, **train})
        self.state.loss_rows = self.ctx.counters.loss_rows
        self.state.last_n_updates = train.get("n_updates")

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


class EpisodeLog(BaseCallback):
    """Each finished training episode (Monitor's episode info) to the Runner."""

    def __init__(self, ctx: Any):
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

    def __init__(self, ctx: Any, state: TrainState):
        super().__init__()
        self.ctx, self.run, self.state = ctx, ctx.run, state

    def _on_step(self) -> bool:
        if not reached_multiple(self.num_timesteps, self.model.n_envs, self.run.algo.eval_freq):
            return True
        with self.ctx.clock.paused("selection"):
            returns, lengths = evaluate_policy(
                deterministic_actor(self.model),
                self.run.env,
                self.run.algo.eval_episodes,
                seed=self.run.seed + SELECTION_SEED + self.state.evaluations,
            )
            mean = float(np.mean(returns))
            best = mean > self.state.best_return
            if best:
                self.state.best_return, self.state.best_timesteps = mean, self.num_timesteps
                with rd.atomic_path(self.ctx.rundir.model_path("best", ".zip")) as tmp:
                    sb3_io.save_model(self.model, tmp)
            self.ctx.evaluation(self.num_timesteps, returns, lengths, best)
            self.state.evaluations = self.ctx.counters.evaluations
        return True


class Checkpointer(BaseCallback):
    """At the Runner's checkpoint schedule (``checkpoint.every_steps``): a checkpoint."""

    def __init__(self, ctx: Any):
        super().__init__()
        self.ctx = ctx

    def _on_step(self) -> bool:
        self.ctx.counters.timesteps = self.num_timesteps
        if self.ctx.checkpoint_due():
            self.ctx.checkpoint()
        return True


class StopOnRequest(BaseCallback):
    """Ends ``learn`` at the next step once the Runner's stop flag is set."""

    def __init__(self, ctx: Any):
        super().__init__()
        self.ctx = ctx
        self.stopped = False

    def _on_step(self) -> bool:
        if self.ctx.stopping:
            self.stopped = True
        return not self.stopped


# ----------------------------------------------------------------------------- checkpoints
def save_checkpoint(model: BaseAlgorithm, rundir: rd.RunDir, state: TrainState) -> None:
    """``checkpoints/sb3_<steps>/`` (model, SAC's replay buffer, best model), then the pointer.

    ``sb3_latest.json`` is written last and names the complete directory, so a crash while
    saving leaves the previous checkpoint in force.
    """
    root = rundir.checkpoint_dir
    folder = root / f"sb3_{model.num_timesteps}"
    folder.mkdir(parents=True, exist_ok=True)
    with rd.atomic_path(folder / "model.zip") as tmp:
        sb3_io.save_model(model, tmp)
    if getattr(model, "replay_buffer", None) is not None:
        sb3_io.save_replay_buffer(model.replay_buffer, folder)
    best = rundir.model_path("best", ".zip")
    if best.exists():
        with rd.atomic_path(folder / best.name) as tmp:
            shutil.copyfile(best, tmp)
    state.pending_train_values = {
        k: float(v) for k, v in model.logger.name_to_value.items() if k.startswith("train/")
    }
    rd.atomic_write_json(
        root / CHECKPOINT_STATE,
        {
            "format": CHECKPOINT_FORMAT,
            "folder": folder.name,
            "timesteps": model.num_timesteps,
            "state": dataclasses.asdict(state),
        },
    )
    for old in root.glob("sb3_*"):
        if old.is_dir() and old != folder:
            shutil.rmtree(old, ignore_errors=True)


def load_checkpoint(
    run: Any, rundir: rd.RunDir, env: Any
) -> tuple[BaseAlgorithm, TrainState, Path]:
    """The model, counters and folder of the last checkpoint (``CheckpointError`` naming what
    is wrong). Reads only: the checkpoint's best model is checked here and put back into the
    run by :func:`restore_best_model` once the resume checks have passed."""
    pointer = rundir.checkpoint_dir / CHECKPOINT_STATE
    try:
        data = rd.read_json(pointer)
        if data.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"format {data.get('format')!r}, expected {CHECKPOINT_FORMAT!r}")
        state = TrainState(**data["state"])
        folder = rundir.checkpoint_dir / data["folder"]
        model = load_model(run, folder / "model.zip", env=env)
        if getattr(model, "replay_buffer", None) is not None:
            sb3_io.load_replay_buffer(model, folder, trust=run.trust_pickles)
        best = folder / rundir.model_path("best", ".zip").name
        if best.exists() and not run.trust_pickles:
            sb3_io.custom_objects(best, reference_model(run))
    except CheckpointError:
        raise
    except (OSError, KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{pointer}: cannot resume from this checkpoint: {err}") from None
    return model, state, folder


def restore_best_model(rundir: rd.RunDir, folder: Path) -> None:
    """The best model as of the checkpoint in ``folder`` (a best model saved after it belongs
    to the lost part of the run)."""
    best = rundir.model_path("best", ".zip")
    if (folder / best.name).exists():
        with rd.atomic_path(best) as tmp:
            shutil.copyfile(folder / best.name, tmp)
    else:
        best.unlink(missing_ok=True)


# ----------------------------------------------------------------------------- the learner
class SB3Learner:
    """An SB3 (or sbx) algorithm behind :class:`rllab3.runner.Runner`: plain ``model.learn``
    with callbacks that report to the Runner."""

    unit = "step"
    selects_by_evaluation = True
    budget_key = "algo.total_timesteps"

    def __init__(self, run: Any) -> None:
        self.run = run
        self.budget = run.algo.total_timesteps
        self.resume_slack = 0
        self.state = TrainState()
        self.folder: Path | None = None
        if backend_of(run.algo) is Backend.sbx:  # JAX's thread pool on the job's cores
            confine_to_cpus(run.threads)
        self.env = make_train_env(run.env, run.algo.n_envs)

    def build(self, ctx: Any) -> None:
        self.model = build_model(self.run, self.env, seed=self.run.seed)

    def restore(self, ctx: Any) -> Counters | None:
        if not (ctx.rundir.checkpoint_dir / CHECKPOINT_STATE).exists():
            return None  # a resume before the first checkpoint: a fresh start
        model, state, self.folder = load_checkpoint(self.run, ctx.rundir, self.env)
        # Wrapped into numpy's seed range (identical for every sum below 2**32).
        model.set_random_seed((self.run.seed + model.num_timesteps) % (MAX_SEED + 1))
        self.resume_slack = getattr(model, "n_steps", 0) * model.n_envs  # PPO's last rollout
        self.model, self.state = model, state
        return Counters(
            episodes=state.episodes,
            timesteps=int(model.num_timesteps),
            loss_rows=state.loss_rows,
            evaluations=state.evaluations,
            train_time_s=state.train_time_s,
        )

    def after_restore(self, ctx: Any) -> None:
        restore_best_model(ctx.rundir, self.folder)

    def save_checkpoint(self, ctx: Any) -> None:
        clock, state, c = ctx.clock, self.state, ctx.counters
        state.episodes, state.loss_rows, state.evaluations = c.episodes, c.loss_rows, c.evaluations
        state.train_time_s = c.train_time_s
        state.learn_time_s = self._learn_time_before + clock.total()
        state.selection_time_s = self._selection_time_before + clock.paused_s.get("selection", 0)
        save_checkpoint(self.model, ctx.rundir, state)

    def learn(self, ctx: Any) -> None:
        model, state, algo = self.model, self.state, self.run.algo
        start_timesteps = model.num_timesteps
        losses = LossesWriter(ctx, state)
        # No TensorBoard format here: the Runner writes the same tags for every algorithm.
        model.set_logger(Logger(folder=None, output_formats=[losses]))
        for key, value in state.pending_train_values.items():
            model.logger.record(key, value)
        self._learn_time_before = state.learn_time_s
        self._selection_time_before = state.selection_time_s
        stop = StopOnRequest(ctx)
        callbacks = CallbackList(
            [
                TrainTimesteps(losses),
                EpisodeLog(ctx),
                ModelSelection(ctx, state),
                Checkpointer(ctx),
                stop,
            ]
        )
        try:
            model.learn(
                total_timesteps=max(algo.total_timesteps - start_timesteps, 0),
                callback=callbacks,
                log_interval=algo.log_interval,
                reset_num_timesteps=not ctx.resumed or start_timesteps == 0,
            )
            self._learn_time = ctx.clock.total()
            self._selection_time = ctx.clock.paused_s.get("selection", 0.0)
            if not stop.stopped:  # learn ended with a train(): the last update is at the last step
                losses.train_timesteps = model.num_timesteps
            model.logger.dump(model.num_timesteps)  # the last update's values (SB3 dumps before)
            ctx.counters.timesteps = int(model.num_timesteps)
            if stop.stopped:
                ctx.checkpoint()
        finally:
            model.logger.close()
            self.env.close()

    def save_models(self, ctx: Any) -> None:
        final_path = ctx.rundir.model_path("final", ".zip")
        best_path = ctx.rundir.model_path("best", ".zip")
        with rd.atomic_path(final_path) as tmp:
            sb3_io.save_model(self.model, tmp)
        if not best_path.exists():  # no selection evaluation ran (budget < eval_freq)
            with rd.atomic_path(best_path) as tmp:
                shutil.copyfile(final_path, tmp)

    def test_actor(self, ctx: Any, which: str) -> Callable[[np.ndarray], np.ndarray]:
        if which == "final":
            return deterministic_actor(self.model)
        return deterministic_actor(load_model(self.run, ctx.rundir.model_path("best", ".zip")))

    def summary(self, ctx: Any) -> dict[str, Any]:
        state = self.state
        return {
            "backend": backend_of(self.run.algo).value,
            "learn_time_s": self._learn_time_before + self._learn_time,
            "selection_time_s": self._selection_time_before + self._selection_time,
            "selection_evaluations": state.evaluations,
            "best_timesteps": state.best_timesteps,
            "best_selection_return": (
                state.best_return if math.isfinite(state.best_return) else None
            ),
        }
