# A2C through Stable-Baselines3; the trainer is src/rllab3/algorithms/sb3.py, the schema (derived
# from stable_baselines3.A2C's constructor) src/rllab3/algorithms/sb3_config.py.
# Every key below `n_envs` is an argument of stable_baselines3.A2C of the same name, with SB3's
# default written out. Set any of them from the command line, e.g. algo.n_steps=8
# algo.policy_kwargs.net_arch=[128,128]; a misspelt key or a bad value is refused before training.
# Discrete (env=cartpole) and continuous (env=continuous_cartpole) actions.
# losses.csv `loss`: policy_loss + ent_coef * entropy_loss + vf_coef * value_loss (what A2C
# minimises, SB3's a2c.py); every train/* value has its own column.
defaults:
  # Baselines are REINFORCE's: A2C records baseline=none (an explicit baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: a2c
backend: sb3              # sbx has no A2C: sb3 only
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 100         # SB3's learn(log_interval): rollouts between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv); a rollout is
                          # n_steps x n_envs steps

learning_rate: 7.0e-4
n_steps: 5                # env steps per env per rollout (per update)
gamma: 0.99
gae_lambda: 1.0           # 1: plain n-step advantages
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5        # .inf: no gradient clipping
rms_prop_eps: 1.0e-5
use_rms_prop: true        # RMSprop (alpha 0.99) as in the A2C paper; false: Adam
use_sde: false
sde_sample_freq: -1
normalize_advantage: false
stats_window_size: 100
policy_kwargs:            # arguments of the policy class (ActorCriticPolicy for MlpPolicy)
  net_arch: [64, 64]      # SB3's default: separate 64-64 actor and critic networks
  activation_fn: Tanh     # a torch.nn class by name
