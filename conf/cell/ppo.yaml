# @package _global_
# Study cell: Stable-Baselines3 PPO (Table 2); SB3 algorithms take no REINFORCE baseline.
defaults:
  - override /algo: ppo
  - override /baseline: none
