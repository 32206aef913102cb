# @package _global_
# The reinforce_none cell on a smoke-test budget (experiment quick).
defaults:
  - /cell/reinforce_none
  - _self_

algo:
  episodes: 30
