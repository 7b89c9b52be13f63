"""The structure of a robomimic HDF5 file, read in one place: opening it, its env_args, its
demo names in robomimic's order, and its filter keys (`mask/`). Every problem is one
`HarnessError` line naming the file; nothing here reads the demos' arrays."""

from __future__ import annotations

import json
import re
from pathlib import Path

import h5py
import numpy as np

from harness.errors import HarnessError


def demo_sort_key(name: str) -> tuple[int, str]:
    """robomimic demos sort by the number after `demo_` (demo_10 after demo_9)."""
    m = re.fullmatch(r"demo_(\d+)", name)
    return (int(m.group(1)), name) if m else (1 << 62, name)


def open_file(path: Path) -> h5py.File:
    """The file opened read-only, or one line saying why it cannot be."""
    if not path.exists():
        raise HarnessError(
            f"{path}: no such file (give a robomimic HDF5 file or a dataset name such as lift-mh)"
        )
    if path.is_dir():
        raise HarnessError(f"{path}: is a folder, not a robomimic HDF5 file")
    try:
        if not h5py.is_hdf5(path):
            raise HarnessError(f"{path}: not an HDF5 file (robomimic datasets are HDF5)")
        return h5py.File(path, "r")
    except OSError as err:
        raise HarnessError(
            f"{path}: cannot be opened as HDF5, truncated or corrupted ({err})"
        ) from None


def read_array(path: Path, ds: h5py.Dataset) -> np.ndarray:
    """Read a whole dataset; checksum and decompression failures become one clear line."""
    try:
        return ds[()]
    except (OSError, ValueError) as err:
        raise HarnessError(f"{path}: {ds.name} is corrupted and cannot be read ({err})") from None


def env_args_of(path: Path, f: h5py.File) -> dict:
    """`data.env_args` parsed and checked to be what robomimic writes."""
    if "data" not in f:
        raise HarnessError(f"{path}: missing group 'data' (not a robomimic dataset)")
    data = f["data"]
    if "env_args" not in data.attrs:
        raise HarnessError(f"{path}: missing attribute data.env_args (robomimic env metadata)")
    try:
        env_args = json.loads(data.attrs["env_args"])
    except (TypeError, ValueError):
        raise HarnessError(f"{path}: data.env_args is not valid JSON") from None
    if (
        not isinstance(env_args, dict)
        or not isinstance(env_args.get("env_name"), str)
        or not isinstance(env_args.get("env_kwargs", {}), dict)
    ):
        raise HarnessError(
            f"{path}: data.env_args must be a JSON object with env_name (text) and env_kwargs "
            "(an object), as robomimic writes"
        )
    return env_args


def read_env_args(path: str | Path) -> dict:
    """A file's env_args without reading its demos."""
    path = Path(path)
    with open_file(path) as f:
        return env_args_of(path, f)


def filter_keys(f: h5py.File) -> list[str]:
    """The file's filter keys (the datasets under `mask/`), sorted."""
    mask = f.get("mask")
    return sorted(k for k in mask if isinstance(mask[k], h5py.Dataset)) if mask else []


def demo_names(path: Path, f: h5py.File, filter_key: str | None = None) -> list[str]:
    """data/demo_N in numeric order, only those in mask/<filter_key> when one is given; a key the
    file lacks, or one that selects nothing, names the keys the file has."""
    names = sorted((k for k in f["data"] if k.startswith("demo_")), key=demo_sort_key)
    if filter_key is not None:
        have = ", ".join(filter_keys(f)) or "none"
        mask = f.get(f"mask/{filter_key}")
        if not isinstance(mask, h5py.Dataset):
            raise HarnessError(
                f"{path}: no filter key '{filter_key}' (mask/{filter_key}); available: {have}"
            )
        wanted = {n.decode() if isinstance(n, bytes) else str(n) for n in read_array(path, mask)}
        names = [n for n in names if n in wanted]
        if not names:
            raise HarnessError(
                f"{path}: filter key '{filter_key}' selects no demonstration "
                f"(mask/{filter_key} names {len(wanted)} demos, none in data/); available: {have}"
            )
    if not names:
        raise HarnessError(f"{path}: holds no demonstrations (no data/demo_N groups)")
    return names
