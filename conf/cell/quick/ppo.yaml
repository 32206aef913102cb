# @package _global_
# The ppo cell on a smoke-test budget (experiment quick): one rollout of n_steps = 2048.
defaults:
  - /cell/ppo
  - _self_

algo:
  total_timesteps: 2048
