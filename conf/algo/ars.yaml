# ARS (augmented random search) through sb3-contrib; the trainer is src/rllab3/algorithms/sb3.py,
# the schema (derived from sb3_contrib.ARS's constructor) src/rllab3/algorithms/sb3_config.py. Only
# rllab3's keys and what differs from sb3_contrib.ARS's defaults are written here; every other
# argument of the class is a key of the same name at the class's default (composed from the class
# itself: `python -m rllab3 algo=ars --help` lists them). Set any of them from the command line,
# e.g. algo.n_delta=2 algo.delta_std=0.02 algo.n_top=1; a misspelt key or a bad value is refused
# before training.
# Discrete (env=cartpole) and continuous (env=continuous_cartpole) actions. Its training
# episodes (rewards.csv) are its candidate policies' evaluations, n_eval_episodes per candidate.
# losses.csv `loss`: -candidate_return. ARS has no gradient loss: its update steps along the
# finite-difference gradient of the mean return of its 2 * n_delta candidates (perturbed
# weights); candidate_return is that mean (per episode, alive_bonus_offset per step included),
# negated so that lower is better as for every other loss. step_size, delta_std, learning_rate
# and iterations have their own columns.
defaults:
  - /sb3_defaults@_here_: ars  # the class's defaults, then this file's keys
  # Baselines are REINFORCE's: ARS records baseline=none (baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: ars
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 1           # SB3's learn(log_interval): updates between logger dumps (losses.csv)
policy: LinearPolicy      # the ARS paper's (and rl-zoo's) linear policy; ARS has no default
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)
