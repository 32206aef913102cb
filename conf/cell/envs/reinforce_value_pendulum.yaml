# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the value baseline on env=pendulum.
defaults:
  - /cell/reinforce_value
  - override /env: pendulum
  - _self_

algo:
  episodes: 1000
