# @package _global_
# Experiment envs: DQN on CartPole-v1 with rl-zoo3's tuned settings (hyperparams=zoo: the
# installed rl_zoo3's hyperparams/dqn.yml, docs/guides/presets.md).
defaults:
  - override /algo: dqn
  - override /baseline: none
  - override /env: cartpole
  - override /hyperparams: zoo
  - _self_
