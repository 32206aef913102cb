"""REINFORCE's baselines (the ``baseline`` config group): G'_t = G_t - b(s_t).

The report's update is ``theta <- theta + alpha (G_t - b(s_t)) grad log pi(a_t|s_t)``. Each
baseline turns an episode's returns-to-go ``G`` into the weights ``G'`` of that update:

* ``none``        G'_t = G_t
* ``constant``    G'_t = G_t - b                       (the report's b = 20)
* ``normalized``  G'_t = (G_t - mean G) / max(std G, eps)   (per episode, unbiased std)
* ``value``       G'_t = G_t - V(s_t), V a learned critic   (report section 2.1)

The first three are pure functions of ``G``. :class:`ValueBaseline` owns the critic network
and its optimiser: ``advantages`` evaluates V before the update, ``update`` regresses V on G.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from rllab3.optim import adam_step


def no_baseline(returns: np.ndarray) -> np.ndarray:
    return returns


def constant_baseline(returns: np.ndarray, value: float) -> np.ndarray:
    return returns - value


def normalized_returns(returns: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Zero mean, unit variance over the episode, as the lab's ``(G - G.mean()) / G.std()``.

    torch's ``std`` is the unbiased one (ddof=1); a one-step episode has no spread, so it is
    treated as std 0 (the guard ``eps`` then makes G' = 0) instead of NaN.
    """
    std = float(np.std(returns, ddof=1)) if returns.size > 1 else 0.0
    return (returns - returns.mean()) / max(std, eps)


class ValueBaseline(nn.Module):
    """A state-value critic V(s): Linear(obs, h) -> ReLU -> Linear(h, 1), Adam on MSE to G."""

    def __init__(self, obs_dim: int, hidden_size: int, lr: float, epochs: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(obs_dim, hidden_size), nn.ReLU(), nn.Linear(hidden_size, 1)
        )
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=lr)
        self.epochs = epochs

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        return self.net(states).squeeze(-1)

    def advantages(self, returns: np.ndarray, states: torch.Tensor) -> np.ndarray:
        with torch.no_grad():
            values = self(states).double().numpy()
        return returns - values

    def update(self, states: torch.Tensor, returns: np.ndarray) -> float:
        """Regress V(s_t) on G_t for ``epochs`` full-batch steps; return the last MSE."""
        target = torch.as_tensor(returns, dtype=torch.float32)
        loss = torch.zeros(())
        for _ in range(self.epochs):
            loss = nn.functional.mse_loss(self(states), target)
            self.optimizer.zero_grad()
            loss.backward()
            adam_step(self.optimizer)
        return float(loss.detach())

    def state(self) -> dict[str, Any]:
        return {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_state(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["net"])
        self.optimizer.load_state_dict(state["optimizer"])


def baseline_weights(
    cfg: Any, returns: np.ndarray, states: torch.Tensor, critic: ValueBaseline | None
) -> np.ndarray:
    """G' for the baseline ``cfg`` (a ``baseline`` config)."""
    if cfg.name == "none":
        return no_baseline(returns)
    if cfg.name == "constant":
        return constant_baseline(returns, cfg.value)
    if cfg.name == "normalized":
        return normalized_returns(returns, cfg.eps)
    if cfg.name == "value":
        assert critic is not None
        return critic.advantages(returns, states)
    raise ValueError(f"unknown baseline {cfg.name!r}")
