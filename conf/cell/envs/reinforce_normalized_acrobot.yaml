# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the normalized baseline on env=acrobot.
defaults:
  - /cell/reinforce_normalized
  - override /env: acrobot
  - _self_

algo:
  episodes: 1000
