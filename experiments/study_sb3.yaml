# @package _global_
# The whole study (60 runs) with SAC through Stable-Baselines3 (torch), the library the lab used;
# otherwise the same as experiments/study.yaml, which runs SAC through sbx (SAC's runs take
# 15-20 minutes each here, twice sbx's). make reproduce SAC_BACKEND=sb3 adds REINFORCE's seeds
# 10-19 (experiments/study_seeds.yaml with experiment_name=study_sb3).
#   python -m rllab3 -m +experiment=study_sb3    (or: make reproduce SAC_BACKEND=sb3)
experiment_name: study_sb3

hydra:
  sweeper:
    params:
      # SAC first: the longest jobs start first, so parallel jobs finish together.
      +cell: sac,ppo,reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: range(0,10)
