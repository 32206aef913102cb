# @package _global_
# Ablation: the 500-step limit as truncation (gymnasium's reading: truncated=True, so PPO and SAC
# bootstrap from the last state) instead of the lab's terminal (gym 0.21's done=True at step 500).
# The study's cells x seeds 0-9, differing from experiments/study.yaml in env.time_limit_terminal
# only; the lab's setting is the study itself (make ablations compares against it).
#   python -m rllab3 -m +experiment=ablation_truncation      (or: make ablations)
experiment_name: ablation_truncation

env:
  time_limit_terminal: false

hydra:
  sweeper:
    params:
      # SAC first: the longest jobs start first, so parallel jobs finish together.
      +cell: sac_sbx,ppo,reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: range(0,10)
