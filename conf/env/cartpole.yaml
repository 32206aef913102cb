# gymnasium's discrete CartPole-v1 (force +-10 N); REINFORCE uses a softmax policy here
# (report section 2.2). gymnasium truncates at the limit, so time_limit_terminal must be false.
name: cartpole
max_episode_steps: 500
time_limit_terminal: false
