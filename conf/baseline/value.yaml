# Learned state-value baseline (report section 2.1, never run there): a critic V(s) regressed on
# the returns-to-go each episode; advantage = G_t - V(s_t) with V from before its update.
name: value
lr: 0.005               # Adam learning rate of the critic
hidden_size: 64         # Linear(obs, 64) -> ReLU -> Linear(64, 1), torch's default init
epochs: 1               # critic gradient steps per episode (full-episode batch, MSE loss)
