# @package _global_
# Issue #16, item 6: SAC's learning rate, soft-update coefficient and batch size, searched on
# seeds 0-2 at a reduced budget (20000 of Table 4's 100000 timesteps), through sbx like the
# study's SAC cell (conf/cell/sac_sbx.yaml: the same algorithm, about 2x SB3's steps/s). The
# pruner compares each model-selection evaluation (every algo.eval_freq steps) with the same
# seed's in earlier trials.
#   python -m rllab3 -m +experiment=tune_sac hydra/launcher=joblib
# Then the best trial and the default on the held-out seeds 100-109 at the full budget:
#   cp <sweep dir>/best.yaml experiments/tuned_sac.yaml
#   python -m rllab3 -m +experiment=tuned_sac algo.total_timesteps=100000 algo.eval_freq=10000
#   python -m rllab3 -m +cell=sac_sbx 'seed=range(100,110)'
# (docs/guides/tuning.md).
defaults:
  - /cell/sac_sbx
  - override /hydra/sweeper: optuna
  - _self_

experiment_name: tune_sac

algo:
  total_timesteps: 20000
  eval_freq: 5000

hydra:
  sweeper:
    n_trials: 12
    seeds: [0, 1, 2]
    objective: mean
    pruner: median
    n_startup_trials: 4
    n_warmup: 10000         # env steps before a run may be pruned
    params:
      algo.learning_rate: tag(log, interval(1e-4, 3e-3))
      algo.tau: tag(log, interval(1e-3, 5e-2))
      algo.batch_size: choice(64, 128, 256)
