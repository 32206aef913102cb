# @package _global_
# Study cell: REINFORCE without a baseline (Table 1, row 1).
defaults:
  - override /algo: reinforce
  - override /baseline: none
