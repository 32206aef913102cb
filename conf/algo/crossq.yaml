# CrossQ (SAC without target networks, batch-normalised critics) through sb3-contrib; the trainer is
# src/rllab3/algorithms/sb3.py, the schema (derived from sb3_contrib.CrossQ's constructor)
# src/rllab3/algorithms/sb3_config.py. Only rllab3's keys and what differs from sb3_contrib.CrossQ's
# defaults are written here; every other argument of the class is a key of the same name at the
# class's default (composed from the class itself: `python -m rllab3 algo=crossq --help` lists
# them). Set any of them from the command line, e.g. algo.policy_delay=1
# '+algo.policy_kwargs={net_arch: [256, 256]}'; a misspelt key or a bad value is refused before
# training.
# Continuous actions only (env=continuous_cartpole, env=pendulum).
# losses.csv `loss`: actor_loss + critic_loss (as SAC's; empty where a dump saw no delayed
# actor update, policy_delay); ent_coef_loss and every other train/* value have their own columns.
defaults:
  - /sb3_defaults@_here_: crossq  # the class's defaults, then this file's keys
  # Baselines are REINFORCE's: CrossQ records baseline=none (baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: crossq
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 4           # SB3's learn(log_interval): episodes between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)
