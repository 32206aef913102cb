# @package _global_
# Experiment envs: SAC on Pendulum-v1 with rl-zoo's settings (hyperparams/sac.yml: 20k steps,
# lr 1e-3, SB3's defaults otherwise, so batch_size 256 and one gradient step per env step, not
# the lab's 64 / -1 of conf/algo/sac.yaml); through sbx, the same algorithm at ~2x the speed.
defaults:
  - /cell/sac
  - override /env: pendulum
  - _self_

algo:
  backend: sbx
  total_timesteps: 20000
  learning_rate: 1.0e-3
  batch_size: 256
  gradient_steps: 1
