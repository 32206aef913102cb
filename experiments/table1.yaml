# @package _global_
# Table 1 of the study: REINFORCE with each baseline (none, b = 20, normalised returns, and the
# learned value baseline the report discusses but never ran) x 20 seeds, on the lab's budget
# (10000 training episodes, 100 test episodes of the best model). 80 runs.
#   python -m rllab3 -m +experiment=table1
defaults:
  - override /algo: reinforce

experiment_name: table1

hydra:
  sweeper:
    params:
      baseline: none,constant,normalized,value
      seed: range(0,20)
