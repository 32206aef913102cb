# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the value baseline on env=acrobot.
defaults:
  - /cell/reinforce_value
  - override /env: acrobot
  - _self_

algo:
  episodes: 1000
