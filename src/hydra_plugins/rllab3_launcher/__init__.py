"""rllab3's Hydra launcher plugin: ``hydra/launcher=vectorized`` (see ``vectorized_launcher``)."""
