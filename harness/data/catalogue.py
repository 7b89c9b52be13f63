"""The generated datasets: their names, public sizes, generator versions and cache paths.

What exists and where it lives; how a dataset is made is harness/data/demos.py.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from harness.errors import HarnessError

DATASET_NAMES = ("lift-ph", "lift-mh", "lift-mg", "can-ph", "can-mh", "can-mg")
# Public sizes: demos per dataset (mg: checkpoints x rollouts).
DEFAULT_SIZES = {"ph": 200, "mh": 300, "mg_lift": 1500, "mg_can": 3900}
# Each kind's generator has its own version (the history is in demos.py): a change to the mg
# checkpoints leaves the ph and mh files, and every figure measured on them, as they were.
GENERATOR_VERSIONS = {"ph": 4, "mh": 4, "mg": 4}


def parse_name(name: str) -> tuple[str, str]:
    """'lift-mh' -> ('lift', 'mh'); an unknown name is one line with the nearest known one."""
    if name not in DATASET_NAMES:
        from harness.config import nearest

        raise HarnessError(
            f"unknown dataset '{name}'{nearest(name, DATASET_NAMES)}; "
            f"generated datasets: {', '.join(DATASET_NAMES)}"
        )
    task, kind = name.split("-")
    return task, kind


def generator_version(name: str) -> int:
    """The version of the generator that makes `name` today."""
    return GENERATOR_VERSIONS[parse_name(name)[1]]


def default_size(name: str) -> int:
    task, kind = parse_name(name)
    return DEFAULT_SIZES[f"mg_{task}"] if kind == "mg" else DEFAULT_SIZES[kind]


def cache_dir() -> Path:
    """Generated datasets live here: $HARNESS_CACHE, else ~/.cache/o2o-harness."""
    root = os.environ.get("HARNESS_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "o2o-harness"
    )
    return Path(root) / "datasets"


def cache_path(name: str, demos: int | None, seed: int) -> Path:
    n = default_size(name) if demos is None else demos
    return cache_dir() / f"{name}-v{generator_version(name)}-n{n}-s{seed}.hdf5"


@contextlib.contextmanager
def file_lock(path: Path):
    """An flock beside `path`: released by the kernel if its holder dies."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def dataset_file(spec: str) -> Path:
    """A dataset given as a path, `~` and `~user` expanded; a user with no home is one line."""
    try:
        return Path(spec).expanduser()
    except RuntimeError as err:  # "Could not determine home directory."
        raise HarnessError(
            f"dataset '{spec}': {str(err).rstrip('.')}; give the path in full"
        ) from None
