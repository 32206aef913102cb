# @package _global_
# The whole study (30 runs) with SAC through Stable-Baselines3 (torch), the library the lab used;
# otherwise the same as experiments/study.yaml, which runs SAC through sbx. About 55 minutes on 2
# cores, five SAC runs of 15-20 minutes each.
#   python -m rllab3 -m +experiment=study_sb3    (or: make reproduce SAC_BACKEND=sb3)
experiment_name: study_sb3

hydra:
  sweeper:
    params:
      # SAC first: the longest jobs start first, so parallel jobs finish together.
      +cell: sac,ppo,reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: 0,1,2,3,4
