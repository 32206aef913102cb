# @package _global_
# The reinforce_constant cell on a smoke-test budget (experiment quick).
defaults:
  - /cell/reinforce_constant
  - _self_

algo:
  episodes: 30
