"""The Runner: what every run needs, around one small learner (an algorithm plugin).

A run, whatever the algorithm::

    seed python, numpy, torch                       seed_everything
    build the learner, or restore its checkpoint    Learner.build / Learner.restore
      (resuming: check the budget, drop the CSV rows written after the checkpoint)
    learn: the Runner's loop (budget, checkpoint    train_episodes -> Learner.train_step
      schedule, stop flag; SB3 keeps its own loop,    (SB3: Learner.learn), which reports
      whose callbacks ask the same context)           to the Runner's context (run_context):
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
checkpoint files. This module sits below the algorithms: it imports none.
"""

from __future__ import annotations

import contextlib
import random
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError
from rllab3.evaluation import Actor, TestStopped, evaluate_policy, test_summary
from rllab3.run_context import Learner, RunContext
from rllab3.tracking import warn


def seed_everything(seed: int) -> None:
    """Seed python's, numpy's global and torch's RNGs: what SB3's ``set_random_seed`` does
    (without importing SB3 for a REINFORCE run; a test checks the two agree)."""
    import torch

    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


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
            "env_id": str(run.env.id),  # what really ran (env is the preset's name)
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
                rundir.model_path(w, s) for w in ("best", "final") for s in rd.MODEL_SUFFIXES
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
