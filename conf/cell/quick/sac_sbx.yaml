# @package _global_
# The sac_sbx cell on a smoke-test budget (experiment quick): 400 gradient steps after learning_starts.
defaults:
  - /cell/sac_sbx
  - _self_

algo:
  total_timesteps: 500
