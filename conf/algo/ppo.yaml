# PPO through Stable-Baselines3 as the lab ran it (docs/lab-setup.md); the trainer is
# src/rllab3/algorithms/sb3.py, the schema src/rllab3/algorithms/sb3_config.py.
# Every key below `n_envs` is an argument of stable_baselines3.PPO of the same name: Table 3's
# values, and SB3's defaults (which the lab kept) written out. Set any of them from the command
# line, e.g. algo.n_steps=512 algo.policy_kwargs.net_arch=[128,128]; a misspelt key or a bad
# value is refused before training.
# losses.csv `loss`: SB3's train/loss = policy_gradient_loss + ent_coef * entropy_loss
# + vf_coef * value_loss (its last minibatch); every other train/* value has its own column.
defaults:
  # Baselines are REINFORCE's: PPO records baseline=none (an explicit baseline=... is an error).
  # The package is the primary config's `baseline`, not algo.baseline.
  - override /baseline@_global_.baseline: none
  - _self_

name: ppo
# sb3 (default): stable_baselines3.PPO. sbx: sbx.PPO (JAX; pip install -e '.[jax]'), same keys;
# with sbx use_sde must stay false; activation_fn names a flax.linen function (Tanh -> tanh).
backend: sb3
total_timesteps: 100000   # Table 3; SB3 rounds up to whole rollouts (49 x 2048 = 100352)
eval_freq: 10000          # model selection (the lab's EvalCallback): evaluate every N env steps,
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 1           # SB3's learn(log_interval): rollouts between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv); a rollout is
                          # n_steps x n_envs steps (rl-zoo's Pendulum preset: 4)

learning_rate: 3.0e-4     # Table 3
n_steps: 2048             # Table 3: env steps per rollout (per update)
batch_size: 64            # Table 3: minibatch size
n_epochs: 10              # Table 3: passes over each rollout
gamma: 0.99
gae_lambda: 0.95          # Table 3
clip_range: 0.2           # Table 3
clip_range_vf: null
normalize_advantage: true
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5        # .inf: no gradient clipping
use_sde: false
sde_sample_freq: -1
target_kl: null
stats_window_size: 100
policy_kwargs:            # arguments of the policy class (ActorCriticPolicy for MlpPolicy)
  net_arch: [64, 64]      # SB3's default: separate 64-64 actor and critic networks; for
                          # different sizes replace it: ~algo.policy_kwargs.net_arch
                          # '+algo.policy_kwargs.net_arch={pi:[64,64],vf:[128,128]}'
  activation_fn: Tanh     # a torch.nn class by name
