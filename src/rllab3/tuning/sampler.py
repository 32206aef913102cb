"""The study's sampler, seeded per trial: trial ``n`` samples with a seed derived from
``(sampler_seed, n)``.

Optuna keeps no sampler state in the storage, so a sampler built once with ``sampler_seed``
starts its random sequence again in every process that opens the study: a continued study's
trial 2 re-proposed trial 0's point exactly, and two workers on one storage proposed the same
points. The trial's number is the study's state at the moment the trial is created (the storage
hands each number out once, whichever worker asks), so a sampler rebuilt for each trial from
that number proposes the same points for the same history in one process or many, and never
replays an earlier trial's draw.

Imported by :func:`rllab3.tuning.study.make_sampler` only (Optuna at import time).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from optuna.samplers import BaseSampler


def trial_seed(sampler_seed: int, number: int) -> int:
    """The seed of trial ``number``'s sampler (NumPy's SeedSequence mixes the two)."""
    return int(np.random.SeedSequence((sampler_seed, number)).generate_state(1)[0])


class TrialSeededSampler(BaseSampler):
    """``build(seed)``'s sampler, built again for each trial with :func:`trial_seed`."""

    def __init__(self, build: Callable[[int], BaseSampler], sampler_seed: int) -> None:
        self._build, self._seed = build, sampler_seed
        self._sampler = build(sampler_seed)

    def before_trial(self, study: Any, trial: Any) -> None:
        self._sampler = self._build(trial_seed(self._seed, trial.number))
        self._sampler.before_trial(study, trial)

    def infer_relative_search_space(self, study: Any, trial: Any) -> dict[str, Any]:
        return self._sampler.infer_relative_search_space(study, trial)

    def sample_relative(self, study: Any, trial: Any, search_space: Any) -> dict[str, Any]:
        return self._sampler.sample_relative(study, trial, search_space)

    def sample_independent(
        self, study: Any, trial: Any, param_name: str, param_distribution: Any
    ) -> Any:
        return self._sampler.sample_independent(study, trial, param_name, param_distribution)

    def after_trial(self, study: Any, trial: Any, state: Any, values: Any) -> None:
        self._sampler.after_trial(study, trial, state, values)

    def reseed_rng(self) -> None:
        self._sampler.reseed_rng()
