"""The optional extras (pyproject.toml) and the one line a feature says when its extra is missing.

The core install (``make run``) trains REINFORCE and SB3 and writes the report; everything else
is an extra the user picks: ``make setup EXTRAS="tracking tune"`` or ``uv sync --extra tracking``
(docs/guides/install.md).
"""

from __future__ import annotations

# The Hydra plugins' config options an extra brings (their YAML is in the plugin's package).
PLUGIN_OPTIONS = {
    ("hydra/launcher", "joblib"): "cluster",
    ("hydra/launcher", "submitit_local"): "cluster",
    ("hydra/launcher", "submitit_slurm"): "cluster",
}


def install_hint(extra: str) -> str:
    """How to install an extra, as every 'needs the ... extra' message words it."""
    return f"make setup EXTRAS={extra} (or uv sync --extra {extra}; pip install 'rllab3[{extra}]')"


def needs_extra(feature: str, extra: str) -> str:
    """``'<feature> needs the <extra> extra: <how>'``: one line, for a ConfigError or a refusal."""
    return f"{feature} needs the {extra} extra: {install_hint(extra)}"
