# @package _global_
# Experiment envs: PPO on MountainCarContinuous-v0 with rl-zoo3's tuned settings
# (hyperparams=zoo: the installed rl_zoo3's hyperparams/ppo.yml, normalize included;
# docs/guides/presets.md).
defaults:
  - /cell/ppo
  - override /env: mountain_car_continuous
  - override /hyperparams: zoo
  - _self_
