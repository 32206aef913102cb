# The lab's ContinuousCartPole-v0: force = clip(a, -1, 1) N (src/rllab3/envs/cartpole.py).
name: continuous_cartpole
id: ContinuousCartPole-v0   # built directly (no gymnasium wrappers): the trainer's hot loop
kwargs: null
max_episode_steps: 500
time_limit_terminal: true   # true: the lab (step 500 is a true terminal); false: gymnasium's
                            # reading (truncated=True, so PPO/SAC bootstrap at the limit)
