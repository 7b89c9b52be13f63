"""Checkpoints in a safe format: tensors, numbers, strings, lists and dicts only, loaded with
`torch.load(weights_only=True)` so a checkpoint can never run code. Written atomically, with a
sha256 of their content checked on load (a flipped byte never resumes silently), and the one
before kept beside it (`checkpoint.prev.pt`) to go back to when the newest is unusable."""

from __future__ import annotations

import hashlib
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


DIGEST = "sha256"  # the checkpoint's own key: the digest of everything else in it


def previous_path(path: Path) -> Path:
    """Where the checkpoint before the newest is kept: checkpoint.pt -> checkpoint.prev.pt."""
    return path.with_name(f"{path.stem}.prev{path.suffix}")


def content_digest(state: Any) -> str:
    """sha256 over every value in key order: each tensor's name, dtype, shape and bytes, and the
    repr of everything else (a checkpoint's content, not its zip bytes, which torch may lay out
    differently)."""
    h = hashlib.sha256()

    def walk(obj: Any, name: str) -> None:
        if isinstance(obj, torch.Tensor):
            t = obj.detach().cpu().contiguous()
            h.update(f"{name}:{t.dtype}:{tuple(t.shape)}\n".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
        elif isinstance(obj, dict):
            for k in sorted(obj, key=str):
                if not (name == "" and k == DIGEST):
                    walk(obj[k], f"{name}/{k}")
        elif isinstance(obj, (list, tuple)):
            for i, v in enumerate(obj):
                walk(v, f"{name}[{i}]")
        else:
            h.update(f"{name}={obj!r}\n".encode())

    walk(state, "")
    return h.hexdigest()


def save_checkpoint(path: str | Path, state: dict) -> None:
    """Write `state` with its digest; the checkpoint it replaces becomes checkpoint.prev.pt."""
    path = Path(path)
    safe = to_safe(state)
    safe[DIGEST] = content_digest(safe)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(safe, tmp)
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    if path.exists():
        os.replace(path, previous_path(path))  # killed here: the newest is the .prev, found on load
    os.replace(tmp, path)


def load_checkpoint(path: str | Path) -> dict:
    """The checkpoint's state, its digest checked; a HarnessError naming the file otherwise.
    A checkpoint written before digests existed loads unchecked."""
    path = Path(path)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # any unpickling problem means the file is unusable
        first = (str(err).splitlines() or [""])[0][:200]
        raise HarnessError(
            f"{path}: not a usable checkpoint ({err.__class__.__name__}: {first})"
        ) from None
    if not isinstance(state, dict):
        raise HarnessError(
            f"{path}: not a usable checkpoint (holds a {type(state).__name__}, not a mapping)"
        )
    digest = state.pop(DIGEST, None)
    if digest is not None and digest != content_digest(state):
        raise HarnessError(
            f"{path}: corrupted (its content no longer matches the digest it was written with)"
        )
    return state
