# MaskablePPO (PPO with invalid action masking) through sb3-contrib; the trainer is
# src/rllab3/algorithms/sb3.py, the schema (derived from sb3_contrib.MaskablePPO's constructor)
# src/rllab3/algorithms/sb3_config.py. Only rllab3's keys and what differs from
# sb3_contrib.MaskablePPO's defaults are written here; every other argument of the class is a key of
# the same name at the class's default (composed from the class itself: `python -m rllab3
# algo=maskable_ppo --help` lists them). Set any of them from the command line, e.g.
# algo.n_steps=256 algo.batch_size=32; a misspelt key or a bad value is refused before training.
# Discrete actions only, and an env with action_masks() (env=masked_choice); an env without
# is refused before anything is written. Model selection, the test and `python -m
# rllab3.evaluate` pass the masks (sb3-contrib's get_action_masks).
# losses.csv `loss`: sb3-contrib's train/loss = policy_gradient_loss + ent_coef * entropy_loss
# + vf_coef * value_loss (its last minibatch), as PPO's; every other train/* value has its own
# column.
defaults:
  - /sb3_defaults@_here_: maskable_ppo  # the class's defaults, then this file's keys
  # Baselines are REINFORCE's: MaskablePPO records baseline=none (baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: maskable_ppo
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 1           # SB3's learn(log_interval): rollouts between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)
