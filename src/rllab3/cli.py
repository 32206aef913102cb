"""The entrypoint: ``python -m rllab3 [group=option ...] [key=value ...] [-m]``.

1. Every job's config is composed and validated *before* Hydra starts (all jobs of a sweep
   included), so a bad value is one line on stderr, exit status 2, and no run directory.
2. Hydra composes the run; :func:`run` validates it into typed dataclasses, prepares the run
   directory and dispatches ``algo.name`` through the registry (``rllab3.algorithms``).
3. The trainer writes its CSVs and models; the summary is written here, whatever happens:
   ``completed``, ``interrupted`` (SIGINT/SIGTERM: checkpoint, then exit 130/143) or
   ``failed`` (the message in ``summary.json``, the traceback in ``error.log``).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from rllab3 import rundir as rd
from rllab3.checkpoint import CheckpointError
from rllab3.config import ConfigError, RunConfig, to_container, validate

# Hydra flags after which argv is not a list of overrides (or that only print something).
_PASSTHROUGH_FLAGS = {
    "--help",
    "-h",
    "--hydra-help",
    "--version",
    "--cfg",
    "-c",
    "--info",
    "-i",
    "--shell-completion",
    "-sc",
    "--config-path",
    "-cp",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--package",
    "-p",
    "--experimental-rerun",
}
EXIT_BAD_CONFIG = 2
EXIT_FAILED = 1
SWEPT_KEYS_ENV = "RLLAB3_SWEPT_KEYS"  # set by main() for the sweep's jobs (inherited by workers)
_NEVER_IN_DIRNAME = ("hydra", "experiment", "progress")


def job_dirname(task_overrides: Any) -> str:
    """A sweep job's directory name from its swept keys: ``baseline=none,seed=3``.

    Used as ``hydra.sweep.subdir``. Only the keys that vary across the sweep name the folder
    (the fixed ones are in every job's config.yaml anyway); without that knowledge (a sweep
    not started through ``rllab3.cli.main``) every override except Hydra's own names it.
    """
    swept = [k for k in os.environ.get(SWEPT_KEYS_ENV, "").split(",") if k]
    parts = []
    for item in task_overrides:
        key = str(item).split("=", 1)[0].lstrip("+~")
        if key.split(".")[0].split("/")[0] in _NEVER_IN_DIRNAME:
            continue
        if not swept or key in swept:
            parts.append(str(item).lstrip("+~").replace("/", "_"))
    return ",".join(parts) or "job"


if not OmegaConf.has_resolver("rllab3_job_dirname"):
    OmegaConf.register_new_resolver("rllab3_job_dirname", job_dirname)


def conf_dir() -> Path:
    """``rllab3/conf`` inside an installed wheel, else the checkout's top-level ``conf/``."""
    packaged = Path(__file__).resolve().parent / "conf"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "conf"


def error_exit(message: str, status: int = EXIT_BAD_CONFIG) -> None:
    print(f"rllab3: error: {message}", file=sys.stderr, flush=True)
    sys.exit(status)


# ----------------------------------------------------------------------------- pre-validation
def job_overrides(argv: list[str]) -> list[list[str]] | None:
    """The override list of every job ``argv`` would launch (None: leave it to Hydra)."""
    from hydra import compose, initialize_config_dir
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if any(a.split("=")[0] in _PASSTHROUGH_FLAGS for a in argv):
        return None
    multirun = any(a in ("-m", "--multirun") for a in argv)
    overrides = [a for a in argv if not a.startswith("-")]
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
        if not multirun:
            return [overrides]
        parser = OverridesParser.create()
        parsed = parser.parse_overrides(overrides)
        fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
        base = compose("config", overrides=fixed, return_hydra_config=True)
        params = OmegaConf.select(base, "hydra.sweeper.params") or {}
        # As Hydra's BasicSweeper: the config's sweeper.params first, the command line after.
        from_config = [f"{k}={v}" for k, v in params.items()]
        all_overrides = parser.parse_overrides(from_config) + parsed
        swept = [o.get_key_element().lstrip("+~") for o in all_overrides if o.is_sweep_override()]
        os.environ[SWEPT_KEYS_ENV] = ",".join(swept)
        batches = BasicSweeper.split_arguments(all_overrides, max_batch_size=None)
        return [list(job) for batch in batches for job in batch]


