# gymnasium's MountainCarContinuous-v0: a Box(1) force, +100 at the goal minus 0.1 a^2 per step.
name: mountain_car_continuous
id: MountainCarContinuous-v0
kwargs: null                # constructor kwargs: env.kwargs={key: value} (null: none)
max_episode_steps: null     # null: the spec's limit (999)
time_limit_terminal: false
