# @package _global_
# Experiment envs: SAC on Pendulum-v1 with rl-zoo3's settings (hyperparams=zoo: the installed
# rl_zoo3's hyperparams/sac.yml: 20k steps, lr 1e-3, SB3's defaults otherwise, so batch_size 256
# and one gradient step per env step, not the lab's 64 / -1 of conf/algo/sac.yaml); through sbx,
# the same algorithm at ~2x the speed (a cell's own value wins over the preset).
defaults:
  - /cell/sac
  - override /env: pendulum
  - override /hyperparams: zoo
  - _self_

algo:
  backend: sbx
