# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the constant baseline on env=cartpole.
defaults:
  - /cell/reinforce_constant
  - override /env: cartpole
  - _self_

algo:
  episodes: 1000
