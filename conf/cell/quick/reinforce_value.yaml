# @package _global_
# The reinforce_value cell on a smoke-test budget (experiment quick).
defaults:
  - /cell/reinforce_value
  - _self_

algo:
  episodes: 30
