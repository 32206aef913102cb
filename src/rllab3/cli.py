"""The entry point: ``python -m rllab3 [group=option ...] [key=value ...] [-m]``.

1. Pre-flight (:mod:`rllab3.launch.preflight`) composes and validates every job and decides
   what each does with its directory before Hydra starts: a bad value or a refused directory is
   one line on stderr, exit status 2, nothing written.
2. Hydra composes the run and calls :func:`run`: one job's life under its directory's lock
   (:mod:`rllab3.launch.job`), trained by the Runner with the learner the registry names.
3. The run ends ``completed`` (its result line), ``interrupted`` (SIGINT/SIGTERM: checkpointed,
   exit 130/143), or ``failed`` (exit 1; the message in ``summary.json``, the traceback in
   ``error.log``). In a sweep (``-m``) a failed job is one line and the sweep goes on; its last
   line counts the jobs (:class:`rllab3.sweep.SweepSummary`).
"""

from __future__ import annotations

import sys
from typing import Any

import hydra
from omegaconf import DictConfig

from rllab3.config import ConfigError
from rllab3.launch import plan
from rllab3.launch.compose import conf_dir
from rllab3.launch.job import run_job
from rllab3.launch.preflight import prevalidate, skip_second_composition
from rllab3.messages import error_exit


def main() -> None:
    argv = sys.argv[1:]
    try:
        checked = prevalidate(argv)
    except ConfigError as err:
        error_exit(str(err))
    single = None if checked is None else checked.plan
    if single is not None and single.action is plan.Action.skip:
        print(f"rllab3: {single.reason}", file=sys.stderr, flush=True)
        return
    resuming = single is not None and single.action is plan.Action.resume
    if resuming and not any(a.startswith("hydra.output_subdir=") for a in argv):
        # The run's .hydra/ records the composition that started it (which config.yaml is);
        # the resume command's own (the defaults) would replace it with a misleading one.
        sys.argv.append("hydra.output_subdir=null")
    if checked is not None:
        skip_second_composition({job.task for job in checked.jobs})
    if single is None:  # a sweep (whose task function goes to its workers), or Hydra's --help
        hydra_main()
        return

    def run_checked(cfg: DictConfig) -> dict[str, Any]:  # what pre-flight validated and built
        return run_job(cfg, checked)

    hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")(run_checked)()


@hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")
def hydra_main(cfg: DictConfig) -> Any:
    return run(cfg)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Hydra's task function: one job, from its composed config to its summary."""
    return run_job(cfg)
