# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the constant baseline on env=acrobot.
defaults:
  - /cell/reinforce_constant
  - override /env: acrobot
  - _self_

algo:
  episodes: 1000
