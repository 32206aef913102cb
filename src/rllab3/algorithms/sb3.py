"""Every SB3 algorithm (sbx's where it has one): the model built from the config, plain
``model.learn``, and callbacks that report to the Runner (:mod:`.sb3_callbacks`).

Training is plain SB3: ``PPO("MlpPolicy", Monitor(env), seed=seed, device="cpu", **algo)``
with the arguments of ``conf/algo/<name>.yaml`` (``algo.n_envs`` > 1: SB3's ``make_vec_env``;
``env.normalize``, ``env.frame_stack``: its ``VecNormalize``, ``VecFrameStack``, whose
statistics are saved beside each model: :mod:`.sb3_envs`), so the zips load with plain SB3.
Selection evaluation ``k`` uses the initial states of ``seed + SELECTION_SEED + k`` and the
test ``seed + eval.seed``: selection never sees the test episodes. Resuming restores the
model, the replay buffer, VecNormalize's statistics, the best model and the counters and
continues SB3's training, reseeded with ``seed + timesteps`` (not bit-identical: SB3 keeps no
env or RNG state). Model zips and replay buffers are read without unpickling (:mod:`.sb3_io`)
unless ``trust_pickles=true``. What ``losses.csv``'s ``loss`` is per algorithm, and the timing
columns: docs/algorithms.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.preprocessing import is_image_space

from rllab3 import rundir as rd
from rllab3.algorithms import sb3_io, sb3_resume
from rllab3.algorithms.contrib import check_env as check_contrib_env
from rllab3.algorithms.contrib import contrib_actor
from rllab3.algorithms.sb3_callbacks import (
    CandidateEpisodes,
    Checkpointer,
    EpisodeLog,
    LearnStopped,
    LossesWriter,
    ModelSelection,
    OnPolicyDumps,
    SB3State,
    StopOnRequest,
    TrainTimesteps,
    collects_rollouts,
)
from rllab3.algorithms.sb3_config import (
    Backend,
    algo_class,
    backend_of,
    make_action_noise,
    sb3_kwargs,
)
from rllab3.algorithms.sb3_envs import (
    DEFAULT_GAMMA,
    VecObservation,
    copy_model,
    frozen_observation,
    make_train_env,
    restore_normalization,
    save_normalization,
    saved_observation,
    stats_path,
)
from rllab3.checkpoint import CheckpointError
from rllab3.config import MAX_SEED, ConfigError
from rllab3.envs import env_spaces
from rllab3.evaluation import VecObserved
from rllab3.messages import first_line
from rllab3.run_context import Counters, RunContext
from rllab3.threads import confine_to_cpus

CHECKPOINT_STATE = rd.SB3_CHECKPOINT_POINTER
CHECKPOINT_FORMAT = "rllab3-sb3-checkpoint/1"


# ----------------------------------------------------------------------------- the model
def train_env(run: Any) -> Any:
    """The training env of the run (:func:`.sb3_envs.make_train_env`): ``algo.n_envs`` envs
    (the model's seed seeds env ``i`` with ``seed + i``, as SB3 does), VecNormalize with the
    algorithm's ``gamma``, VecFrameStack."""
    return make_train_env(run.env, run.algo.n_envs, getattr(run.algo, "gamma", DEFAULT_GAMMA))


def build_model(run: Any, env: Any, seed: int | None) -> BaseAlgorithm:
    """The SB3 (or sbx) model of the validated config (also used by validation, on a spare
    env); ``algo.action_noise`` becomes SB3's noise object for the env's action space."""
    algo = run.algo
    cls = algo_class(algo, run.threads)
    kwargs = sb3_kwargs(algo)
    if hasattr(algo, "action_noise"):
        kwargs["action_noise"] = make_action_noise(algo.action_noise, env.action_space)
    return cls(algo.policy, env, seed=seed, device="cpu", verbose=0, **kwargs)


def deterministic_actor(
    model: BaseAlgorithm, observation: VecObservation | None = None
) -> Callable[[np.ndarray], np.ndarray]:
    """``act(obs_batch)`` for ``rllab3.evaluation``: SB3's deterministic ``predict``, its
    observations through ``observation``'s VecEnv wrappers (normalised, stacked) if any (with
    MaskablePPO's masks, RecurrentPPO's LSTM state: :mod:`.contrib`, which refuses wrappers)."""
    contrib_act = contrib_actor(model)
    if contrib_act is not None:
        return contrib_act

    def act(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    actor = fixed_batch_shapes(act) if type(model).__module__.split(".")[0] == "sbx" else act
    return actor if observation is None else VecObserved(actor, observation.wrap)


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
    env = train_env(run)
    try:
        return build_model(run, env, seed=None)
    finally:
        env.close()


def load_model(
    run: Any,
    path: Path,
    env: Any = None,
    reference: BaseAlgorithm | None = None,
    force_reset: bool = True,
) -> BaseAlgorithm:
    """A model zip of this run, loaded without unpickling (SB3's loader with trust_pickles);
    its config-dependent entries come from ``reference`` (a model of the same config, e.g.
    the one that trained), else from one built for the purpose."""
    return sb3_io.load_model(
        algo_class(run.algo, run.threads),
        path,
        (lambda: reference) if reference is not None else (lambda: reference_model(run)),
        env=env,
        trust=run.trust_pickles,
        force_reset=force_reset,
    )


def load_actor(
    run: Any, rundir: rd.RunDir, which: str, trust: bool = False
) -> Callable[[np.ndarray], np.ndarray]:
    """The deterministic policy of a run's ``best`` / ``final`` model zip (with the VecNormalize
    statistics saved beside it)."""
    path = rundir.model_path(which, ".zip")
    # The command's --trust, never the trust_pickles of the run's own config.yaml.
    model = load_model(dataclasses.replace(run, trust_pickles=trust), path)
    return deterministic_actor(model, saved_observation(run.env, path))


def check_config(run: Any) -> None:
    """The registry's check for SB3 algorithms (``sb3_config``'s docstring, steps 1-3): the
    class (sbx: installed? JAX pinned before its first import), the argument and class names
    with the precise key in the message; VecNormalize of image observations; what an
    sb3-contrib class needs of the env (MaskablePPO: action masks). What SB3's constructor
    itself refuses is found where the model is built: :func:`build_checked`."""
    cls = algo_class(run.algo, run.threads)
    sb3_kwargs(run.algo)
    if run.env.normalize.obs and is_image_space(env_spaces(run.env)[0]):
        raise ConfigError(
            "env.normalize.obs",
            f"got true, expected false: {run.env.id} observes images, which SB3's CNN "
            "policies scale themselves (VecNormalize is for vector observations)",
        )
    check_contrib_env(cls, run.env)


def build_checked(run: Any, env: Any, seed: int | None) -> BaseAlgorithm:
    """:func:`build_model`, whatever SB3 refuses (an assertion, a shape it cannot build) as one
    :class:`ConfigError` line."""
    try:
        return build_model(run, env, seed)
    except ConfigError:
        raise
    except (AssertionError, ValueError, TypeError, KeyError, RuntimeError) as err:
        library = "sbx" if backend_of(run.algo) is Backend.sbx else "stable-baselines3"
        raise ConfigError(
            "algo",
            f"{library} refused these {algo_class(run.algo).__name__} arguments: "
            f"{first_line(err, None)}",
        ) from None


def check_build(run: Any) -> None:
    """Pre-flight of a sweep's setting (its jobs build their own models elsewhere): the model
    built as training builds it, on a spare env."""
    env = train_env(run)
    try:
        build_checked(run, env, seed=None)
    finally:
        env.close()


# ----------------------------------------------------------------------------- bookkeeping
# The Counters a checkpoint's "state" carries beside SB3State's fields (timesteps: the model's).
SAVED_COUNTERS = ("episodes", "train_time_s", "evaluations", "loss_rows")


# ----------------------------------------------------------------------------- checkpoints
def save_checkpoint(
    model: BaseAlgorithm, rundir: rd.RunDir, state: SB3State, counters: Counters
) -> None:
    """``checkpoints/sb3_<steps>/`` (model, SAC's replay buffer, best model), then the pointer.

    ``sb3_latest.json`` is written last and names the complete directory, so a crash while
    saving leaves the previous checkpoint in force.
    """
    root = rundir.checkpoint_dir
    folder = root / f"sb3_{model.num_timesteps}"
    folder.mkdir(parents=True, exist_ok=True)
    with rd.atomic_path(folder / "model.zip") as tmp:
        sb3_io.save_model(model, tmp)
    save_normalization(model, folder / "model.zip")
    if getattr(model, "replay_buffer", None) is not None:
        sb3_io.save_replay_buffer(model.replay_buffer, folder)
    sb3_resume.save(model, folder)
    best = rundir.model_path("best", ".zip")
    if best.exists():
        copy_model(best, folder / best.name)
    state.pending_train_values = {  # ints stay ints: losses.csv writes 10, not 10.0
        k: int(v) if isinstance(v, int | np.integer) else float(v)
        for k, v in model.logger.name_to_value.items()
        if k.startswith("train/")
    }
    rd.atomic_write_json(
        root / CHECKPOINT_STATE,
        {
            "format": CHECKPOINT_FORMAT,
            "folder": folder.name,
            "timesteps": model.num_timesteps,
            "state": {
                **{name: getattr(counters, name) for name in SAVED_COUNTERS},
                **dataclasses.asdict(state),
            },
        },
    )
    for old in root.glob("sb3_*"):
        if old.is_dir() and old != folder:
            shutil.rmtree(old, ignore_errors=True)


def load_checkpoint(
    run: Any, rundir: rd.RunDir, env: Any
) -> tuple[BaseAlgorithm, SB3State, Counters, Path, Any]:
    """The model, state, counters, folder and run state (:mod:`sb3_resume`; None in an older
    checkpoint) of the last checkpoint (``CheckpointError`` naming what is wrong). Reads only:
    the checkpoint's best model is checked here and put back into the run by
    :func:`restore_best_model` once the resume checks have passed."""
    pointer = rundir.checkpoint_dir / CHECKPOINT_STATE
    try:
        data = rd.read_json(pointer)
        if data.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"format {data.get('format')!r}, expected {CHECKPOINT_FORMAT!r}")
        saved = dict(data["state"])
        counted = {name: saved.pop(name) for name in SAVED_COUNTERS}
        state = SB3State(**saved)
        folder = rundir.checkpoint_dir / data["folder"]
        model = load_model(run, folder / "model.zip", env=env, force_reset=False)
        restore_normalization(model, folder / "model.zip", run.env)
        if getattr(model, "replay_buffer", None) is not None:
            sb3_io.load_replay_buffer(model, folder, trust=run.trust_pickles)
        run_state = sb3_resume.load(folder)
        best = folder / rundir.model_path("best", ".zip").name
        if best.exists() and not run.trust_pickles:
            sb3_io.custom_objects(best, reference_model(run))
    except CheckpointError:
        raise
    except (OSError, KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{pointer}: cannot resume from this checkpoint: {err}") from None
    counters = Counters(timesteps=int(model.num_timesteps), **counted)
    return model, state, counters, folder, run_state


def restore_best_model(rundir: rd.RunDir, folder: Path) -> None:
    """The best model as of the checkpoint in ``folder`` (a best model saved after it belongs
    to the lost part of the run)."""
    best = rundir.model_path("best", ".zip")
    if (folder / best.name).exists():
        copy_model(folder / best.name, best)
    else:
        best.unlink(missing_ok=True)
        stats_path(best).unlink(missing_ok=True)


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
        self.state = SB3State()
        self.folder: Path | None = None
        self.model: BaseAlgorithm | None = None
        if backend_of(run.algo) is Backend.sbx:  # JAX's thread pool on the job's cores
            confine_to_cpus(run.threads)
        self.env = train_env(run)

    def construct(self) -> None:
        """Build the model that trains (:func:`build_checked`: a ``ConfigError`` for what SB3
        refuses), ahead of :meth:`build`: a single run's pre-flight does, before anything is
        written. SB3 seeds every global RNG as it builds; their states after it are kept, so
        training starts from them whenever it starts."""
        self.model = build_checked(self.run, self.env, seed=self.run.seed)
        self._rng_after_build = global_rng_states()

    def build(self, ctx: RunContext) -> None:
        if self.model is None:
            self.construct()
        set_global_rng_states(self._rng_after_build)

    def restore(self, ctx: RunContext) -> Counters | None:
        if not (ctx.rundir.checkpoint_dir / CHECKPOINT_STATE).exists():
            return None  # a resume before the first checkpoint: a fresh start
        model, state, counters, self.folder, run_state = load_checkpoint(
            self.run, ctx.rundir, self.env
        )
        why = sb3_resume.resume(self.run, model, run_state)
        if why is not None:  # continue, reseeded (wrapped into numpy's seed range)
            print(f"rllab3: notice: resume continues, not exactly: {why}", file=sys.stderr)
            model._last_obs = None  # SB3 resets the env as learn starts
            model.set_random_seed((self.run.seed + model.num_timesteps) % (MAX_SEED + 1))
        self.resume_slack = getattr(model, "n_steps", 0) * model.n_envs  # PPO's last rollout
        if not collects_rollouts(model):  # ARS's last update: all its candidates' episodes
            self.resume_slack = sys.maxsize
        self.model, self.state = model, state
        return counters

    def after_restore(self, ctx: RunContext) -> None:
        restore_best_model(ctx.rundir, self.folder)

    def save_checkpoint(self, ctx: RunContext) -> None:
        clock, state = ctx.clock, self.state
        state.learn_time_s = self._learn_time_before + clock.total()
        state.selection_time_s = self._selection_time_before + clock.paused_s.get("selection", 0)
        save_checkpoint(self.model, ctx.rundir, state, ctx.counters)

    def learn(self, ctx: RunContext) -> None:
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
        on_policy = isinstance(model, OnPolicyAlgorithm)
        callbacks = CallbackList(
            [
                TrainTimesteps(losses),
                EpisodeLog(ctx) if collects_rollouts(model) else CandidateEpisodes(ctx, losses),
                ModelSelection(ctx, state, self.selection_actor),
                Checkpointer(ctx),
                stop,
                *([OnPolicyDumps(algo.log_interval)] if on_policy else []),
            ]
        )
        try:
            with contextlib.suppress(LearnStopped):  # ARS's way to stop (StopOnRequest)
                model.learn(
                    total_timesteps=max(algo.total_timesteps - start_timesteps, 0),
                    callback=callbacks,
                    log_interval=None if on_policy else algo.log_interval,
                    reset_num_timesteps=not ctx.resumed or start_timesteps == 0,
                )
            self._learn_time = ctx.clock.total()
            self._selection_time = ctx.clock.paused_s.get("selection", 0.0)
            if not stop.stopped:  # learn ended with a train(): the last update is at the last step
                losses.train_timesteps = model.num_timesteps
                model.logger.dump(model.num_timesteps)  # its values (SB3 dumps before a train)
            # stopped: the values not yet written go into the checkpoint, and the resumed run
            # writes them where the uninterrupted one does
            ctx.counters.timesteps = int(model.num_timesteps)
            if stop.stopped:
                ctx.checkpoint()
        finally:
            model.logger.close()
            self.env.close()

    def selection_actor(self, model: BaseAlgorithm) -> Callable[[np.ndarray], np.ndarray]:
        """Model selection's policy: the training env's statistics frozen at the evaluation."""
        return deterministic_actor(model, frozen_observation(model, self.run.env))

    def save_models(self, ctx: RunContext) -> None:
        final_path = ctx.rundir.model_path("final", ".zip")
        best_path = ctx.rundir.model_path("best", ".zip")
        with rd.atomic_path(final_path) as tmp:
            sb3_io.save_model(self.model, tmp)
        save_normalization(self.model, final_path)
        if not best_path.exists():  # no selection evaluation ran (budget < eval_freq)
            copy_model(final_path, best_path)

    def test_actor(self, ctx: RunContext, which: str) -> Callable[[np.ndarray], np.ndarray]:
        if which == "final":
            return self.selection_actor(self.model)
        best = ctx.rundir.model_path("best", ".zip")
        model = load_model(self.run, best, reference=self.model)
        return deterministic_actor(model, saved_observation(self.run.env, best))

    def summary(self, ctx: RunContext) -> dict[str, Any]:
        state = self.state
        return {
            "backend": backend_of(self.run.algo).value,
            "learn_time_s": self._learn_time_before + self._learn_time,
            "selection_time_s": self._selection_time_before + self._selection_time,
            "selection_evaluations": ctx.counters.evaluations,
            "best_timesteps": state.best_timesteps,
            "best_selection_return": (
                state.best_return if math.isfinite(state.best_return) else None
            ),
        }


def global_rng_states() -> tuple[Any, ...]:
    """Python's, numpy's global and torch's RNG states (what SB3's seeding sets)."""
    import random

    import torch

    return random.getstate(), np.random.get_state(), torch.get_rng_state()


def set_global_rng_states(states: tuple[Any, ...]) -> None:
    import random

    import torch

    python, numpy, torch_state = states
    random.setstate(python)
    np.random.set_state(numpy)
    torch.set_rng_state(torch_state)
