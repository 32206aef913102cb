# gymnasium's Acrobot-v1: Discrete(3) torques, -1 per step until the tip swings up.
name: acrobot
id: Acrobot-v1
kwargs: null                # constructor kwargs: env.kwargs={key: value} (null: none)
max_episode_steps: null     # null: the spec's limit (500)
time_limit_terminal: false
