"""The run store: the contract between training, the runner and reports.

    RUNS/<suite>/manifest.json          suite as given, resolved cells, versions, host, times
    RUNS/<suite>/<cell>/config.yaml     the resolved config: the cell's only input
    RUNS/<suite>/<cell>/status.json     status, stop reason, exit code, counters, timings
    RUNS/<suite>/<cell>/metrics.csv     tidy metrics (see harness/metrics.py)
    RUNS/<suite>/<cell>/train.log       the cell's stdout and stderr
    RUNS/<suite>/<cell>/checkpoint.pt   the latest checkpoint
    RUNS/<suite>/<cell>/recording.rrd   the Rerun recording
"""

from __future__ import annotations

import json
import os
from pathlib import Path

STATUSES = ("pending", "running", "done", "failed", "diverged", "budget_exceeded", "interrupted")
FINISHED = ("done", "diverged", "budget_exceeded")  # a rerun of the suite skips these

CONFIG = "config.yaml"
STATUS = "status.json"
METRICS = "metrics.csv"
CHECKPOINT = "checkpoint.pt"
LOG = "train.log"
RECORDING = "recording.rrd"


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
