# @package _global_
# Experiment envs: DQN on CartPole-v1 with rl-zoo's settings (hyperparams/dqn.yml,
# docs/study/envs-reference.md).
defaults:
  - override /algo: dqn
  - override /baseline: none
  - override /env: cartpole
  - _self_

algo:
  total_timesteps: 50000
  learning_rate: 2.3e-3
  batch_size: 64
  buffer_size: 100000
  learning_starts: 1000
  gamma: 0.99
  target_update_interval: 10
  train_freq: 256
  gradient_steps: 128
  exploration_fraction: 0.16
  exploration_final_eps: 0.04
  policy_kwargs:
    net_arch: [256, 256]
