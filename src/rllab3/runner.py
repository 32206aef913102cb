"""The Runner: what every run needs, around one small learner (an algorithm plugin).

A run, whatever the algorithm::

    seed python, numpy, torch                       seed_everything
    build the learner, or restore its checkpoint    Learner.build / Learner.restore
      (resuming: check the budget, drop the CSV rows written after the checkpoint)
    learn: the Runner's loop over Learner.train_step  (budget, checkpoint schedule, stop flag:
      (SB3 keeps its own loop: Learner.learn)          train_episodes), reporting to the Runner:
      each finished training episode                  ctx.episode(...)   -> rewards.csv
      each update's losses                            ctx.losses(...)    -> losses.csv
      each model-selection evaluation                 ctx.evaluation(...) -> evaluations.csv
      and asks at its safe points                     ctx.checkpoint_due() / ctx.stopping
      (a tuning trial's job: the moving average or each evaluation to its trial;
       the pruner's stop ends the run as ``pruned``)  IntermediateReporter
    checkpoint on schedule and on a stop request    Learner.save_checkpoint
    save the best and the final model               Learner.save_models
    test the selected model (and the other)         Learner.test_actor + rllab3.evaluation
    write the summary                               summary.json

The Runner owns the CSV logs, the progress display, the trackers (``rllab3.tracking``:
TensorBoard, MLflow, W&B, each given every row the CSVs get), the clock, the stop flag
(SIGINT/SIGTERM, and the scheduler's warning signal in a SLURM job), the checkpoint schedule,
the test phase and the summary, and the loop's shell of an episodic learner (REINFORCE alone or
in a lockstep group: :func:`train_episodes`); a learner owns its model, its update and its
checkpoint files.
Every hook is called once per episode, update or evaluation, never per env step, so a learner's
hot loop pays nothing for them. This module sits below the algorithms: it imports none.
"""

from __future__ import annotations

import contextlib
import random
import signal
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError
from rllab3.evaluation import Actor, TestStopped, evaluate_policy, test_summary
from rllab3.progress import Progress
from rllab3.tracking import Tracking, trackers, warn

RECENT_EPISODES = 100  # the window of the progress display's mean return (SB3's ep_rew_mean)


def seed_everything(seed: int) -> None:
    """Seed python's, numpy's global and torch's RNGs: what SB3's ``set_random_seed`` does
    (without importing SB3 for a REINFORCE run; a test checks the two agree)."""
    import torch

    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


# ----------------------------------------------------------------------------- the counters
@dataclass
class Counters:
    """What the Runner counts; a checkpoint carries it, so a resumed run continues the count."""

    episodes: int = 0  # rows of rewards.csv
    timesteps: int = 0  # env steps
    loss_rows: int = 0  # rows of losses.csv
    evaluations: int = 0  # rows of evaluations.csv
    train_time_s: float = 0.0  # training wall time so far (checkpoints and selection apart)
    recent_returns: deque = field(default_factory=lambda: deque(maxlen=RECENT_EPISODES))


class Stopwatch:
    """Wall time with the time inside :meth:`paused` blocks counted apart (plus an offset:
    the time of the run before it was resumed)."""

    def __init__(self, offset: float = 0.0) -> None:
        self.offset = offset
        self.start()

    def start(self) -> None:
        self._t0 = time.perf_counter()
        self.paused_s: dict[str, float] = {}

    def total(self) -> float:
        """All wall time since :meth:`start` (paused blocks included, offset not)."""
        return time.perf_counter() - self._t0

    def elapsed(self) -> float:
        """Training time so far: the offset plus everything but the paused blocks."""
        return self.offset + self.total() - sum(self.paused_s.values())

    @contextlib.contextmanager
    def paused(self, what: str) -> Iterator[None]:
        t = time.perf_counter()
        try:
            yield
        finally:
            self.paused_s[what] = self.paused_s.get(what, 0.0) + time.perf_counter() - t


