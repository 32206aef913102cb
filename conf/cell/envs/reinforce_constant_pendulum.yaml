# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the constant baseline on env=pendulum.
defaults:
  - /cell/reinforce_constant
  - override /env: pendulum
  - _self_

algo:
  episodes: 1000
