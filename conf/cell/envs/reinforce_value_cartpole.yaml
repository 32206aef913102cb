# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the value baseline on env=cartpole.
defaults:
  - /cell/reinforce_value
  - override /env: cartpole
  - _self_

algo:
  episodes: 1000
