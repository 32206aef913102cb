# @package _global_
# The study's REINFORCE seeds 10-19: Table 1 from 20 seeds per baseline (REINFORCE's CIs need
# them; its runs are cheap, a group of seeds per process with hydra/launcher=vectorized), while
# PPO and SAC stay at experiments/study.yaml's 10. Run it into the study's sweep directory:
#   python -m rllab3 -m +experiment=study_seeds hydra.sweep.dir=<the study's sweep dir>
# (make reproduce does; experiment_name=study_sb3 for the SB3 study). Hydra's basic sweeper takes
# the product of its parameters, so "20 seeds of these cells, 10 of those" is two sweeps.
experiment_name: study

hydra:
  sweeper:
    params:
      +cell: reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: range(10,20)
