# Constant baseline: advantage = G_t - value (the report's b = 20).
name: constant
value: 20.0