def prevalidate(argv: list[str]) -> None:
    """Compose and validate every job; raise ConfigError on the first bad one."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        jobs = job_overrides(argv)
        if jobs is None:
            return
        multirun = any(a in ("-m", "--multirun") for a in argv)
        with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
            for overrides in jobs:
                cfg = compose("config", overrides=overrides, return_hydra_config=True)
                key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
                out = OmegaConf.select(cfg, key, throw_on_resolution_failure=False)
                validate(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]))
                if out is not None:
                    check_writable(Path(str(out)), key)
    except (HydraException, OmegaConfBaseException):
        return  # Hydra reports its own composition errors (with the choices) when it runs


def check_writable(path: Path, key: str) -> None:
    """The output directory can be created and written (checked on its nearest ancestor)."""
    probe = path.absolute()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(key, f"cannot create {path}: {probe} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(key, f"cannot create {path}: {probe} is not writable")


def main() -> None:
    argv = sys.argv[1:]
    try:
        prevalidate(argv)
    except ConfigError as err:
        error_exit(str(err))
    hydra_main()


@hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")
def hydra_main(cfg: DictConfig) -> Any:
    return run(cfg)


# ----------------------------------------------------------------------------- one run
class _StopFlag:
    """Set by SIGINT/SIGTERM; trainers poll it at safe points (an episode boundary)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self) -> bool:
        return self.signum is not None

    def handler(self, signum: int, _frame: Any) -> None:
        if self.signum is not None:  # a second signal: stop now
            raise KeyboardInterrupt
        self.signum = signum
        print(
            f"\nrllab3: {signal.Signals(signum).name} received, stopping at the next safe "
            "point (checkpoint first)...",
            file=sys.stderr,
            flush=True,
        )


def _discard_hydra_files(path: Path, had_files: bool) -> None:
    """Remove what Hydra itself created in a fresh directory of a run that never started."""
    if had_files:
        return
    shutil.rmtree(path / ".hydra", ignore_errors=True)
    for log in path.glob("*.log"):
        with contextlib.suppress(OSError):
            log.unlink()
    with contextlib.suppress(OSError):
        path.rmdir()


def _pin_threads(threads: int) -> None:
    """One job, ``threads`` threads: torch, and the env vars children (BLAS, JAX) read."""
    import torch

    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(threads)
    os.environ.setdefault(
        "XLA_FLAGS",
        f"--xla_cpu_multi_thread_eigen={str(threads > 1).lower()}"
        f" intra_op_parallelism_threads={threads}",
    )
    torch.set_num_threads(threads)
    with contextlib.suppress(RuntimeError):  # only settable before the first parallel work
        torch.set_num_interop_threads(threads)


def load_run_config(path: Path) -> RunConfig:
    """The validated config a run directory was started with (for resume and re-evaluation)."""
    return validate(OmegaConf.create(rd.RunDir(path).read_config()))


