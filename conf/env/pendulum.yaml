# gymnasium's Pendulum-v1: a Box(1) torque, rewards in [-16.3, 0] per step (returns ~ -1500..0).
name: pendulum
id: Pendulum-v1
kwargs: null                # e.g. env.kwargs={g: 9.81} (PendulumEnv's gravity; null: none)
max_episode_steps: null     # null: the spec's limit (200)
time_limit_terminal: false
# Wrappers (docs/guides/wrappers.md): gymnasium's, in order, e.g.
# 'env.wrappers=[{name: TimeAwareObservation}]'; SB3 only: VecNormalize (env.normalize.obs=true)
# and VecFrameStack (env.frame_stack=4; 1: off).
wrappers: []
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
frame_stack: 1
