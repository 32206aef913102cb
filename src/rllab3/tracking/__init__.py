"""Experiment trackers beside the CSVs: TensorBoard, MLflow, Weights & Biases (``conf/logger/``).

The Runner reports every row it writes to one :class:`Tracking`, whatever the algorithm, so
every tracker gets the same keys (steps are env steps, as in SB3's logger)::

    rollout/episode_return, rollout/episode_length   each training episode (rewards.csv)
    train/<column>                                   each losses.csv row
    eval/mean_reward, eval/std_reward, ...           evaluations.csv
    rollout/ep_rew_mean, time/fps                    once per send
    summary/<field>                                  summary.json's numbers, at the end

with the flattened config as params, the sweep's ``<experiment_name>/<time>`` as group, the run
directory's files as artifacts. The trainer only buffers rows; a sender process
(:mod:`~rllab3.tracking.sender`) owns the tracker clients, so tracking costs training little.
``tracking.json`` keeps each tracker's run id and rows sent: a resumed run continues the same
tracker runs. Offline by default (``outputs/mlflow.db``, W&B offline in ``outputs/wandb/``).

Modules: ``client`` (the trainer's side), ``sender`` (the process), ``tracked_run`` (one run's
trackers in it), ``metrics`` (the keys), one ``<name>_backend`` per tracker.
"""

from rllab3.tracking.client import (
    ARTIFACTS,
    COUNTED,
    SERIES,
    Tracking,
    local_dirs,
    sweep_group,
    trackers,
    warn,
)
from rllab3.tracking.metrics import final_metrics, flat_params, row_values
from rllab3.tracking.mlflow_backend import MlflowTracker
from rllab3.tracking.sender import FINISH_TIMEOUT_S, _coalesce, _sender
from rllab3.tracking.tensorboard_backend import TensorBoardTracker
from rllab3.tracking.tracked_run import BACKENDS, explain
from rllab3.tracking.wandb_backend import WandbTracker

__all__ = [
    "ARTIFACTS",
    "BACKENDS",
    "COUNTED",
    "FINISH_TIMEOUT_S",
    "SERIES",
    "MlflowTracker",
    "TensorBoardTracker",
    "Tracking",
    "WandbTracker",
    "_coalesce",
    "_sender",
    "explain",
    "final_metrics",
    "flat_params",
    "local_dirs",
    "row_values",
    "sweep_group",
    "trackers",
    "warn",
]
