# @package _global_
# The whole study: Table 1's grid and Table 2's grid, 10 seeds each (60 runs), with SAC through
# sbx (the cell sac_sbx: Table 4's SAC on the JAX port, about 2x SB3's steps/s, the same returns
# over 5 seeds; benchmarks/results.md). make reproduce then adds REINFORCE's seeds 10-19
# (experiments/study_seeds.yaml, same sweep directory): Table 1 from 20 seeds, Table 2 from 10.
#   python -m rllab3 -m +experiment=study        (or: make reproduce)
# experiments/study_sb3.yaml is the same grid with SAC through Stable-Baselines3 as the lab ran
# it (make reproduce SAC_BACKEND=sb3; SAC's runs take about twice as long).
#
# Hydra's basic sweeper takes the cartesian product of its parameters, and the two grids do not
# share one (REINFORCE sweeps baselines, SB3 sweeps algorithms and allows no baseline). So the
# study sweeps over *cells*: conf/cell/<cell>.yaml each select one algo + baseline pair, and the
# product cells x seeds is exactly the union table1 + table2. Job directories are named
# cell=<cell>,seed=<seed>; the report groups runs by their resolved config, not by these names.
experiment_name: study

hydra:
  sweeper:
    params:
      # SAC first: the longest jobs start first, so parallel jobs finish together.
      +cell: sac_sbx,ppo,reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: range(0,10)
