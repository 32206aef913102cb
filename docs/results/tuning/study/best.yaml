# @package _global_
# The best trial (21, value 438.43333333333334) of study 'rllab3' in /work/main/outputs/multirun/tune_reinforce/session6
# with its parameters {'algo.lr': 0.00503249075595263, 'algo.policy.std': 4.129101111126953, 'baseline.value': 48.332228189118354}, on the held-out seeds range(100,110).
# Run it (docs/guides/tuning.md): cp best.yaml experiments/<name>.yaml, then
#   python -m rllab3 -m +experiment=<name> [algo.episodes=... for the full budget]
defaults:
- override /env: continuous_cartpole
- override /algo: reinforce
- override /baseline: constant
- override /hydra/sweeper: basic
- _self_
baseline:
  name: constant
  value: 48.332228189118354
algo:
  name: reinforce
  episodes: 2000
  lr: 0.00503249075595263
  gamma: 0.98
  policy:
    hidden_size: 64
    init: normal
    std: 4.129101111126953
    squash: none
  log_every: 100
env:
  name: continuous_cartpole
  id: ContinuousCartPole-v0
  kwargs: null
  max_episode_steps: 500
  time_limit_terminal: true
threads: 1
eval:
  episodes: 100
  model: best
  seed: 1000000
logger:
  tensorboard: false
checkpoint:
  every_episodes: 500
  every_steps: 10000
experiment_name: rllab3_best
hydra:
  sweeper:
    params:
      seed: range(100,110)
