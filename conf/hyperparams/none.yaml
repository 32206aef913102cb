# No preset: conf/algo/<name>.yaml as written: the lab's settings (REINFORCE, Table 3/4's PPO and
# SAC) and SB3's defaults for the rest. On another env than the lab's CartPole, a value that is
# the lab's own choice (b = 20, SAC's batch_size 64 and gradient_steps -1) is named in a one-line
# notice (src/rllab3/hyperparams.py, docs/guides/presets.md).
name: none
env_id: null
