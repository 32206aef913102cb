# gymnasium's MountainCarContinuous-v0: a Box(1) force, +100 at the goal minus 0.1 a^2 per step.
name: mountain_car_continuous
id: MountainCarContinuous-v0
kwargs: null                # constructor kwargs: env.kwargs={key: value} (null: none)
max_episode_steps: null     # null: the spec's limit (999)
time_limit_terminal: false
# Wrappers (docs/guides/wrappers.md): gymnasium's, in order, e.g.
# 'env.wrappers=[{name: TimeAwareObservation}]'; SB3 only: VecNormalize (env.normalize.obs=true)
# and VecFrameStack (env.frame_stack=4; 1: off).
wrappers: []
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
frame_stack: 1
