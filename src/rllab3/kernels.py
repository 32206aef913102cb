"""The numerical kernels of every rllab3 process, pinned so a run's bytes do not depend on the CPU.

torch (its ATen kernels, MKL's BLAS, oneDNN) and JAX's XLA each carry code for several vector
instruction sets and pick the widest the CPU has. Code for AVX-512 and code for AVX2 round
some sums differently, so the same command and seed wrote other ``losses.csv`` bytes on an
AVX-512 machine than on an AVX2 one. rllab3 asks every library for its AVX2 code, which any
x86-64 server CPU of the last decade runs; a variable the user sets wins. Only effective
before torch and JAX are imported: ``rllab3/__init__.py`` calls :func:`pin` first, and
``meta.json`` records the set torch runs (``environment.torch_cpu_capability``). numpy's
OpenBLAS, which only the REINFORCE samplers of envs other than the lab's CartPole call, is left
to pick its own kernels.
"""

from __future__ import annotations

import os
import platform
from collections.abc import MutableMapping

PINS = {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2", "ONEDNN_MAX_CPU_ISA": "AVX2"}
XLA_FLAG = "--xla_cpu_max_isa=AVX2"


def pin(environ: MutableMapping[str, str] = os.environ, machine: str | None = None) -> None:
    """Set the AVX2 pins in ``environ`` on x86-64 (elsewhere there is nothing to pin)."""
    if (machine or platform.machine()).lower() not in ("x86_64", "amd64"):
        return
    for name, value in PINS.items():
        environ.setdefault(name, value)
    flags = environ.get("XLA_FLAGS", "")
    if "--xla_cpu_max_isa" not in flags:
        environ["XLA_FLAGS"] = f"{flags} {XLA_FLAG}".strip()
