# @package _global_
# Study cell: SAC with Table 4's hyperparameters through sbx, the SB3 authors' JAX port
# (algo.backend=sbx; the optional jax extra, installed by `make setup`). Same algorithm, same
# run directory as conf/cell/sac.yaml; about 2x the steps/s on one core (benchmarks/results.md),
# which is what brings the whole study under 30 minutes on 2 cores.
defaults:
  - /cell/sac
  - _self_

algo:
  backend: sbx
