"""How many threads a job computes with: torch, BLAS/OpenMP, JAX, and the CPUs it runs on.

One place for every thread setting: a sweep's launching process sets the variables its workers
inherit (:func:`export_for_workers`), each job pins its own (:func:`pin_threads`), and an sbx
job also confines itself to CPUs of its own (:func:`confine_to_cpus`), since XLA sizes its pool
by the CPUs a process may use rather than by any variable.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import Any

THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def _xla_flags(threads: int) -> str:
    return (
        f"--xla_cpu_multi_thread_eigen={str(threads > 1).lower()}"
        f" intra_op_parallelism_threads={threads}"
    )


def export_for_workers(threads: int) -> None:
    """The launching process's environment, which loky, submitit and sbatch workers inherit:
    BLAS/OpenMP read it when torch is first imported there, before the job's own pinning."""
    os.environ.update(dict.fromkeys(THREAD_ENV, str(threads)))


def pin_threads(threads: int) -> None:
    """One job, ``threads`` threads: torch, and the variables children (BLAS, JAX) read."""
    for var in THREAD_ENV:  # before torch's first import in this process (a fresh worker)
        os.environ[var] = str(threads)
    os.environ.setdefault("XLA_FLAGS", _xla_flags(threads))
    import torch

    torch.set_num_threads(threads)
    with contextlib.suppress(RuntimeError):  # only settable before the first parallel work
        torch.set_num_interop_threads(threads)


def pin_jax_threads(threads: int) -> None:
    """JAX on the CPU with ``threads`` threads: the environment jax reads at its first import
    (values already set win). XLA still sizes its pool by the CPUs the process may use:
    :func:`confine_to_cpus` holds it to ``threads`` of them."""
    if "jax" in sys.modules:
        return  # too late to change anything; the first caller's setting holds
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    os.environ.setdefault("XLA_FLAGS", _xla_flags(threads))


def confine_to_cpus(threads: int) -> list[int] | None:
    """Run this process (all its threads, XLA's pool included) on ``threads`` of its CPUs.

    Called by the job itself (never by a launcher, whose workers would inherit it). Each CPU is
    claimed with a lock file that concurrent rllab3 jobs skip, released when the process ends;
    with all claimed, jobs share, spread by process id. Nothing happens when the process may use
    no more than ``threads`` CPUs already (``taskset``, a scheduler's binding) or with
    ``RLLAB3_JAX_AFFINITY=0``. Returns the CPUs.
    """
    if os.environ.get("RLLAB3_JAX_AFFINITY", "1") == "0" or not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    if threads >= len(allowed):
        return None
    cpus = _claim_cpus(allowed, threads)
    for task in Path("/proc/self/task").iterdir():  # sched_setaffinity(0) is one thread's
        with contextlib.suppress(OSError, ValueError):
            os.sched_setaffinity(int(task.name), cpus)
    os.sched_setaffinity(0, cpus)
    return cpus


_CPU_LOCKS: list[Any] = []  # held open for the life of the process


def _claim_cpus(allowed: list[int], n: int) -> list[int]:
    """``n`` of ``allowed``: those no other rllab3 process has claimed first (by lock file)."""
    import fcntl
    import tempfile

    claimed: list[int] = []
    for cpu in allowed:
        if len(claimed) == n:
            break
        try:
            fh = open(Path(tempfile.gettempdir()) / f"rllab3-cpu{cpu}.lock", "a")  # noqa: SIM115
        except OSError:
            continue
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _CPU_LOCKS.append(fh)
        claimed.append(cpu)
    rest = [c for c in allowed if c not in claimed]  # all taken: share, spread by process id
    start = os.getpid() % len(rest) if rest else 0
    claimed += (rest[start:] + rest[:start])[: n - len(claimed)]
    return claimed