def run(cfg: DictConfig) -> dict[str, Any]:
    """Validate, prepare the run directory, dispatch to the trainer, write the summary."""
    from rllab3.algorithms import ALGORITHMS

    out = Path(HydraConfig.get().runtime.output_dir)
    had_files = any(p.name not in (".hydra",) and p.suffix != ".log" for p in out.glob("*"))
    try:
        run_cfg = validate(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]))
    except ConfigError as err:
        _discard_hydra_files(out, had_files)
        error_exit(str(err))
    rundir = rd.RunDir(out)

    if run_cfg.resume:
        if not rundir.file(rd.CONFIG).exists():
            error_exit(
                f"resume=true: {out} holds no run to resume (no {rd.CONFIG}); point "
                "hydra.run.dir at the run directory"
            )
        if rundir.is_completed():
            print(f"rllab3: {out} is already completed; nothing to resume", file=sys.stderr)
            return rundir.read_summary() or {}
        progress = run_cfg.progress
        try:
            run_cfg = load_run_config(out)
        except (ConfigError, OSError, ValueError) as err:
            error_exit(f"resume=true: cannot read {out / rd.CONFIG}: {err}")
        run_cfg.resume, run_cfg.progress = True, progress
    elif rundir.is_completed() and not run_cfg.overwrite:
        error_exit(
            f"{out} already holds a completed run; choose another hydra.run.dir, or pass "
            "overwrite=true to replace it"
        )
    elif had_files and rundir.exists():
        # Starting afresh over an old (unfinished or overwritten) run: clear its files first.
        for name in (rd.REWARDS, rd.LOSSES, rd.EVAL, rd.EVALUATIONS, rd.SUMMARY):
            with contextlib.suppress(FileNotFoundError):
                rundir.file(name).unlink()
        shutil.rmtree(rundir.checkpoint_dir, ignore_errors=True)

    try:
        rundir.ensure_writable()
    except OSError as err:
        error_exit(f"cannot write to the run directory {out}: {err.strerror or err}")

    _pin_threads(run_cfg.threads)
    config = to_container(run_cfg)
    config.pop("resume", None)
    if not run_cfg.resume:
        rundir.write_start(config, ["python", "-m", "rllab3", *sys.argv[1:]])

    algo = ALGORITHMS[run_cfg.algo.name]
    identity = {
        "algo": run_cfg.algo.name,
        "baseline": run_cfg.baseline.name,
        "env": run_cfg.env.name,
        "seed": run_cfg.seed,
    }
    stop = _StopFlag()
    previous = {s: signal.signal(s, stop.handler) for s in (signal.SIGINT, signal.SIGTERM)}
    t0 = time.perf_counter()
    try:
        summary = algo.load_trainer()(run_cfg, rundir, resume=run_cfg.resume, stop_requested=stop)
    except CheckpointError as err:  # bad input from outside: not a failure of the run itself
        error_exit(str(err))
    except Exception as err:  # record the failure in the run directory, then report it
        (out / "error.log").write_text(traceback.format_exc(), encoding="utf-8")
        rundir.write_summary(
            {
                "status": "failed",
                **identity,
                "error": f"{type(err).__name__}: {err}",
                "wall_time_s": time.perf_counter() - t0,
            }
        )
        if HydraConfig.get().mode.name == "MULTIRUN":
            raise
        error_exit(f"run failed: {err} (traceback in {out / 'error.log'})", EXIT_FAILED)
    finally:
        for s, h in previous.items():
            signal.signal(s, h)

    summary = {**summary, **identity}
    summary = {"status": summary.pop("status"), **identity, **summary}
    rundir.write_summary(summary)
    if summary["status"] == "interrupted":
        sig = stop.signum or signal.SIGINT
        print(
            f"rllab3: interrupted after {summary.get('train_episodes', '?')} episodes / "
            f"{summary.get('train_timesteps', '?')} steps; resume with: python -m rllab3 "
            f"resume=true hydra.run.dir={out}",
            file=sys.stderr,
            flush=True,
        )
        sys.exit(128 + int(sig))
    _print_result(summary, out)
    return summary


def _print_result(summary: dict[str, Any], out: Path) -> None:
    mean, std = summary.get("eval_return_mean"), summary.get("eval_return_std")
    line = (
        f"rllab3: {summary['algo']}"
        + (f" ({summary['baseline']} baseline)" if summary["algo"] == "reinforce" else "")
        + f" seed {summary['seed']}: test return {mean:.2f} +- {std:.2f} over "
        f"{summary.get('eval_episodes')} episodes ({summary.get('selected_model')} model) | "
        f"train {summary.get('train_time_s', 0):.1f} s"
    )
    if summary.get("steps_per_s"):
        line += f", {summary['steps_per_s']:,.0f} steps/s"
    print(line + f" | {out}", flush=True)