# ----------------------------------------------------------------------------- the plugin
class Learner(Protocol):
    """One algorithm behind the Runner (``rllab3.registry`` names each one's class).

    It trains through ``train_step(ctx)`` (one episode and its update; the Runner's
    :func:`train_episodes` runs the loop around it, as SB3's ``OnPolicyAlgorithm.learn`` calls
    ``PPO.train``) or, an SB3 learner keeping SB3's own ``learn`` loop, ``learn(ctx)``.
    ``unit`` is what ``budget`` counts (``"episode"`` or ``"step"``), ``budget_key`` the config
    key that sets it. ``resume_slack``: how far past the budget a checkpoint may legitimately be
    (PPO's last rollout). ``selects_by_evaluation``: the best model is chosen by evaluations
    during training (``evaluations.csv``), not by training returns.
    """

    unit: str
    budget: int
    budget_key: str
    resume_slack: int
    selects_by_evaluation: bool

    def build(self, ctx: RunContext) -> None:
        """A fresh model."""

    def restore(self, ctx: RunContext) -> Counters | None:
        """The model as of the run's checkpoint and the Runner's counters saved with it
        (None: there is no checkpoint; raise ``CheckpointError`` for a bad one). Reads only:
        files are put back by :meth:`after_restore`, once the Runner's checks have passed."""

    def after_restore(self, ctx: RunContext) -> None:
        """Put back what the checkpoint holds for the run directory (e.g. the best model)."""

    def train_step(self, ctx: RunContext) -> None:
        """One training episode and its update, reported through ``ctx`` (or, instead, ``learn``:
        train until the budget is reached or ``ctx.stopping``)."""

    def save_checkpoint(self, ctx: RunContext) -> None:
        """Everything the next step depends on, and ``ctx.counters``, into the checkpoint."""

    def save_models(self, ctx: RunContext) -> None:
        """``best_model`` and ``final_model`` into the run directory."""

    def test_actor(self, ctx: RunContext, which: str) -> Actor:
        """The deterministic test-time policy of the ``best`` or ``final`` model."""

    def summary(self, ctx: RunContext) -> dict[str, Any]:
        """The algorithm's own summary.json fields."""


class IntermediateReporter(Protocol):
    """Where a tuning trial's job reports how it is doing (``rllab3.tuning.trial``; the Runner
    never imports Optuna). ``every``: episodes between reports of the training return's moving
    average (learners that select by evaluation report each evaluation instead)."""

    every: int

    def report(self, progress: int, value: float) -> bool:
        """``value`` after ``progress`` episodes (or env steps); True: prune the run now."""


# ----------------------------------------------------------------------------- the loop's shell
def train_episodes(
    ctxs: list[RunContext], train_round: Callable[[list[RunContext]], list[RunContext]]
) -> None:
    """The loop around an episodic learner, one run or a lockstep group (SB3 keeps its own):
    until the budget or a stop request, ``train_round(live)`` trains each live run's next
    episode and returns the runs still live (a failed or pruned one leaves); checkpoints when
    the schedule says so (the runs share their episode count)."""
    live = list(ctxs)
    while live and live[0].counters.episodes < live[0].learner.budget:
        live = train_round(live)
        if not live:
            return
        if live[0].checkpoint_due():
            for ctx in live:
                ctx.checkpoint()
        if live[0].stopping:
            return  # the Runner checkpoints each run


def _single(learner: Learner) -> Callable[[list[RunContext]], list[RunContext]]:
    def train_round(live: list[RunContext]) -> list[RunContext]:
        learner.train_step(live[0])
        return live

    return train_round


