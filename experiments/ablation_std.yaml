# @package _global_
# Ablation: the policy's std. The lab's code used std 5; its text says sigma^2 = 5, i.e. std
# sqrt(5) = 2.236. The four REINFORCE cells x seeds 0-9 at std sqrt(5), differing from
# experiments/study.yaml in algo.policy.std only; the lab's setting is the study itself.
#   python -m rllab3 -m +experiment=ablation_std      (or: make ablations)
experiment_name: ablation_std

algo:
  policy:
    std: 2.23606797749979

hydra:
  sweeper:
    params:
      +cell: reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: range(0,10)
