# REINFORCE as the lab ran it (docs/lab-setup.md): src/rllab3/algorithms/reinforce.py trains
# it, its update's backend chosen by update (below): reinforce_compiled.py's kernels or autograd.
name: reinforce
episodes: 10000         # training episodes, one policy update per episode
lr: 0.005               # Adam learning rate
gamma: 0.98             # discount of the returns-to-go G_t
policy:
  hidden_size: 64       # Linear(obs, 64) -> ReLU -> Linear(64, out)
  init: normal          # normal: weights N(0, 1), biases 0 (the lab); default: torch's init
  std: 5.0              # std of the Normal (the lab's code); the report's text "sigma^2 = 5"
                        # is std=2.23606797749979 (sqrt 5). Continuous envs only.
  squash: none          # none: mean = raw output (the lab); tanh: mean = tanh(output) (report 2.2)
update: compiled        # compiled: numba kernels (the same bytes as the seed in any vectorized
                        # group); autograd: reinforce.py's torch update, the reference (one run
                        # per process; a softmax policy always trains this way)
log_every: 100          # print a progress line every N episodes when not on a terminal
