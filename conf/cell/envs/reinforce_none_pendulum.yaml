# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the none baseline on env=pendulum.
defaults:
  - /cell/reinforce_none
  - override /env: pendulum
  - _self_

algo:
  episodes: 1000
