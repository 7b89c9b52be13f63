"""The run store: the contract between training, the runner and reports.

RUNS/<suite>/manifest.json          suite as given, resolved cells, versions, host, times
RUNS/<suite>/<cell>/config.yaml     the resolved config: the cell's only input
RUNS/<suite>/<cell>/status.json     status, stop reason, exit code, counters, timings
RUNS/<suite>/<cell>/metrics.csv     tidy metrics (see harness/train/metrics.py)
RUNS/<suite>/<cell>/train.log       the cell's stdout and stderr
RUNS/<suite>/<cell>/checkpoint.pt   the latest checkpoint
RUNS/<suite>/<cell>/recording.rrd   the Rerun recording
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from harness.errors import HarnessError

STATUSES = ("pending", "running", "done", "failed", "diverged", "budget_exceeded", "interrupted")
FINISHED = ("done", "diverged", "budget_exceeded")  # a rerun of the suite skips these

MANIFEST = "manifest.json"
CONFIG = "config.yaml"
STATUS = "status.json"
METRICS = "metrics.csv"
CHECKPOINT = "checkpoint.pt"
DATASET = "dataset.json"  # the demonstrations' facts: file, demos, samples, success rate, digest
LOG = "train.log"
RECORDING = "recording.rrd"
CELL_LOCK = ".cell.lock"  # held by the one `harness train` writing the cell
LIVE_FILE = ".live-viewer"  # in a suite folder while `harness view --live` runs: where to stream


class FolderInUse(HarnessError):
    """Another live process holds the folder's lock."""


@contextlib.contextmanager
def folder_lock(folder: Path, name: str, what: str) -> Iterator[None]:
    """An exclusive lock on `folder`/`name` for as long as the block runs; the kernel drops it
    when the holder dies, however it dies, so a stale lock never blocks anyone."""
    fh = open(folder / name, "a+")  # noqa: SIM115 (held for the whole block)
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        fh.close()
        raise FolderInUse(
            f"{folder} is in use by {what} ({holder}); wait for it to finish or stop it"
        ) from None
    fh.seek(0)
    fh.truncate()
    fh.write(
        f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%Y-%m-%d %H:%M:%S')}"
    )
    fh.flush()
    try:
        yield
    finally:
        fh.close()


def cell_in_use(cell_dir: Path) -> str | None:
    """Who holds the cell's lock now, or None (a probe: takes and drops the lock)."""
    if not (cell_dir / CELL_LOCK).exists():
        return None
    try:
        with folder_lock(cell_dir, CELL_LOCK, "a `harness train`"):
            return None
    except FolderInUse as err:
        return str(err)


def wait_for_release(cell_dir: Path, seconds: float) -> str | None:
    """None once no process holds the cell (a cell whose runner or node just went away finishes
    its episode and checkpoints first), else who still holds it after `seconds`."""
    deadline = time.monotonic() + seconds
    holder = cell_in_use(cell_dir)
    while holder and time.monotonic() < deadline:
        time.sleep(0.5)
        holder = cell_in_use(cell_dir)
    return holder


def write_json(path: Path, data: dict) -> None:
    """Atomic JSON write: readers never see half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True))
    os.replace(tmp, path)


def read_status(cell_dir: str | Path) -> dict:
    path = Path(cell_dir) / STATUS
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, ValueError):
        return {"status": "pending"}


def write_status(cell_dir: str | Path, **fields) -> dict:
    """Merge `fields` into the cell's status.json."""
    assert fields.get("status", "running") in STATUSES, fields.get("status")
    status = read_status(cell_dir)
    status.update(fields)
    write_json(Path(cell_dir) / STATUS, status)
    return status
