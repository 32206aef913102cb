# @package _global_
# Table 2 of the study: Stable-Baselines3 PPO and SAC x 10 seeds, on the lab's budget (100000
# timesteps, 100 deterministic test episodes). SB3 algorithms take no REINFORCE baseline, hence
# baseline none for both. 20 runs.
#   python -m rllab3 -m +experiment=table2
defaults:
  - override /baseline: none

experiment_name: table2

hydra:
  sweeper:
    params:
      algo: ppo,sac
      seed: range(0,10)
