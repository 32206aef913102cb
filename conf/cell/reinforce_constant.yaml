# @package _global_
# Study cell: REINFORCE with the constant baseline b = 20 (Table 1, row 2).
defaults:
  - override /algo: reinforce
  - override /baseline: constant
