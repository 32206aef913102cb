# @package _global_
# Experiment envs: PPO on MountainCarContinuous-v0 with rl-zoo's tuned settings
# (hyperparams/ppo.yml, docs/study/envs-reference.md).
defaults:
  - /cell/ppo
  - override /env: mountain_car_continuous
  - _self_

algo:
  n_envs: 1
  total_timesteps: 20000
  batch_size: 256
  n_steps: 8
  gamma: 0.9999
  learning_rate: 7.77e-5
  ent_coef: 0.00429
  clip_range: 0.1
  n_epochs: 10
  gae_lambda: 0.9
  max_grad_norm: 5.0
  vf_coef: 0.19
  use_sde: true
  policy_kwargs:
    log_std_init: -3.29
    ortho_init: false
