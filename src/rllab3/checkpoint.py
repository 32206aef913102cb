"""Safe loading of model and checkpoint files, and the one error for a bad one.

Each algorithm's checkpoint format lives beside it (REINFORCE's:
:mod:`rllab3.algorithms.reinforce_checkpoint`); the numerical guards in :mod:`rllab3.numerics`.
torch is imported where used: the CLI imports this module for its error.

Files are read with ``torch.load(weights_only=True)``: a checkpoint or model from elsewhere can
hold only tensors and plain data, never code. Anything wrong with a file becomes a
``CheckpointError`` that names it.
"""

from __future__ import annotations

import pickle
import re
import zipfile
from pathlib import Path
from typing import Any


class CheckpointError(ValueError):
    """A model or checkpoint file that is missing, truncated, corrupt or does not fit."""


def not_weights_only(err: BaseException) -> str | None:
    """What a refused weights-only ``torch.load`` met (``pathlib.PosixPath``), in our words
    (torch's own message advises ``weights_only=False``, which would run the file's code);
    None if ``err`` is another error."""
    text = str(err)
    if not isinstance(err, pickle.UnpicklingError) or "Weights only load failed" not in text:
        return None
    found = re.search(r"Unsupported global: GLOBAL ([\w.]+)", text)
    what = found.group(1) if found else "one torch does not load weights-only"
    return (
        f"holds a pickled Python object ({what}) besides tensors and plain data; rllab3 reads "
        "tensors weights-only, whatever the trust flag says, so it cannot run the object's code"
    )


def safe_torch_load(path: str | Path, expected_format: str | None = None) -> dict[str, Any]:
    """``torch.load(weights_only=True)`` with one clear error for every way a file can be bad."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (
        RuntimeError,
        EOFError,
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        OSError,
        ValueError,
        AttributeError,
    ) as err:
        pickled = not_weights_only(err)
        if pickled:
            raise CheckpointError(f"{path}: {pickled}") from None
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CheckpointError(
            f"{path}: not a readable rllab3 file (truncated, corrupt or from "
            f"elsewhere): {first[:200]}"
        ) from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{path}: unexpected content ({type(data).__name__})")
    if expected_format is not None and data.get("format") != expected_format:
        raise CheckpointError(
            f"{path}: format {data.get('format')!r}, expected {expected_format!r}"
        )
    return data
