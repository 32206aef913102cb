# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the none baseline on env=acrobot.
defaults:
  - /cell/reinforce_none
  - override /env: acrobot
  - _self_

algo:
  episodes: 1000
