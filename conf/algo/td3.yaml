# TD3 through Stable-Baselines3; the trainer is src/rllab3/algorithms/sb3.py, the schema (derived
# from stable_baselines3.TD3's constructor) src/rllab3/algorithms/sb3_config.py.
# Every key below `n_envs` is an argument of stable_baselines3.TD3 of the same name, with SB3's
# default written out. Continuous actions only (env=continuous_cartpole).
# losses.csv `loss`: actor_loss + critic_loss (empty where a dump saw no delayed actor update);
# every train/* value has its own column.
defaults:
  # Baselines are REINFORCE's: TD3 records baseline=none (an explicit baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: td3
# sb3 (default): stable_baselines3.TD3. sbx: sbx.TD3 (JAX; pip install -e '.[jax]'), same keys;
# with sbx optimize_memory_usage must stay false; activation_fn names a flax.linen function.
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
# Exploration noise added to the actor's actions: null (SB3's default: none), or e.g.
# {kind: normal, sigma: 0.1} (rl-zoo's), {kind: ornstein_uhlenbeck, sigma: 0.1, theta: 0.15,
# dt: 0.01}; the same mean/sigma in every action dimension. From the command line:
# algo.action_noise='{kind:normal,sigma:0.1}'
action_noise: null
replay_buffer_kwargs: {}
optimize_memory_usage: false
n_steps: 1                # n-step returns
policy_delay: 2           # critic updates per actor (and target) update
target_policy_noise: 0.2  # target policy smoothing
target_noise_clip: 0.5
stats_window_size: 100
policy_kwargs:            # arguments of the policy class (TD3Policy for MlpPolicy)
  net_arch: [400, 300]    # SB3's default actor and critics ({pi: .., qf: ..} splits them)
  activation_fn: ReLU     # a torch.nn class by name
