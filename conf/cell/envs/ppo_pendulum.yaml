# @package _global_
# Experiment envs: PPO on Pendulum-v1 with rl-zoo's tuned settings (hyperparams/ppo.yml,
# docs/study/envs-reference.md); every other argument SB3's default, as in conf/algo/ppo.yaml.
defaults:
  - /cell/ppo
  - override /env: pendulum
  - _self_

algo:
  n_envs: 4
  total_timesteps: 100000
  n_steps: 1024
  gae_lambda: 0.95
  gamma: 0.9
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: 1.0e-3
  clip_range: 0.2
  use_sde: true
  sde_sample_freq: 4
