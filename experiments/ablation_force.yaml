# @package _global_
# Ablation: the force limit. The lab's env clipped the policy's sample to +-1 N; CartPole's own
# push is 10 N. The four REINFORCE cells x seeds 0-9 with the clip at +-10 N
# (env.kwargs.max_force), differing from experiments/study.yaml in that key only; the lab's
# setting is the study itself.
#   python -m rllab3 -m +experiment=ablation_force      (or: make ablations)
experiment_name: ablation_force

env:
  kwargs:
    max_force: 10.0

hydra:
  sweeper:
    params:
      +cell: reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: range(0,10)
