"""rllab3: REINFORCE baselines against Stable-Baselines3 PPO and SAC on a continuous CartPole.

Importing the package registers ``ContinuousCartPole-v0`` with gymnasium, so
``gymnasium.make("rllab3:ContinuousCartPole-v0")`` works in a fresh interpreter.
"""

from rllab3 import kernels

kernels.pin()  # before torch or JAX is imported: the same bytes on any x86-64 CPU

from rllab3.envs import register_envs  # noqa: E402

__version__ = "0.1.0"

register_envs()
