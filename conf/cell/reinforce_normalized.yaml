# @package _global_
# Study cell: REINFORCE with returns-to-go normalised per episode (Table 1, row 3).
defaults:
  - override /algo: reinforce
  - override /baseline: normalized
