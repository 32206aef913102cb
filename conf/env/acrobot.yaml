# gymnasium's Acrobot-v1: Discrete(3) torques, -1 per step until the tip swings up.
name: acrobot
id: Acrobot-v1
kwargs: null                # constructor kwargs: env.kwargs={key: value} (null: none)
max_episode_steps: null     # null: the spec's limit (500)
time_limit_terminal: false
# Wrappers (docs/guides/wrappers.md): gymnasium's, in order, e.g.
# 'env.wrappers=[{name: TimeAwareObservation}]'; SB3 only: VecNormalize (env.normalize.obs=true)
# and VecFrameStack (env.frame_stack=4; 1: off).
wrappers: []
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
frame_stack: 1
