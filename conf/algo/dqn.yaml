# DQN through Stable-Baselines3; the trainer is src/rllab3/algorithms/sb3.py, the schema (derived
# from stable_baselines3.DQN's constructor) src/rllab3/algorithms/sb3_config.py.
# Every key below `n_envs` is an argument of stable_baselines3.DQN of the same name, with SB3's
# default written out (rl-zoo's CartPole-v1 preset differs: see its hyperparams/dqn.yml).
# Discrete actions only: env=cartpole.
# losses.csv `loss`: SB3's train/loss, the Huber loss of the Q-values (mean over the last
# train() call's gradient steps).
defaults:
  # Baselines are REINFORCE's: DQN records baseline=none (an explicit baseline=... is an error).
  - override /baseline@_global_.baseline: none
  - _self_

name: dqn
# sb3 (default): stable_baselines3.DQN. sbx: sbx.DQN (JAX; pip install -e '.[jax]'). sbx's DQN
# does not clip gradients: with sbx set algo.max_grad_norm=inf (other values are refused).
backend: sb3
total_timesteps: 100000
eval_freq: 10000          # model selection: evaluate every N env steps (all envs together),
eval_episodes: 5          # N deterministic (greedy) episodes; a strictly better mean -> best_model.zip
log_interval: 4           # SB3's learn(log_interval): episodes between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)

learning_rate: 1.0e-4
buffer_size: 1000000
learning_starts: 100      # uniform random actions before learning starts
batch_size: 32
tau: 1.0                  # 1: hard target update
gamma: 0.99
train_freq: 4             # train every 4 env steps ([n, episode] also accepted)
gradient_steps: 1
replay_buffer_kwargs: {}
optimize_memory_usage: false
n_steps: 1                # n-step returns (1: plain DQN)
target_update_interval: 10000  # env steps between target network updates
exploration_fraction: 0.1      # share of total_timesteps over which epsilon decays
exploration_initial_eps: 1.0
exploration_final_eps: 0.05
max_grad_norm: 10.0       # .inf: no gradient clipping
stats_window_size: 100
policy_kwargs:            # arguments of the policy class (DQNPolicy for MlpPolicy)
  net_arch: [64, 64]      # SB3's default Q-network
  activation_fn: ReLU     # a torch.nn class by name
