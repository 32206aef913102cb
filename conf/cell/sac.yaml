# @package _global_
# Study cell: Stable-Baselines3 SAC (Table 2); SB3 algorithms take no REINFORCE baseline.
defaults:
  - override /algo: sac
  - override /baseline: none
