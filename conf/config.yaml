# rllab3's primary config. Compose a run from the groups below, e.g.
#   python -m rllab3 algo=reinforce baseline=normalized seed=3
# Every key is typed and validated before training (src/rllab3/config.py).
defaults:
  - baseline: constant    # before algo: conf/algo/{ppo,sac}.yaml override it to none
  - algo: reinforce
  - env: continuous_cartpole
  - hyperparams: none     # none | zoo: rl-zoo3's tuned settings for (algo, env id) (docs/guides/presets.md)
  - logger: none          # none | tensorboard | mlflow | wandb | many (conf/logger/, docs/guides/tracking.md)
  - _self_

seed: 0                 # seeds python, numpy, torch and the envs; same seed -> same CSVs
threads: 1              # torch intra-op threads per run (1 is fastest for these small nets)

eval:
  episodes: 100         # test episodes of the selected model, mean (deterministic) action
  model: best           # best: the lab's rule (strictly best training return); final: last weights
  seed: 1000000         # the test env is seeded with seed + eval.seed (independent of training)

progress: auto          # auto: a bar on a terminal, periodic lines otherwise; bar | lines | off

checkpoint:
  every_episodes: 500   # REINFORCE: checkpoint at every N-th episode boundary
  every_steps: 10000    # SB3 algorithms: model (and replay buffer) every N env steps

experiment_name: null   # names a sweep's directory: outputs/multirun/<experiment_name>/<time>
                        # (null: adhoc); the experiment files set it (experiments/)
resume: false           # continue the run in hydra.run.dir=<dir> from its last checkpoint
overwrite: false        # allow starting into a directory that already holds a completed run
trust_pickles: false    # true: load SB3 zips and replay buffers of the run directory with SB3's
                        # own loader, which runs any code pickled in them, and import the module
                        # its config.yaml's env.id names (module:EnvId) (only for files you trust)

hydra:
  searchpath:
    - rllab3://  # each SB3 algorithm's constructor defaults (src/hydra_plugins/rllab3_sb3_defaults)
  job:
    name: rllab3
    chdir: false
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${rllab3_run_name:${algo.name},${baseline.name},${env.id}}_seed${seed}
  sweep:
    dir: outputs/multirun/${rllab3_experiment:${experiment_name}}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${rllab3_job_dirname:${hydra.overrides.task}}  # e.g. baseline=none,seed=3
  help:
    app_name: rllab3
    header: |-
      rllab3: REINFORCE (4 baselines), every Stable-Baselines3 algorithm (PPO, SAC, A2C, DDPG,
      DQN, TD3) and sb3-contrib's (ARS, CrossQ, MaskablePPO, QR-DQN, RecurrentPPO, TQC, TRPO) on
      any gymnasium env; by default the lab's study on a continuous CartPole.

      Usage: python -m rllab3 [group=option ...] [key=value ...]          one run
             python -m rllab3 -m key=a,b seed=0,1,2 ...                    a sweep
             python -m rllab3 -m +experiment=table1                        a study cell
      Examples:
             python -m rllab3 baseline=normalized seed=3
             python -m rllab3 algo=sac seed=3 algo.total_timesteps=20000
             python -m rllab3 algo.policy.std=2.23606797749979   (the report's sigma^2 = 5)
             python -m rllab3 env=pendulum                       (any env: env=gymnasium env.id=...)
    footer: |-
      Runs write into outputs/ (see README "Run directories"); resume an interrupted run with
      python -m rllab3 resume=true hydra.run.dir=<run dir>. Hydra's own options: --hydra-help.
    template: |-
      ${hydra.help.header}

      == Config groups (choose one option each: group=option) ==
      $APP_CONFIG_GROUPS
      == Defaults of this composition (override any key with key=value) ==
      $CONFIG
      ${hydra.help.footer}
  callbacks:
    sweep_summary:  # a sweep's last line: how many jobs completed and failed; exit 1 if any failed
      _target_: rllab3.sweep.SweepSummary
