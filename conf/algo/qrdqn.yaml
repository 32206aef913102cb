# QR-DQN (quantile regression DQN) through sb3-contrib; the trainer is src/rllab3/algorithms/sb3.py,
# the schema (derived from sb3_contrib.QRDQN's constructor) src/rllab3/algorithms/sb3_config.py.
# Only rllab3's keys and what differs from sb3_contrib.QRDQN's defaults are written here; every
# other argument of the class is a key of the same name at the class's default (composed from the
# class itself: `python -m rllab3 algo=qrdqn --help` lists them). Set any of them from the command
# line, e.g. algo.learning_rate=2.3e-3 algo.target_update_interval=10
# '+algo.policy_kwargs={n_quantiles: 50}'; a misspelt key or a bad value is refused before training.
# Discrete actions only: env=cartpole.
# losses.csv `loss`: sb3-contrib's train/loss, the quantile Huber loss of the return
# distribution (mean over the last train() call's gradient steps).
defaults:
  - /sb3_defaults@_here_: qrdqn  # the class's defaults, then this file's keys
  # Baselines are REINFORCE's: QRDQN records baseline=none (baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: qrdqn
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 4           # SB3's learn(log_interval): episodes between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)
