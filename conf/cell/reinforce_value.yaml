# @package _global_
# Study cell: REINFORCE with a learned state-value baseline (report 2.1; not run in the lab).
defaults:
  - override /algo: reinforce
  - override /baseline: value
