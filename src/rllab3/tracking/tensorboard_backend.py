"""TensorBoard: event files in ``<run dir>/tensorboard/``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from rllab3 import rundir as rd
from rllab3.tracking.metrics import final_metrics, row_values


class TensorBoardTracker:
    """``<run dir>/tensorboard/`` event files (tensorboard's own writer, which torch's
    SummaryWriter wraps; the sender need not import torch)."""

    def __init__(self, spec: dict[str, Any], old: dict[str, Any]) -> None:
        from tensorboard.summary.writer.event_file_writer import EventFileWriter

        self.writer = EventFileWriter(str(Path(spec["run_dir"]) / rd.TENSORBOARD))
        self.state: dict[str, Any] = {}

    def _scalars(self, values: dict[str, float], step: int, wall_time: float) -> None:
        from tensorboard.compat.proto.event_pb2 import Event
        from tensorboard.compat.proto.summary_pb2 import Summary

        summary = Summary(value=[Summary.Value(tag=k, simple_value=v) for k, v in values.items()])
        self.writer.add_event(Event(wall_time=wall_time, step=step, summary=summary))

    def log_batch(self, batch: dict[str, list[tuple]]) -> None:
        for series, rows in batch.items():
            for row in rows:
                self._scalars(row_values(series, row), int(row[1]), row[2])

    def finish(self, summary: dict[str, Any], files: list[str], status: str) -> None:
        step = int(summary.get("train_timesteps") or 0)
        self._scalars(final_metrics(summary), step, time.time())
        self.close()

    def close(self) -> None:
        self.writer.close()