# ----------------------------------------------------------------------------- the context
class RunContext:
    """What a learner reports to and asks of the Runner while it learns."""

    def __init__(
        self, run: Any, rundir: rd.RunDir, learner: Learner, stop_requested: Callable[[], bool]
    ) -> None:
        self.run, self.rundir, self.learner = run, rundir, learner
        self.counters = Counters()
        self.clock = Stopwatch()
        self.resumed = False
        self._stop_requested = stop_requested
        self._checkpointed_at: tuple[int, int] | None = None
        self._rewards: rd.CsvLog | None = None
        self._losses: rd.CsvLog | None = None
        self._evaluations: rd.CsvLog | None = None
        self.tracking: Tracking | None = None  # logger=none: no tracker
        self.tracking_group: str | None = None  # a sweep's <experiment>/<time>
        self.progress: Progress | None = None
        self._shown_timesteps = 0  # env steps the progress display has counted
        self.show_progress = True  # False: a group's runs share one display
        self._due_checked_at = 0  # env steps at the last checkpoint_due() (step learners)
        self.reporter: IntermediateReporter | None = None  # a tuning trial's job only
        self.pruned = False  # the trial's pruner stopped this run

    # ---- asked by the learner at its safe points
    @property
    def stopping(self) -> bool:
        """A stop was requested (SIGINT/SIGTERM/the scheduler) or the trial's pruner stopped the
        run: end ``learn`` now."""
        return self.pruned or self._stop_requested()

    def checkpoint_due(self) -> bool:
        """The checkpoint schedule (``checkpoint.every_episodes`` / ``every_steps``) says now."""
        c, cfg = self.counters, self.run.checkpoint
        if self.learner.unit == "episode":
            return c.episodes % cfg.every_episodes == 0
        # The first call at or past each multiple (steps advance by the number of envs).
        before, self._due_checked_at = self._due_checked_at, c.timesteps
        return c.timesteps // cfg.every_steps > before // cfg.every_steps

    def checkpoint(self) -> None:
        """Checkpoint now (its time is not training time)."""
        with self.clock.paused("checkpoint"):
            self.counters.train_time_s = self.clock.elapsed()
            self.flush_logs()  # the files hold every row the checkpoint counts
            self.learner.save_checkpoint(self)
        self._checkpointed_at = (self.counters.episodes, self.counters.timesteps)

    # ---- reported by the learner
    def episode(self, episode_return: float, length: int, timesteps: int, **shown: Any) -> None:
        """A finished training episode: its ``rewards.csv`` row, progress, the trackers.
        ``timesteps``: the env steps after it; ``shown``: more numbers for the progress line."""
        c = self.counters
        steps = timesteps - self._shown_timesteps
        self._shown_timesteps = c.timesteps = timesteps
        wall = self.clock.elapsed()
        self._rewards.write(
            {
                "episode": c.episodes,
                "timesteps": timesteps,
                "return": episode_return,
                "length": length,
                "wall_time_s": round(wall, 4),
            }
        )
        c.episodes += 1
        c.recent_returns.append(episode_return)
        tracking = self.tracking
        if tracking is not None and tracking.episode(
            c.episodes - 1, timesteps, episode_return, length
        ):
            tracking.send(c.episodes - 1, timesteps, self._tracked_progress(wall))
        # np.mean over the deque costs more than the row: only for a display that shows it
        displayed = self.progress.mode != "off"
        mean_return = float(np.mean(c.recent_returns)) if displayed else None
        if self.learner.unit == "episode":
            self.progress.update(1, env_steps=steps, mean_return=mean_return, **shown)
        else:
            self.progress.update(steps, env_steps=steps, mean_return=mean_return, **shown)
        reporter, by_evaluation = self.reporter, self.learner.selects_by_evaluation
        if reporter is not None and not by_evaluation and c.episodes % reporter.every == 0:
            progress = c.episodes if self.learner.unit == "episode" else timesteps
            self._judge(progress, float(np.mean(c.recent_returns)))

    def losses(self, row: dict[str, Any]) -> None:
        """One ``losses.csv`` row: ``timesteps``, ``loss`` and any further columns (fixed by
        the first row written; a resumed run keeps its file's header). ``update`` is added."""
        row = {"update": self.counters.loss_rows, **row}
        if self._losses is None:
            header = _csv_header(self.rundir.file(rd.LOSSES)) if self.resumed else None
            self._losses = self.rundir.csv(rd.LOSSES, header or list(row))
        self._losses.write({k: v for k, v in row.items() if k in self._losses.fieldnames})
        if self.tracking is not None:
            self.tracking.losses(self.counters.loss_rows, int(row["timesteps"]), row)
        self.counters.loss_rows += 1

    def evaluation(
        self, timesteps: int, returns: np.ndarray, lengths: np.ndarray, best: bool
    ) -> None:
        """One model-selection evaluation: its ``evaluations.csv`` row and the trackers."""
        if self._evaluations is None:
            self._evaluations = self.rundir.csv(rd.EVALUATIONS, rd.EVALUATION_FIELDS)
        mean, std, length = float(np.mean(returns)), float(np.std(returns)), float(np.mean(lengths))
        self._evaluations.write(
            {
                "evaluation": self.counters.evaluations,
                "timesteps": timesteps,
                "return_mean": mean,
                "return_std": std,
                "length_mean": length,
                "best": best,
            }
        )
        if self.tracking is not None:
            shown = {
                "eval/mean_reward": mean,
                "eval/std_reward": std,
                "eval/mean_ep_length": length,
            }
            self.tracking.evaluation(
                self.counters.evaluations, timesteps, {**shown, "eval/best": best}
            )
        self.counters.evaluations += 1
        if self.reporter is not None and self.learner.selects_by_evaluation:
            self._judge(timesteps, mean)

    def _judge(self, progress: int, value: float) -> None:
        """Report to the trial (until pruned) and stop if its pruner says so."""
        if not self.pruned and self.reporter is not None:
            self.pruned = self.reporter.report(progress, value)

    # ---- the Runner's own
    def open_logs(self) -> None:
        unit = self.learner.unit
        start = self.counters.episodes if unit == "episode" else self.counters.timesteps
        self._shown_timesteps = self._due_checked_at = self.counters.timesteps
        line_every = getattr(self.run.algo, "log_every", None) if unit == "episode" else None
        mode = self.run.progress.value if self.show_progress else "off"
        self.progress = Progress(
            self.learner.budget, unit, mode, line_every=line_every, start=start
        )
        self._rewards = self.rundir.csv(rd.REWARDS, rd.REWARD_FIELDS)
        if self.learner.selects_by_evaluation:  # the file exists even before its first row
            self._evaluations = self.rundir.csv(rd.EVALUATIONS, rd.EVALUATION_FIELDS)
        if trackers(self.run.logger):
            self.tracking = Tracking(self.run, self.rundir, self.tracking_group)
            self.tracking.open(self.rundir.read_config(), self.resumed)

    def flush_logs(self) -> None:
        for log in (self._rewards, self._losses, self._evaluations):
            if log is not None:
                log.flush()

    def close_logs(self) -> None:
        if self.progress is not None:
            self.progress.close()
        for log in (self._rewards, self._losses, self._evaluations):
            if log is not None:
                log.close()
        if self.tracking is not None:  # what is buffered, and where the run stands
            c = self.counters
            progress = self._tracked_progress(self.clock.elapsed()) if c.episodes else None
            self.tracking.send(c.episodes - 1, c.timesteps, progress)

    def _tracked_progress(self, wall: float) -> dict[str, float]:
        """What the trackers get once per send: SB3's ``ep_rew_mean`` and ``fps``."""
        c = self.counters
        return {
            "rollout/ep_rew_mean": float(np.mean(c.recent_returns)),
            "time/fps": c.timesteps / max(wall, 1e-9),
        }

    def finish_tracking(self, summary: dict[str, Any]) -> None:
        """After summary.json: the trackers get it, the run's files, and end their runs."""
        tracking, self.tracking = self.tracking, None
        if tracking is not None:
            warn(tracking.finish(summary))

    @property
    def checkpointed_now(self) -> bool:
        return self._checkpointed_at == (self.counters.episodes, self.counters.timesteps)


