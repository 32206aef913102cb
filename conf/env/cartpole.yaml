# gymnasium's discrete CartPole-v1 (force +-10 N); REINFORCE uses a softmax policy here
# (report section 2.2).
name: cartpole
id: CartPole-v1
kwargs: null                # constructor kwargs: env.kwargs={key: value} (null: none)
max_episode_steps: 500      # CartPole-v1's own limit (null would read the same from its spec)
time_limit_terminal: false  # gymnasium truncates at the limit; true: the lab's terminal reading
# Wrappers (docs/guides/wrappers.md): gymnasium's, in order, e.g.
# 'env.wrappers=[{name: TimeAwareObservation}]'; SB3 only: VecNormalize (env.normalize.obs=true)
# and VecFrameStack (env.frame_stack=4; 1: off).
wrappers: []
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
frame_stack: 1
