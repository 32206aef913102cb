# rllab3's MaskedChoice-v0 (src/rllab3/envs/masked.py): each step shows one of n choices, choosing
# it earns 1, a masked action -1; action_masks() says which actions are allowed. For
# algo=maskable_ppo (any discrete algorithm runs on it, but only MaskablePPO reads the masks).
name: masked_choice
id: MaskedChoice-v0
kwargs: null                # {n: 5, n_invalid: 2}: choices, and how many are masked each step
max_episode_steps: null     # null: its registered 20 steps (a return is at most 20)
time_limit_terminal: false
# Wrappers (docs/guides/wrappers.md): gymnasium's, in order, e.g.
# 'env.wrappers=[{name: TimeAwareObservation}]'; SB3 only: VecNormalize (env.normalize.obs=true)
# and VecFrameStack (env.frame_stack=4; 1: off).
wrappers: []
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
frame_stack: 1
