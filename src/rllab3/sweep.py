"""A sweep's tally: the state of every run directory below a sweep directory, and the sweep's
last line and exit status (:class:`SweepSummary`, a Hydra callback in conf/config.yaml)."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from rllab3 import rundir as rd

ERROR_LOG = rd.ERROR_LOG
EXIT_NOT_ALL_COMPLETED = 1
_MAX_NAMED = 5  # failed runs named on the final line; the rest are counted


def status_of(run: rd.RunDir) -> str | None:
    """The summary's status; None without a readable summary."""
    try:
        return run.status()
    except (OSError, ValueError):
        return None


@dataclass
class SweepTally:
    """The state of every run directory below a sweep directory."""

    sweep_dir: Path
    completed: list[rd.RunDir] = field(default_factory=list)
    failed: list[rd.RunDir] = field(default_factory=list)
    interrupted: list[rd.RunDir] = field(default_factory=list)
    pruned: list[rd.RunDir] = field(default_factory=list)  # a tuning study's pruner stopped them
    unfinished: list[rd.RunDir] = field(default_factory=list)  # no summary: killed, or running

    @classmethod
    def scan(cls, sweep_dir: Path) -> SweepTally:
        tally = cls(Path(sweep_dir))
        for run in rd.find_runs(tally.sweep_dir):
            bucket = {
                "completed": tally.completed,
                "failed": tally.failed,
                "interrupted": tally.interrupted,
                "pruned": tally.pruned,
            }.get(status_of(run) or "", tally.unfinished)
            bucket.append(run)
        return tally

    @property
    def all_completed(self) -> bool:
        return not (self.failed or self.interrupted or self.unfinished)

    def _below(self, run: rd.RunDir) -> str:
        try:
            return run.path.relative_to(self.sweep_dir).as_posix()
        except ValueError:
            return run.path.name

    def line(self) -> str:
        counts = [f"{len(self.completed)} completed", f"{len(self.failed)} failed"]
        if self.pruned:
            counts.append(f"{len(self.pruned)} pruned")
        if self.interrupted:
            counts.append(f"{len(self.interrupted)} interrupted")
        if self.unfinished:
            counts.append(f"{len(self.unfinished)} unfinished")
        text = f"rllab3: sweep finished: {', '.join(counts)}"
        if len(self.failed) == 1:
            text += f" (see {self.failed[0].file(ERROR_LOG)})"
        elif self.failed:
            # by the path below the sweep directory: a tuning trial's seeds share their names
            names = [self._below(r) for r in self.failed[:_MAX_NAMED]]
            more = len(self.failed) - len(names)
            text += (
                f" (see {ERROR_LOG} in {self.sweep_dir}/: {', '.join(names)}"
                f"{f' and {more} more' if more else ''})"
            )
        else:
            text += f" ({self.sweep_dir})"
        if self.interrupted or self.unfinished:
            text += f"; to continue, re-run the sweep with hydra.sweep.dir={self.sweep_dir}"
        return text


class SweepSummary(Callback):
    """Hydra callback: the last line of a sweep, and its exit status.

    Runs in the process that launched the sweep (whatever the launcher: the jobs' own
    processes never see ``on_multirun_end``), so it counts run directories, not job returns.
    """

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        tally = SweepTally.scan(Path(str(config.hydra.sweep.dir)))
        print(tally.line(), file=sys.stderr if tally.failed else sys.stdout, flush=True)
        if not tally.all_completed:
            # SystemExit passes through Hydra's callback guard (it catches Exception only).
            sys.exit(EXIT_NOT_ALL_COMPLETED)
