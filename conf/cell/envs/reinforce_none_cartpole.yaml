# @package _global_
# Experiment envs: REINFORCE (the lab's settings) with the none baseline on env=cartpole.
defaults:
  - /cell/reinforce_none
  - override /env: cartpole
  - _self_

algo:
  episodes: 1000
