# The lab report's own numbers and names (docs/lab-report.md): the one place they
# live. The report code reads them from here (rllab3.report.reference) and never types them.
#
# Every number below is ONE unseeded run of the original lab (docs/lab-setup.md). A
# reference value is shown beside a group of runs only when the group's resolved config matches
# the `match` keys (dotted config keys). Budgets are not matched: a group trained or tested on
# another budget than `budget` still gets the number, marked with a dagger and a note.

source: "Lab 3 report (single unseeded runs)"

# The lab's study: the runs of these experiments (their config.yaml's experiment_name, set by
# conf/experiment/<name>.yaml) on the lab's continuous CartPole. Only they get the lab's Tables
# 1-4, Figures 1-5, the numbers below and "What drives the lab's numbers"; every other run (a
# single run, an ad-hoc sweep, `envs`, a tuning study) gets a section per env x algorithm.
study:
  experiments: [study, study_sb3, quick, table1, table2, ablation_std, ablation_truncation,
                ablation_model, ablation_force]

labels:
  algos:
    reinforce: REINFORCE
    ppo: PPO
    sac: SAC
    # not in the lab report (Table 2 rows and their own hyperparameter tables, Table 5 on)
    a2c: A2C
    ddpg: DDPG
    dqn: DQN
    td3: TD3
    # sb3-contrib
    ars: ARS
    crossq: CrossQ
    maskable_ppo: MaskablePPO
    qrdqn: QR-DQN
    recurrent_ppo: RecurrentPPO
    tqc: TQC
    trpo: TRPO
  # str.format()ted with the run's baseline config node
  baselines:
    none: "no baseline"
    constant: "baseline b = {value:g}"
    normalized: "normalized returns"
    value: "learned value baseline"
  # Hyperparameter names as the study's Tables 3 and 4 write them, looked up by the last part of
  # a flattened algo key (learning_rate and hyperparams.learning_rate both read "Learning rate").
  hyperparameters:
    learning_rate: "Learning rate"
    lr: "Learning rate"
    n_steps: "Number of steps per update"
    batch_size: "Batch size"
    n_epochs: "Number of epochs"
    gae_lambda: "GAE λ"
    clip_range: "Clip range"
    clip_range_vf: "Value clip range"
    ent_coef: "Entropy coefficient"
    vf_coef: "Value-function coefficient"
    max_grad_norm: "Max gradient norm"
    normalize_advantage: "Normalize advantage"
    target_kl: "Target KL"
    total_timesteps: "Total timesteps"
    buffer_size: "Buffer size"
    learning_starts: "Learning starts"
    tau: "τ"
    gamma: "γ"
    target_update_interval: "Target update interval"
    target_entropy: "Target entropy"
    train_freq: "Train frequency"
    gradient_steps: "Gradient steps"
    use_sde: "State-dependent exploration"
    policy: "Policy"
    net_arch: "Network architecture"
    backend: "Backend"
    n_envs: "Training envs"
    action_noise: "Action noise"
    kind: "Action noise"
    sigma: "Action noise σ"
    policy_delay: "Policy delay"
    target_policy_noise: "Target policy noise"
    target_noise_clip: "Target noise clip"
    exploration_fraction: "Exploration fraction"
    exploration_initial_eps: "Initial ε"
    exploration_final_eps: "Final ε"
    use_rms_prop: "RMSprop"
    device: "Device"

# Table 1: test return of the best REINFORCE model, 100 test episodes, one run per baseline.
table1:
  match:
    algo.name: reinforce
    env.name: continuous_cartpole
    algo.policy.std: 5.0
    eval.model: best
  budget:
    algo.episodes: 10000
    eval.episodes: 100
  rows:
    - match: {baseline.name: none}
      return_mean: 192.17
    - match: {baseline.name: constant, baseline.value: 20.0}
      return_mean: 499.81
    - match: {baseline.name: normalized}
      return_mean: 275.15
    # the learned value baseline was discussed (report 2.1) but never run: no number

