# @package _global_
# Experiment envs: PPO on Pendulum-v1 with rl-zoo3's tuned settings (hyperparams=zoo: the
# installed rl_zoo3's hyperparams/ppo.yml; every other argument SB3's default, as rl-zoo3 runs it;
# docs/guides/presets.md).
defaults:
  - /cell/ppo
  - override /env: pendulum
  - override /hyperparams: zoo
  - _self_
