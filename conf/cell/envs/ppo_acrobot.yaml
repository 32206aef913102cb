# @package _global_
# Experiment envs: PPO on Acrobot-v1 with rl-zoo3's tuned settings (hyperparams=zoo: the
# installed rl_zoo3's hyperparams/ppo.yml, normalize included; docs/guides/presets.md).
defaults:
  - /cell/ppo
  - override /env: acrobot
  - override /hyperparams: zoo
  - _self_
