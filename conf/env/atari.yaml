# @package _global_
# Atari games (ale-py: the atari extra), preprocessed as rl-baselines3-zoo does: SB3's
# AtariWrapper (no-op starts, 4-frame skip with max-pooling, a life lost ends the training
# episode, 84x84 greyscale, rewards clipped to their sign), 4 frames stacked, CnnPolicy.
# Any game: env=atari env.id=ALE/Breakout-v5. The test's return is the game's own score over
# whole games (docs/guides/wrappers.md). This file sets algo.policy too (hence _global_): an SB3
# algorithm's CnnPolicy (algo.policy=MlpPolicy to override); REINFORCE refuses the frame stack.
env:
  name: atari
  id: ALE/Pong-v5
  # The ALE's own frame skip off, and no sticky actions: AtariWrapper skips the frames, as on
  # the NoFrameskip-v4 ids it is written for (rl-zoo's Atari numbers).
  kwargs: {frameskip: 1, repeat_action_probability: 0.0}
  max_episode_steps: null     # null: the spec's limit (108000 frames)
  time_limit_terminal: false
  wrappers:
    - name: stable_baselines3.common.atari_wrappers.AtariWrapper
      kwargs: {}
  normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0, epsilon: 1.0e-8}
  frame_stack: 4
algo:
  policy: CnnPolicy
