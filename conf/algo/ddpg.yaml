# DDPG through Stable-Baselines3; the trainer is src/rllab3/algorithms/sb3.py, the schema (derived
# from stable_baselines3.DDPG's constructor) src/rllab3/algorithms/sb3_config.py.
# Every key below `n_envs` is an argument of stable_baselines3.DDPG of the same name, with SB3's
# default written out (SB3's DDPG is its TD3 with policy_delay 1 and no target smoothing).
# Continuous actions only (env=continuous_cartpole).
# losses.csv `loss`: actor_loss + critic_loss; every train/* value has its own column.
defaults:
  # Baselines are REINFORCE's: DDPG records baseline=none (an explicit baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: ddpg
# sb3 (default): stable_baselines3.DDPG. sbx: sbx.DDPG (JAX; pip install -e '.[jax]'), same keys
# (learning_rate is the actor's and the critic's); optimize_memory_usage must stay false.
backend: sb3
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 4           # SB3's learn(log_interval): episodes between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)

learning_rate: 1.0e-3
buffer_size: 1000000
learning_starts: 100      # uniform random actions before learning starts
batch_size: 256
tau: 0.005
gamma: 0.99
train_freq: 1             # ([n, episode] also accepted)
gradient_steps: 1         # -1: as many as env steps in the rollout
# Exploration noise: null (SB3's default: none) or e.g. {kind: normal, sigma: 0.1}, or
# {kind: ornstein_uhlenbeck, sigma: 0.1} (see td3.yaml)
action_noise: null
replay_buffer_kwargs: {}
optimize_memory_usage: false
n_steps: 1                # n-step returns
policy_kwargs:            # arguments of the policy class (TD3Policy for MlpPolicy)
  net_arch: [400, 300]    # SB3's default actor and critic ({pi: .., qf: ..} splits them)
  activation_fn: ReLU     # a torch.nn class by name
