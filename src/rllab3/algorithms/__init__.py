"""The algorithms, one plugin each behind :class:`rllab3.runner.Runner`.

``reinforce`` (the lab's REINFORCE, one readable file) and ``sb3`` (every Stable-Baselines3
algorithm, with ``sb3_config`` its schemas and ``sb3_io`` its pickle-free zip loading). Which
name runs which is :mod:`rllab3.registry`; nothing here imports it.
"""
