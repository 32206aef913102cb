# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the normalized baseline on env=pendulum.
defaults:
  - /cell/reinforce_normalized
  - override /env: pendulum
  - _self_

algo:
  episodes: 1000
