"""Hyperparameter tuning with Optuna (``hydra/sweeper=optuna``, see docs/guides/tuning.md).

The sweeper (``hydra_plugins.rllab3_optuna_sweeper``) asks Optuna for trials and launches each
trial's seeds as jobs through the configured Hydra launcher; this package holds what both sides
need and what can be tested without Hydra:

- :mod:`~rllab3.tuning.space`: the search space in Hydra's sweep grammar, as Optuna
  distributions, and a trial's parameters back as job overrides;
- :mod:`~rllab3.tuning.settings`: the sweeper's keys, checked before anything starts;
- :mod:`~rllab3.tuning.trial`: how a job finds its trial and reports to it (pruning);
- :mod:`~rllab3.tuning.study`: storage, sampler, pruner, and a trial's value from its seeds;
- :mod:`~rllab3.tuning.sampler`: the sampler seeded per trial (no draw replayed by a continued
  or shared study);
- :mod:`~rllab3.tuning.results`: ``optimization_results.yaml``, ``best.yaml`` and the plots.

Optuna is imported inside functions only: nothing here costs an import unless tuning.
"""
