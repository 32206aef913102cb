"""What every tracker gets from a buffered row, a run's summary and its config: the same keys
whichever backend sends them."""

from __future__ import annotations

import numbers
from typing import Any


def row_values(series: str, row: tuple) -> dict[str, float]:
    """The metrics of one buffered row (the keys every tracker gets)."""
    if series == "episode":
        return {"rollout/episode_return": float(row[3]), "rollout/episode_length": float(row[4])}
    values = row[3]
    if series == "losses":
        return {
            f"train/{k}": float(v)
            for k, v in values.items()
            if k not in ("update", "timesteps") and isinstance(v, numbers.Real)
        }
    return {k: float(v) for k, v in values.items()}


def final_metrics(summary: dict[str, Any]) -> dict[str, float]:
    """summary.json's numbers (nested ones dotted), as ``summary/<field>``."""
    out: dict[str, float] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[f"summary/{prefix}"] = float(value)

    walk("", summary)
    return out


def flat_params(config: dict[str, Any]) -> dict[str, str]:
    """The resolved config as flat ``key.sub: value`` strings (pandas' json_normalize)."""
    import pandas as pd

    flat = pd.json_normalize(config, sep=".").iloc[0].to_dict() if config else {}
    return {k: "null" if v is None else str(v) for k, v in flat.items()}
