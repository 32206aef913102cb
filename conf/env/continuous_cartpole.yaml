# The lab's ContinuousCartPole-v0: force = clip(a, -1, 1) N (src/rllab3/envs/cartpole.py).
name: continuous_cartpole
id: ContinuousCartPole-v0   # built directly (no gymnasium wrappers): the trainer's hot loop
kwargs: null
max_episode_steps: 500
time_limit_terminal: true   # true: the lab (step 500 is a true terminal); false: gymnasium's
                            # reading (truncated=True, so PPO/SAC bootstrap at the limit)
# Wrappers (docs/guides/wrappers.md): gymnasium's, in order, e.g.
# 'env.wrappers=[{name: TimeAwareObservation}]'; SB3 only: VecNormalize (env.normalize.obs=true)
# and VecFrameStack (env.frame_stack=4; 1: off).
wrappers: []
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
frame_stack: 1
