"""The lab's CartPole physics compiled with numba, for lockstep training of many seeds.

:func:`step` is :func:`rllab3.envs.cartpole.euler_step` itself, the function the scalar env's
``step`` runs, compiled: numba, without ``fastmath``, neither fuses nor reorders float
operations, and its ``cos``/``sin`` are the C library's that python's ``math`` calls, so a
transition is the scalar env's bit for bit (tests/test_group.py checks it seed by seed).
Imported only by the grouped trainer.
"""

from __future__ import annotations

import numba

from rllab3.envs.cartpole import euler_step

step = numba.njit(cache=True, inline="always")(euler_step)