def _csv_header(path: Path) -> list[str] | None:
    import csv

    if not path.exists() or path.stat().st_size == 0:
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        return next(csv.reader(fh), None)


# ----------------------------------------------------------------------------- the stop flag
class Stopped(Exception):
    """Raised by :meth:`StopFlag.check` at a safe point once a stop was requested."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class StopFlag:
    """Set by SIGINT/SIGTERM (and the scheduler's warning signal); a second signal stops now.
    ``announce``: say so on stderr when the first signal comes (the Runner's runs do)."""

    def __init__(self, announce: bool = True) -> None:
        self.signum: int | None = None
        self.announce = announce

    def __call__(self) -> bool:
        return self.signum is not None

    def check(self) -> None:
        """A safe point of work that has no checkpoint (the report): stop here if asked."""
        if self.signum is not None:
            raise Stopped(self.signum)

    def handler(self, signum: int, _frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        if not self.announce:
            return
        print(
            f"\nrllab3: {signal.Signals(signum).name} received, stopping at the next safe "
            "point (checkpoint first)...",
            file=sys.stderr,
            flush=True,
        )

    @contextlib.contextmanager
    def installed(self, signals: list[int]) -> Iterator[StopFlag]:
        previous = {s: signal.signal(s, self.handler) for s in signals}
        try:
            yield self
        finally:
            for s, h in previous.items():
                signal.signal(s, h)


# ----------------------------------------------------------------------------- the run
class Runner:
    """Runs one learner in one run directory (already prepared and locked by the caller).

    ``resume``: continue from the run's checkpoint (a run with none starts afresh).
    ``stop_requested``: polled at the learner's safe points (the CLI's :class:`StopFlag`).
    """

    def __init__(
        self,
        run: Any,
        rundir: rd.RunDir,
        learner: Learner,
        resume: bool = False,
        stop_requested: Callable[[], bool] | None = None,
        tracking_group: str | None = None,
    ) -> None:
        self.run, self.rundir, self.learner, self.resume = run, rundir, learner, resume
        self.ctx = RunContext(run, rundir, learner, stop_requested or (lambda: False))
        self.ctx.tracking_group = tracking_group

    def identity(self) -> dict[str, Any]:
        run = self.run
        return {
            "algo": run.algo.name,
            "baseline": run.baseline.name,
            "env": run.env.name,
            "seed": run.seed,
        }

    def train(self) -> dict[str, Any]:
        """Train, save the models and test them; the summary's fields (no identity)."""
        self.begin()
        try:
            if hasattr(self.learner, "train_step"):
                train_episodes([self.ctx], _single(self.learner))
            else:  # SB3: its own learn loop, whose callbacks ask ctx
                self.learner.learn(self.ctx)
            self.end_learning()
        finally:
            self.ctx.close_logs()
        return self.finish()

    def begin(self) -> None:
        """Seed, build or restore the learner, open the logs, start the clock."""
        seed_everything(self.run.seed)
        self._start()
        self.ctx.open_logs()
        self.ctx.clock.start()

    def end_learning(self) -> None:
        """After ``learn``: a stopped run checkpoints (unless it just did); a pruned one is
        over and needs none."""
        if self.ctx.stopping and not self.ctx.pruned and not self.ctx.checkpointed_now:
            self.ctx.checkpoint()

    def finish(self) -> dict[str, Any]:
        """After ``learn`` (logs closed): save the models, test them, the summary's fields."""
        ctx, learner, run = self.ctx, self.learner, self.run
        c = ctx.counters
        c.train_time_s = ctx.clock.elapsed()
        counts = {
            "train_episodes": c.episodes,
            "train_timesteps": c.timesteps,
            "train_time_s": c.train_time_s,
        }
        if ctx.pruned:  # the tuner's verdict: not tested, never averaged by the report
            return {"status": "pruned", **counts}
        results = None
        if not ctx.stopping:
            with ctx.clock.paused("test"):  # a stop checkpoints after: not as training time
                learner.save_models(ctx)  # a stop request meanwhile: saved whole, then stop
                t_eval = time.perf_counter()
                results = None if ctx.stopping else self._test()
        if results is None:  # stopped while learning, saving or testing: resume tests again
            if not ctx.checkpointed_now:
                ctx.checkpoint()
            return {"status": "interrupted", **counts}
        eval_time = time.perf_counter() - t_eval
        selected = run.eval.model.value
        self.rundir.write_eval(*results[selected])
        if run.logger.video:
            self._write_video(learner.test_actor(ctx, selected))
        return {
            "status": "completed",
            **counts,
            "steps_per_s": c.timesteps / max(c.train_time_s, 1e-9),
            **learner.summary(ctx),
            "eval_time_s": eval_time,
            **test_summary(results, selected),
        }

    def _test(self) -> dict[str, tuple[np.ndarray, np.ndarray]] | None:
        """Both models' test episodes (None: a stop request ended the test)."""
        ctx, run = self.ctx, self.run
        if ctx.progress is not None and ctx.progress.mode != "off":
            print(
                f"rllab3: testing the best and final models ({run.eval.episodes} episodes each)",
                file=sys.stderr,
                flush=True,
            )
        try:
            return {
                which: evaluate_policy(
                    self.learner.test_actor(ctx, which),
                    run.env,
                    run.eval.episodes,
                    seed=run.seed + run.eval.seed,
                    stopping=lambda: ctx.stopping,
                )
                for which in ("best", "final")
            }
        except TestStopped:
            return None

    def _write_video(self, act: Actor) -> None:
        """``logger.video=true``: the selected model's first test episode as an mp4 (for the
        trackers; a video that cannot be made is a warning, the run stands)."""
        from rllab3.envs.render import rollout_frames, save_video

        run = self.run
        try:
            frames, _ = rollout_frames(act, run.env, run.seed + run.eval.seed)
            save_video(frames, self.rundir.file(rd.VIDEO))
        except Exception as err:
            warn([f"no {rd.VIDEO}: {type(err).__name__}: {err}"])

    def _start(self) -> None:
        """Restore the learner from the checkpoint, or build it afresh over an empty start."""
        ctx, learner, rundir = self.ctx, self.learner, self.rundir
        saved = learner.restore(ctx) if self.resume else None
        if saved is None:
            for name in (rd.REWARDS, rd.LOSSES, rd.EVALUATIONS):
                rd.truncate_csv(rundir.file(name), 0)
            for path in (
                rundir.model_path(w, s) for w in ("best", "final") for s in (".pt", ".zip")
            ):
                path.unlink(missing_ok=True)
            rundir.clear_tensorboard()
            learner.build(ctx)
            return
        reached = saved.episodes if learner.unit == "episode" else saved.timesteps
        rd.check_budget(
            learner.budget_key, learner.budget, reached, f"{learner.unit}s", learner.resume_slack
        )
        rd.resume_logs(
            rundir,
            {
                rd.REWARDS: ("episode", saved.episodes),
                rd.LOSSES: ("update", saved.loss_rows),
                rd.EVALUATIONS: ("evaluation", saved.evaluations),
            },
        )
        learner.after_restore(ctx)
        ctx.counters, ctx.resumed = saved, True
        ctx.clock.offset = saved.train_time_s

    def execute(self, extra_signals: list[int] = ()) -> dict[str, Any]:
        """:meth:`train` with the stop flag on SIGINT/SIGTERM (and ``extra_signals``), the
        summary written to ``summary.json`` whatever happens: ``completed``, ``interrupted``
        or ``failed`` (the message there, the traceback in ``error.log``; the returned
        summary's ``where`` says so). ``CheckpointError``/``ResumeError`` (a checkpoint that
        cannot be resumed: bad input, not a failed run) propagate with nothing written."""
        stop = StopFlag()
        self.ctx._stop_requested = stop
        self.stop = stop
        t0 = time.perf_counter()
        with stop.installed([signal.SIGINT, signal.SIGTERM, *extra_signals]):
            try:
                summary = self.train()
            except (CheckpointError, rd.ResumeError):
                raise
            except Exception as err:
                return self.failed(err, t0)
        return self.completed(summary)

    def failed(self, err: BaseException, t0: float) -> dict[str, Any]:
        """Record ``err`` as the run's failure (call it inside the ``except``: the traceback
        goes to error.log); the summary, with ``where`` saying where the traceback is."""
        failed = {
            "status": "failed",
            **self.identity(),
            "error": f"{type(err).__name__}: {err}",
            "wall_time_s": time.perf_counter() - t0,
        }
        where = record_failure(self.rundir, failed)
        self.ctx.finish_tracking(failed)
        return {**failed, "where": where}

    def completed(self, summary: dict[str, Any]) -> dict[str, Any]:
        """``train``'s fields with the identity, written to summary.json."""
        summary = {"status": summary.pop("status"), **self.identity(), **summary}
        self.rundir.write_summary(summary)
        self.ctx.finish_tracking(summary)
        return summary


class GroupRunner:
    """Runs S runs whose learners train together (``learn_group``, e.g. REINFORCE's seeds in
    lockstep): each run is still its own :class:`Runner` (directory, logs, checkpoints,
    models, test, summary); only ``learn`` is shared.

    ``learn_group(ctxs, fail)`` trains every context's learner; ``fail(k)``, called inside the
    ``except`` of run ``k``'s error, records that run as failed and the others go on. A stop
    request (one stop flag for the group) stops and checkpoints every run.
    """

    def __init__(
        self,
        runners: list[Runner],
        learn_group: Callable[[list[RunContext], Callable[[int], None]], None],
    ) -> None:
        self.runners, self.learn_group = runners, learn_group

    def execute(self, extra_signals: list[int] = ()) -> list[dict[str, Any] | Exception]:
        """Each run's outcome, in order: its summary (``completed``, ``interrupted`` or
        ``failed``, as :meth:`Runner.execute`), or the ``CheckpointError``/``ResumeError``
        that refused it (its directory left as it was)."""
        stop = StopFlag()
        self.stop = stop
        outcomes: list[dict[str, Any] | Exception | None] = [None] * len(self.runners)
        t0 = time.perf_counter()
        with stop.installed([signal.SIGINT, signal.SIGTERM, *extra_signals]):
            live: list[int] = []
            for i, r in enumerate(self.runners):
                r.stop, r.ctx._stop_requested, r.ctx.show_progress = stop, stop, False
                try:
                    r.begin()
                    live.append(i)
                except (CheckpointError, rd.ResumeError) as err:
                    outcomes[i] = err
                except Exception as err:
                    outcomes[i] = r.failed(err, t0)

            def fail(k: int) -> None:
                i = live[k]
                outcomes[i] = self.runners[i].failed(sys.exc_info()[1], t0)
                self.runners[i].ctx.close_logs()

            try:
                if live:
                    self.learn_group([self.runners[i].ctx for i in live], fail)
                for i in live:
                    if outcomes[i] is None:
                        self.runners[i].end_learning()
            except Exception as err:  # the group's own failure: every run still in it failed
                for i in live:
                    if outcomes[i] is None:
                        outcomes[i] = self.runners[i].failed(err, t0)
            finally:
                for i in live:
                    self.runners[i].ctx.close_logs()
            for i in live:
                if outcomes[i] is None:
                    try:
                        outcomes[i] = self.runners[i].completed(self.runners[i].finish())
                    except Exception as err:
                        outcomes[i] = self.runners[i].failed(err, t0)
        return outcomes


def record_failure(rundir: rd.RunDir, failed: dict[str, Any]) -> str:
    """The traceback into error.log, ``failed`` into summary.json, each as far as the disk
    allows (a full disk is one way to fail); says where the traceback is, for the message."""
    log = rundir.file(rd.ERROR_LOG)
    where = f"traceback in {log}"
    try:
        log.write_text(traceback.format_exc(), encoding="utf-8")
    except OSError as err:
        where = f"no {rd.ERROR_LOG} written: {err.strerror or err}"
    try:
        rundir.write_summary(failed)
    except OSError as err:
        where += f"; no {rd.SUMMARY} written: {err.strerror or err}"
    return where
