"""What a learner reports to and asks of the Runner while it learns (:class:`RunContext`), the
Runner's counters (one type, carried by every algorithm's checkpoint) and the learner protocol.

Every hook is called once per episode, update or evaluation, never per env step, so a learner's
hot loop pays nothing for them. This module sits below the algorithms: it imports none.
"""

from __future__ import annotations

import contextlib
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rllab3 import rundir as rd
from rllab3.evaluation import Actor
from rllab3.progress import Progress
from rllab3.tracking import Tracking, trackers, warn

RECENT_EPISODES = 100  # the window of the progress display's mean return (SB3's ep_rew_mean)


# ----------------------------------------------------------------------------- the counters
@dataclass
class Counters:
    """What the Runner counts, for every algorithm (the one counters type): a checkpoint carries
    it, so a resumed run continues the count."""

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
