# Plain REINFORCE: advantage = G_t.
name: none
