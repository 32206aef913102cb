# @package _global_
# The reinforce_normalized cell on a smoke-test budget (experiment quick).
defaults:
  - /cell/reinforce_normalized
  - _self_

algo:
  episodes: 30
