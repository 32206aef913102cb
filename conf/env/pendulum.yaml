# gymnasium's Pendulum-v1: a Box(1) torque, rewards in [-16.3, 0] per step (returns ~ -1500..0).
name: pendulum
id: Pendulum-v1
kwargs: null                # e.g. env.kwargs={g: 9.81} (PendulumEnv's gravity; null: none)
max_episode_steps: null     # null: the spec's limit (200)
time_limit_terminal: false
