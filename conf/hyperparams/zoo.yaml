# rl-zoo3's tuned settings for (algo, env.id), from the installed rl_zoo3 package's own files
# (rl_zoo3/hyperparams/<algo>.yml; the zoo extra): python -m rllab3 algo=dqn env=acrobot
# hyperparams=zoo. Your own overrides win over the preset; the preset over conf/algo's values;
# an argument neither sets is SB3's default, as rl-zoo3 runs it (docs/guides/presets.md).
name: zoo
env_id: null    # the rl-zoo entry to take (null: env.id's), e.g. Hopper-v4 for env.id=Hopper-v5
