# TRPO (trust region policy optimisation) through sb3-contrib; the trainer is
# src/rllab3/algorithms/sb3.py, the schema (derived from sb3_contrib.TRPO's constructor)
# src/rllab3/algorithms/sb3_config.py. Only rllab3's keys and what differs from sb3_contrib.TRPO's
# defaults are written here; every other argument of the class is a key of the same name at the
# class's default (composed from the class itself: `python -m rllab3 algo=trpo --help` lists them).
# Set any of them from the command line, e.g. algo.n_steps=512 algo.cg_damping=1e-3
# algo.n_critic_updates=20; a misspelt key or a bad value is refused before training.
# Discrete (env=cartpole) and continuous (env=continuous_cartpole) actions.
# losses.csv `loss`: value_loss - policy_objective: the critic's MSE (what its optimiser
# minimises) and the surrogate objective the KL-constrained step maximises, negated, as
# sb3-contrib logs them (train/value_loss, train/policy_objective; their own columns too, with
# kl_divergence_loss, is_line_search_success and every other train/* value).
defaults:
  - /sb3_defaults@_here_: trpo  # the class's defaults, then this file's keys
  # Baselines are REINFORCE's: TRPO records baseline=none (baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: trpo
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 1           # SB3's learn(log_interval): rollouts between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)
