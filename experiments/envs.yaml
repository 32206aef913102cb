# @package _global_
# The new envs (issue #13, item 7): 5 seeds of each cell in conf/cell/envs/ (85 runs).
#   python -m rllab3 -m +experiment=envs hydra/launcher=joblib      (or: make envs)
# - PPO and SAC on Pendulum-v1, PPO on MountainCarContinuous-v0 and Acrobot-v1, DQN on
#   CartPole-v1 with rl-zoo3's tuned settings (hyperparams=zoo, docs/guides/presets.md);
# - REINFORCE with each baseline (the lab's settings, 1000 episodes) on Pendulum-v1, the discrete
#   CartPole-v1 and Acrobot-v1.
# Every run tests both models on 100 episodes; rl-zoo's numbers are of its final model
# (docs/results/envs/README.md compares like with like).
experiment_name: envs

hydra:
  sweeper:
    params:
      # The longest jobs first, so parallel jobs finish together.
      +cell: envs/sac_pendulum,envs/ppo_acrobot,envs/dqn_cartpole,envs/ppo_pendulum,envs/ppo_mountain_car_continuous,envs/reinforce_none_pendulum,envs/reinforce_constant_pendulum,envs/reinforce_normalized_pendulum,envs/reinforce_value_pendulum,envs/reinforce_none_cartpole,envs/reinforce_constant_cartpole,envs/reinforce_normalized_cartpole,envs/reinforce_value_cartpole,envs/reinforce_none_acrobot,envs/reinforce_constant_acrobot,envs/reinforce_normalized_acrobot,envs/reinforce_value_acrobot
      seed: 0,1,2,3,4
