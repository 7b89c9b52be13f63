"""Checkpoints in a safe format: tensors, numbers, strings, lists and dicts only, loaded with
`torch.load(weights_only=True)` so a checkpoint can never run code. Written atomically."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from harness.errors import HarnessError


def to_safe(obj: Any) -> Any:
    """numpy arrays -> tensors, numpy scalars -> Python numbers, tuples -> lists."""
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: to_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_safe(v) for v in obj]
    return obj


def save_checkpoint(path: str | Path, state: dict) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(to_safe(state), tmp)
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: str | Path) -> dict:
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # any unpickling problem means the file is unusable
        raise HarnessError(
            f"{path}: not a usable checkpoint "
            f"({err.__class__.__name__}: {str(err).splitlines()[0][:200]})"
        ) from None
