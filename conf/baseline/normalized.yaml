# Returns-to-go normalised per episode: (G_t - mean G) / max(std G, eps), torch's unbiased std.
name: normalized
eps: 1.0e-9
