# SAC through Stable-Baselines3 as the lab ran it (docs/lab-setup.md); the trainer is
# src/rllab3/algorithms/sb3.py, the schema src/rllab3/algorithms/sb3_config.py.
# Every key below `n_envs` is an argument of stable_baselines3.SAC of the same name: Table 4's
# values, the lab's code for the rest, and SB3's defaults (which the lab kept) written out. Set
# any of them from the command line, e.g. algo.batch_size=256
# algo.policy_kwargs.net_arch=[64,64]; a misspelt key or a bad value is refused before training.
# losses.csv `loss`: actor_loss + critic_loss (the two networks' objectives);
# ent_coef_loss (the temperature's) and every other train/* value have their own columns.
defaults:
  # Baselines are REINFORCE's: SAC records baseline=none (an explicit baseline=... is an error).
  # The package is the primary config's `baseline`, not algo.baseline.
  - override /baseline@_global_.baseline: none
  - _self_

name: sac
# sb3 (default): stable_baselines3.SAC (torch). sbx: sbx.SAC, the SB3 authors' JAX port (package
# sbx-rl; install with pip install -e '.[jax]'), same run directory, same hyperparameters:
# Table 4 is honoured exactly (sbx soft-updates the target after every gradient step, i.e.
# target_update_interval 1; ent_coef auto is the same learned temperature, initial value 1).
# With sbx: target_update_interval must stay 1, optimize_memory_usage false, use_sde false
# (sbx has no such argument / no gSDE: other values are refused); activation_fn and
# optimizer_class name flax.linen / optax functions (ReLU -> relu, AdamW -> adamw); policy_kwargs
# take sbx's SACPolicy arguments (e.g. layer_norm, dropout_rate). Different library, different
# random streams: the same seed does not give SB3's episodes.
backend: sb3
total_timesteps: 100000   # Table 4
eval_freq: 10000          # model selection (the lab's EvalCallback): evaluate every N env steps,
eval_episodes: 5          # N deterministic episodes; a strictly better mean -> best_model.zip
log_interval: 4           # SB3's learn(log_interval): episodes between logger dumps (losses.csv)
policy: MlpPolicy
n_envs: 1                 # training envs (SB3's make_vec_env, a DummyVecEnv)

learning_rate: 3.0e-4     # Table 4
buffer_size: 1000000      # Table 4
learning_starts: 100      # Table 4: uniform random actions before learning starts
batch_size: 64            # Table 4 (SB3's default is 256)
tau: 0.005                # Table 4: soft target update coefficient
gamma: 0.99               # Table 4
train_freq: 1             # the lab: train after every env step ([n, episode] also accepted)
gradient_steps: -1        # the lab: -1 = as many as env steps in the rollout, i.e. 1 per step
action_noise: null        # SB3's default: none (SAC explores by its entropy); see td3.yaml
replay_buffer_kwargs: {}
optimize_memory_usage: false
n_steps: 1                # n-step returns (1: plain SAC)
ent_coef: auto            # the lab: learned temperature (auto_0.1 sets its initial value)
target_update_interval: 1 # Table 4
target_entropy: auto      # -dim(action) = -1
use_sde: false
sde_sample_freq: -1
use_sde_at_warmup: false
stats_window_size: 100
policy_kwargs:            # arguments of the policy class (SACPolicy for MlpPolicy)
  net_arch: [256, 256]    # SB3's default: 256-256 actor and critics (a {pi: .., qf: ..}
                          # mapping replaces it as for PPO, see ppo.yaml)
  activation_fn: ReLU     # a torch.nn class by name
