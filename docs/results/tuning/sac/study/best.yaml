# @package _global_
# The best trial (4, value 486.68666666666667) of study 'rllab3' in /work/sacrun/tune
# with its parameters {'algo.learning_rate': 0.002789574430295683, 'algo.tau': 0.022790110416522014, 'algo.batch_size': 128}, on the held-out seeds range(100,110).
# Run it (docs/guides/tuning.md): cp best.yaml experiments/<name>.yaml, then
#   python -m rllab3 -m +experiment=<name> [algo.episodes=... for the full budget]
defaults:
- override /logger: none
- override /env: continuous_cartpole
- override /algo: sac
- override /baseline: none
- override /hydra/sweeper: basic
- _self_
baseline:
  name: none
algo:
  name: sac
  backend: sbx
  total_timesteps: 20000
  eval_freq: 5000
  eval_episodes: 5
  log_interval: 4
  policy: MlpPolicy
  n_envs: 1
  learning_rate: 0.002789574430295683
  buffer_size: 1000000
  learning_starts: 100
  batch_size: 128
  tau: 0.022790110416522014
  gamma: 0.99
  train_freq: 1
  gradient_steps: -1
  action_noise: null
  replay_buffer_kwargs: {}
  optimize_memory_usage: false
  n_steps: 1
  ent_coef: auto
  target_update_interval: 1
  target_entropy: auto
  use_sde: false
  sde_sample_freq: -1
  use_sde_at_warmup: false
  stats_window_size: 100
  policy_kwargs:
    net_arch:
    - 256
    - 256
    activation_fn: ReLU
env:
  name: continuous_cartpole
  id: ContinuousCartPole-v0
  kwargs: null
  max_episode_steps: 500
  time_limit_terminal: true
logger:
  tensorboard: false
  mlflow: null
  wandb: null
  video: false
  send_every: 100
threads: 1
eval:
  episodes: 100
  model: best
  seed: 1000000
checkpoint:
  every_episodes: 500
  every_steps: 10000
experiment_name: rllab3_best
hydra:
  sweeper:
    params:
      seed: range(100,110)
