"""``hydra/launcher=slurm``: hydra-submitit-launcher's SLURM launcher, its errors in one line.

``conf/hydra/launcher/slurm.yaml`` selects this class. It launches as the plugin's
``SlurmLauncher`` does (one job array through submitit), with two changes a real SLURM showed:

- ``cpus_per_task`` reaches the job: since SLURM 22.05 the ``srun`` in submitit's batch script
  no longer takes ``--cpus-per-task`` from ``sbatch`` and binds the job to one core; it reads
  ``SRUN_CPUS_PER_TASK``, which this launcher exports (sbatch passes the environment on).
- When SLURM says no, one line: submitit raises sbatch's refusal (a request the cluster cannot
  satisfy, such as ``mem_gb`` above the nodes' memory) or a job that ended without a result
  (killed by SLURM: out of memory, cancelled) from deep inside the sweep, with a forty-line
  traceback through Hydra and submitit. Here each is one line naming what to change, exit
  status 2 (a request refused: nothing ran) or 1 (a job did not complete).
"""

# No ``from __future__ import annotations``: Hydra executes plugin modules before they are in
# sys.modules (see vectorized_launcher).
import contextlib
import os
import subprocess
import sys
from collections.abc import Sequence
from typing import Any

try:
    from hydra_plugins.hydra_submitit_launcher.submitit_launcher import (
        SlurmLauncher as _SubmititSlurmLauncher,
    )
except ImportError:  # the optional extra `cluster` is not installed: no hydra/launcher=slurm
    _SubmititSlurmLauncher = None

# Words in sbatch's refusal -> the hydra.launcher key whose request it refused (first match).
_REFUSED_KEYS = (
    ("memory", "mem_gb"),
    ("partition", "partition"),
    ("time limit", "timeout_min"),
    ("account", "account"),
    ("qos", "qos"),
    ("gres", "gres"),
    ("processors", "cpus_per_task"),
    ("cpu", "cpus_per_task"),
)
_REQUEST_KEYS = ("partition", "cpus_per_task", "mem_gb", "timeout_min")


# SLURM checks time limits every 30 s: the warning signal can come that much before
# signal_delay_s; a job then still needs time to start training (and handle the signal).
SLURM_CHECK_S, JOB_START_S = 30, 20


def check_keys(launcher: Any, jobs: Sequence[Any]) -> None:
    """The launcher's keys against the jobs (rllab3's pre-flight, before anything is submitted):
    one array job asks for one ``cpus_per_task`` for all, and a warning signal must come after
    the job has started."""
    from rllab3.config import ConfigError

    cpus = launcher.get("cpus_per_task")
    most = max(run_cfg.threads for run_cfg in jobs)
    if isinstance(cpus, int) and most > cpus:
        raise ConfigError(
            "hydra.launcher.cpus_per_task",
            f"is {cpus} for every job of the sweep (one SLURM job array), but a job has "
            f"threads={most}: set hydra.launcher.cpus_per_task={most}, or sweep threads in "
            "separate commands",
        )
    timeout, delay = launcher.get("timeout_min"), launcher.get("signal_delay_s")
    if isinstance(timeout, int) and isinstance(delay, int):
        latest = timeout * 60 - SLURM_CHECK_S - JOB_START_S
        if delay > latest:
            raise ConfigError(
                "hydra.launcher.signal_delay_s",
                f"got {delay} with timeout_min={timeout}: SLURM may send the signal up to "
                f"{SLURM_CHECK_S} s earlier than asked, before the job has started training; "
                f"use at most timeout_min*60 - {SLURM_CHECK_S + JOB_START_S} (here {latest})",
            )


def sbatch_refusal(stderr: str, params: dict[str, Any]) -> str:
    """sbatch's error lines as one message naming the launcher key they most likely refer to."""
    reasons = [
        line.split("error:", 1)[1].strip()
        for line in stderr.splitlines()
        if "error:" in line and line.split("error:", 1)[1].strip()
    ]
    reason = "; ".join(reasons) or stderr.strip() or "it failed without a message"
    key = next((k for word, k in _REFUSED_KEYS if word in reason.lower()), None)
    asked = ", ".join(f"{k}={_yaml(params.get(k))}" for k in _REQUEST_KEYS)
    where = f"hydra.launcher.{key}" if key else "hydra.launcher"
    return f"{where}: sbatch refused the sweep's jobs: {reason} (asked for {asked})"


class _WithoutSbatchErrors:
    """``sys.stderr`` without submitit's echo of sbatch's refusal (the one line says it)."""

    def __init__(self, stream: Any) -> None:
        self._stream, self._dropped = stream, False

    def write(self, text: str) -> int:
        dropped, self._dropped = self._dropped, text.startswith("sbatch: error")
        if self._dropped or (dropped and text == "\n"):  # print() writes the newline apart
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _yaml(value: Any) -> str:
    return "null" if value is None else str(value)


def _without_logs(text: str) -> str:
    """submitit's message on a job without a result, without the job's log it appends."""
    lines = [line.strip() for line in str(text).strip().splitlines() if line.strip()]
    return " ".join(lines[:2])  # "Job <id> (task: n) with path ..." "has not produced ... (state)"


if _SubmititSlurmLauncher is not None:

    class SlurmLauncher(_SubmititSlurmLauncher):
        """The plugin's ``SlurmLauncher``; SLURM's refusals and lost jobs as one line."""

        def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Any:
            from submitit.core.utils import FailedJobError, UncompletedJobError

            from rllab3.messages import EXIT_FAILED, error_exit

            cpus = self.params.get("cpus_per_task")
            if cpus is not None:
                # for the srun inside the batch script (SLURM >= 22.05; see the module's doc)
                os.environ["SRUN_CPUS_PER_TASK"] = str(cpus)
            try:
                with contextlib.redirect_stderr(_WithoutSbatchErrors(sys.stderr)):
                    return super().launch(job_overrides, initial_job_idx)
            except FailedJobError as err:
                if not isinstance(err.__cause__, subprocess.CalledProcessError):
                    raise  # a job's own exception: rllab3's jobs record theirs, so a bug here
                error_exit(sbatch_refusal(str(err), self.params))
            except UncompletedJobError as err:
                sweep_dir = self.config.hydra.sweep.dir
                print(
                    f"rllab3: error: a job ended without a result: {_without_logs(err)}; the "
                    f"others may still run (squeue); when they are done, re-run the sweep with "
                    f"hydra.sweep.dir={sweep_dir} to continue it",
                    file=sys.stderr,
                    flush=True,
                )
                sys.exit(EXIT_FAILED)
