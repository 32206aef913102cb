# @package _global_
# The study's grid (the same cells x 5 seeds) on smoke-test budgets: REINFORCE 30 episodes,
# PPO one rollout (2048 timesteps), SAC 500 timesteps, 5 test episodes each. A couple of
# minutes on 2 cores; checks the whole pipeline, not the results.
#   python -m rllab3 -m +experiment=quick        (or: make reproduce QUICK=1)
# The budgets live in conf/cell/quick/<cell>.yaml (each extends conf/cell/<cell>.yaml): the
# budget key differs per algorithm (algo.episodes / algo.total_timesteps), so it cannot be one
# global override here.
experiment_name: quick

eval:
  episodes: 5

hydra:
  sweeper:
    params:
      +cell: quick/reinforce_none,quick/reinforce_constant,quick/reinforce_normalized,quick/reinforce_value,quick/ppo,quick/sac_sbx
      seed: 0,1,2,3,4
