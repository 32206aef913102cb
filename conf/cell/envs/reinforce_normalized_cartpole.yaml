# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the normalized baseline on env=cartpole.
defaults:
  - /cell/reinforce_normalized
  - override /env: cartpole
  - _self_

algo:
  episodes: 1000
