# Any registered gymnasium env: env=gymnasium env.id=Pendulum-v1 'env.kwargs={g: 9.81}'.
# "module:EnvId" ids work as in gymnasium.make: the module is imported (it registers EnvId).
# Discrete or continuous is read from the env's action space; algo=sac needs a Box one.
name: gymnasium
id: ???                     # required: a registered id, e.g. Acrobot-v1 or my_pkg.envs:MyEnv-v0
kwargs: null                # passed to the env's constructor (gymnasium.make(id, **kwargs))
max_episode_steps: null     # null: the id's registered limit
time_limit_terminal: false  # true: the limit is a true terminal (terminated=True)
# Wrappers (docs/guides/wrappers.md): gymnasium's, in order, e.g.
# 'env.wrappers=[{name: TimeAwareObservation}]'; SB3 only: VecNormalize (env.normalize.obs=true)
# and VecFrameStack (env.frame_stack=4; 1: off).
wrappers: []
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
frame_stack: 1