# Table 2: PPO and SAC, 100 deterministic test episodes; "100000 episodes" in the report are
# timesteps (docs/lab-setup.md).
table2:
  match:
    env.name: continuous_cartpole
  budget:
    algo.total_timesteps: 100000
    eval.episodes: 100
  rows:
    - match: {algo.name: ppo}
      return_mean: 500.0
      return_std: 0.0
      timesteps: 100000
      train_time_s: 50.98
    - match: {algo.name: sac}
      return_mean: 499.24
      return_std: 5.34
      timesteps: 100000
      train_time_s: 1958.86

# The report's conclusions that its numbers are meant to support (docs/lab-report.md), each
# checked over seeds in report.md's "What drives the lab's numbers". `ahead`: pairs [X, Y] the
# report ranks X above Y; `similar`: pairs it calls about equal. Methods are matched among the
# study's settings (the lab's: Table 1's and Table 2's match keys apply too).
claims:
  - text: "A baseline significantly improves REINFORCE (b = 20: 499.81 and normalised returns: 275.15, against 192.17 without)"
    where: "section 3 and Table 1"
    ahead:
      - [{algo.name: reinforce, baseline.name: constant}, {algo.name: reinforce, baseline.name: none}]
      - [{algo.name: reinforce, baseline.name: normalized}, {algo.name: reinforce, baseline.name: none}]
  - text: "The constant baseline b = 20 is the best REINFORCE variant, ahead of normalised returns (499.81 against 275.15)"
    where: "Table 1"
    ahead:
      - [{algo.name: reinforce, baseline.name: constant}, {algo.name: reinforce, baseline.name: normalized}]
  - text: "PPO and SAC achieve similar average returns (500.00 and 499.24)"
    where: "section 4.1 and Table 2"
    similar:
      - [{algo.name: ppo}, {algo.name: sac}]
  - text: "REINFORCE (its best variant here: b = 20) trails PPO and SAC, being less stable"
    where: "section 4.1"
    ahead:
      - [{algo.name: ppo}, {algo.name: reinforce, baseline.name: constant}]
      - [{algo.name: sac}, {algo.name: reinforce, baseline.name: constant}]

# Tables 3 and 4: the hyperparameters the report lists, keyed like SB3's arguments.
table3:
  algo: ppo
  title: "PPO hyperparameters"
  hyperparameters:
    learning_rate: 0.0003
    n_steps: 2048
    batch_size: 64
    n_epochs: 10
    gae_lambda: 0.95
    clip_range: 0.2
    total_timesteps: 100000
table4:
  algo: sac
  title: "SAC hyperparameters"
  hyperparameters:
    learning_rate: 0.0003
    batch_size: 64
    total_timesteps: 100000
    buffer_size: 1000000
    learning_starts: 100
    tau: 0.005
    gamma: 0.99
    target_update_interval: 1

# Published single-agent numbers of rl-baselines3-zoo (benchmark.md at commit 61a0d13, its
# hyperparams/*.yml settings; docs/study/envs-reference.md): ONE trained agent each, mean +- std over
# its evaluation episodes, of its last model (deterministic actions). Shown beside the
# "models" table of runs on the same env id (never for the lab's continuous CartPole).
published:
  source: "rl-baselines3-zoo benchmark.md (one agent; std over its evaluation episodes; final model)"
  rows:
    - match: {algo.name: ppo, env.id: Pendulum-v1}
      return_mean: -172.225
      return_std: 104.159
      timesteps: 100000
    - match: {algo.name: sac, env.id: Pendulum-v1}
      return_mean: -156.995
      return_std: 88.714
      timesteps: 20000
    - match: {algo.name: ppo, env.id: CartPole-v1}
      return_mean: 500.0
      return_std: 0.0
      timesteps: 100000
    - match: {algo.name: dqn, env.id: CartPole-v1}
      return_mean: 500.0
      return_std: 0.0
      timesteps: 50000
    - match: {algo.name: ppo, env.id: MountainCarContinuous-v0}
      return_mean: 88.343
      return_std: 2.572
      timesteps: 20000
    - match: {algo.name: sac, env.id: MountainCarContinuous-v0}
      return_mean: 94.679
      return_std: 1.134
      timesteps: 50000
    - match: {algo.name: ppo, env.id: Acrobot-v1}
      return_mean: -73.506
      return_std: 18.201
      timesteps: 1000000
