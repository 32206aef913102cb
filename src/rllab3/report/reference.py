"""The lab report's numbers and names, read from ``reference.yaml`` next to this module."""

from __future__ import annotations

import copy
from functools import cache
from importlib import resources
from typing import Any

import yaml

REFERENCE_FILE = "reference.yaml"


@cache
def _load() -> dict[str, Any]:
    text = resources.files("rllab3.report").joinpath(REFERENCE_FILE).read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ValueError(f"rllab3/report/{REFERENCE_FILE} is not a mapping")
    return data


def load_reference() -> dict[str, Any]:
    """A fresh copy of ``reference.yaml`` (callers may modify it)."""
    return copy.deepcopy(_load())
