# @package _global_
# Issue #16, item 6 (result: docs/results/tuning/): does tuning REINFORCE beat the lab's settings, or only noise?
# The constant baseline's three numbers, searched on seeds 0-2 at a reduced budget (2000 of the
# study's 10000 episodes); the pruner compares each seed's 100-episode moving average with the
# same seed of earlier trials every 100 episodes. About 40 trials x 3 seeds x 2000 episodes.
#   python -m rllab3 -m +experiment=tune_reinforce hydra/launcher=vectorized
# Then the best trial and the default on the held-out seeds 100-109 at the full budget:
#   cp <sweep dir>/best.yaml experiments/tuned_reinforce.yaml
#   python -m rllab3 -m +experiment=tuned_reinforce algo.episodes=10000
#   python -m rllab3 -m baseline=constant 'seed=range(100,110)'
# (docs/guides/tuning.md).
defaults:
  - override /hydra/sweeper: optuna
  - override /baseline: constant
  - _self_

experiment_name: tune_reinforce

algo:
  episodes: 2000

hydra:
  sweeper:
    n_trials: 40
    seeds: [0, 1, 2]
    objective: mean
    pruner: median
    n_startup_trials: 5
    n_warmup: 500           # episodes before a run may be pruned
    report_every: 100
    params:
      algo.lr: tag(log, interval(1e-4, 3e-2))
      algo.policy.std: interval(0.5, 6.0)
      baseline.value: interval(0.0, 100.0)
