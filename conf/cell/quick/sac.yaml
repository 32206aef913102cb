# @package _global_
# The sac cell on a smoke-test budget (experiment quick): 400 gradient steps after learning_starts.
defaults:
  - /cell/sac
  - _self_

algo:
  total_timesteps: 500
