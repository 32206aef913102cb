# @package _global_
# Experiment envs: PPO on Acrobot-v1 with rl-zoo's settings (hyperparams/ppo.yml,
# docs/study/envs-reference.md).
defaults:
  - /cell/ppo
  - override /env: acrobot
  - _self_

algo:
  n_envs: 16
  total_timesteps: 1000000
  n_steps: 256
  gae_lambda: 0.94
  gamma: 0.99
  n_epochs: 4
  ent_coef: 0.0
