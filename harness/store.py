"""The run store: the contract between training, the runner and reports.

RUNS/<suite>/manifest.json          suite as given, resolved cells, versions, host, times
RUNS/<suite>/<cell>/config.yaml     the resolved config: the cell's only input
RUNS/<suite>/<cell>/status.json     status, stop reason, exit code, counters, timings
RUNS/<suite>/<cell>/metrics.csv     tidy metrics (see harness/train/metrics.py)
RUNS/<suite>/<cell>/train.log       the cell's stdout and stderr
RUNS/<suite>/<cell>/checkpoint.pt   the latest checkpoint
RUNS/<suite>/<cell>/recording.rrd   the Rerun recording

The files a run writes and later reads back carry their layout's version: config.yaml in its
first line (a comment, so that every reader of the YAML sees the settings alone), the checkpoint
and manifest.json under `schema`. A file without one is version 0, written before versions
existed. Each file takes one upgrade step to today's layout where it is read, and the branches
for older files live there alone: config.yaml in train/cell_config.py (upgrade_config), the
checkpoint in train/resume.py (upgrade_checkpoint), the manifest in read_manifest below.

A published store (`harness publish`, reports/publish.py) is the same layout for the finished
cells alone, less what is large or local: its manifest names where it came from and the cells
left out (`published`), each cell keeps config.yaml, status.json and dataset.json, and every
cell's metrics.csv rows are one table, `metrics.parquet` beside the manifest (a `cell` column
first). No checkpoints, recordings or logs. Reports and `harness status` read either; `harness
run --from` starts a run store from one's finished cells (harness/run/from_published.py).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import re
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from harness.config import write_yaml
from harness.errors import HarnessError

if TYPE_CHECKING:
    import pandas as pd

STATUSES = ("pending", "running", "done", "failed", "diverged", "budget_exceeded", "interrupted")
FINISHED = ("done", "diverged", "budget_exceeded")  # a rerun of the suite skips these
NO_SPACE = "no space left on device"  # an interrupted cell's stop_reason when the disk filled

MANIFEST = "manifest.json"
CONFIG = "config.yaml"
STATUS = "status.json"
METRICS = (
    "metrics.csv"  # tidy rows of METRIC_COLUMNS, one per (step, metric): harness/train/metrics.py
)
METRIC_COLUMNS = ("phase", "grad_step", "env_step", "episode", "metric", "value")
PHASES = ("pretrain", "online", "eval")
CHECKPOINT = "checkpoint.pt"
DATASET = "dataset.json"  # the demonstrations' facts: file, demos, samples, success rate, digest
LOG = "train.log"
RECORDING = "recording.rrd"
CELL_LOCK = ".cell.lock"  # held by the one `harness train` writing the cell
PUBLISHED_METRICS = "metrics.parquet"  # a published store's metrics, every cell's rows
PUBLISHED_MARK = ".harness-publish"  # in every published store: the only ones publish replaces
LIVE_FILE = ".live-viewer"  # in a suite folder while `harness view --live` runs: where to stream

SCHEMA_KEY = "schema"  # the checkpoint's and the manifest's layout version
CONFIG_SCHEMA = 1  # 1: every setting resolution fills is in the file (engine, reward units, ...)
CHECKPOINT_SCHEMA = 1  # 1: counters.evaluations and the buffer's mc_return column
MANIFEST_SCHEMA = 1  # 1: git_history
_CONFIG_HEADER = "# o2o-harness run config, schema "


def write_config(cell_dir: str | Path, config) -> None:
    """A cell's config.yaml, its first line its schema version."""
    write_yaml(Path(cell_dir) / CONFIG, config, header=f"{_CONFIG_HEADER}{CONFIG_SCHEMA}\n")


def config_schema(cell_dir: str | Path) -> int:
    """The schema version of a cell's config.yaml: its first line's, 0 where it has none."""
    path = Path(cell_dir) / CONFIG
    try:
        with open(path, "rb") as fh:
            first = fh.readline()
    except OSError as err:
        raise HarnessError(f"{path}: cannot be read ({err.strerror or err})") from None
    m = re.fullmatch(rb"# o2o-harness run config, schema (\d+)\s*", first)
    version = int(m.group(1)) if m else 0
    check_schema(path, version, CONFIG_SCHEMA)
    return version


def check_schema(path: Path, version: int, known: int) -> None:
    """A file of a layout newer than this code knows is one line, not a misreading."""
    if version > known:
        raise HarnessError(
            f"{path}: written by a newer o2o-harness (schema {version}; this one reads up to "
            f"{known}); update o2o-harness to read it"
        )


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


def process_gone(status: dict) -> str | None:
    """Why a "running" cell has no live process, where it is known dead on this host: the pid
    it recorded, or before it recorded one the runner that started it (`runner_pid`), no
    longer exists or is a zombie (exited, not yet reaped: it will never write again). A SIGKILL,
    the OOM killer, a reboot give no chance to say so. None where it may be alive or runs
    elsewhere. Read-only, never the cell's lock, so asking cannot race a cell that is starting."""
    if status.get("status") != "running":
        return None
    if status.get("host") != socket.gethostname():  # another node's, or a file from before host
        return None
    pid, runner = status.get("pid"), status.get("runner_pid")
    if isinstance(pid, int):
        return None if process_alive(pid) else f"pid {pid} gone"
    if isinstance(runner, int) and not process_alive(runner):
        return f"its runner, pid {runner}, gone before the cell started"
    return None


def process_alive(pid: int) -> bool:
    """The process exists and is not a zombie (signal 0 still finds a zombie)."""
    try:
        os.kill(pid, 0)  # signal 0: only asks whether it exists
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        pass
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
    except FileNotFoundError:
        return not Path("/proc/self").exists()  # gone since; or no /proc here: as kill said
    except OSError:
        return True
    # "pid (comm) S ...": comm may hold spaces and parentheses, the state follows the last ")"
    return stat[stat.rindex(b")") + 2 : stat.rindex(b")") + 3] not in (b"Z", b"X")


def write_json(path: Path, data: dict) -> None:
    """Atomic JSON write: readers never see half a file. On a full disk, where a new file has no
    room, the new text goes over the old file's own blocks instead, so a cell can still say it
    stopped ("interrupted") rather than stay "running"."""
    text = json.dumps(data, indent=1, sort_keys=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text)
    except OSError as err:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if err.errno != errno.ENOSPC or not _overwrite_in_place(path, text.encode()):
            raise
        return
    os.replace(tmp, path)


def _overwrite_in_place(path: Path, text: bytes) -> bool:
    """Write `text` over `path` where it fits the blocks the file already holds, padded with
    spaces (JSON's whitespace) to the old length so the file never grows; False where not."""
    try:
        st = path.stat()
        if len(text) > max(st.st_size, st.st_blocks * 512):
            return False
        with open(path, "r+b") as fh:
            fh.write(text.ljust(st.st_size, b" "))
            fh.flush()
            os.fsync(fh.fileno())
    except OSError:
        return False
    return True


def read_status(cell_dir: str | Path) -> dict:
    """The cell's status.json ({"status": "pending"} where there is none yet). A file that is
    not a JSON object with a known status is one line naming it (a wrong shape never reaches
    the runner, `harness status` or a report as a traceback)."""
    path = Path(cell_dir) / STATUS
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        return {"status": "pending"}
    try:
        status = json.loads(text)
    except ValueError:  # UnicodeDecodeError too
        return {"status": "pending"}  # a half-written file of an older version: as if none
    wrong = _status_shape_error(status)
    if wrong:
        raise HarnessError(
            f"{path}: not a cell status ({wrong}); delete it and rerun `harness run`: the cell "
            "resumes from its checkpoint"
        )
    return status


_STATUS_NUMBERS = ("env_step", "episode", "grad_step", "wall_seconds", "exit_code", "run_seconds")
_STATUS_NUMBER_MAPS = ("last_eval", "time_s")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _status_shape_error(status) -> str | None:
    """What makes `status` not one the runner wrote, in words; None where nothing does."""
    if not isinstance(status, dict):
        return "a JSON object expected"
    if status.get("status", "pending") not in STATUSES:
        return f"status {status.get('status')!r} is not one of {', '.join(STATUSES)}"
    for key in _STATUS_NUMBERS:
        if status.get(key) is not None and not _is_number(status[key]):
            return f"{key} {status[key]!r} is not a number"
    for key in ("pid", "runner_pid"):
        pid = status.get(key)
        if pid is not None and not (isinstance(pid, int) and 0 < pid < 2**31):
            return f"{key} {pid!r} is not a process id"
    for key in _STATUS_NUMBER_MAPS:
        value = status.get(key)
        if value is None:
            continue
        if not isinstance(value, dict) or not all(_is_number(v) for v in value.values()):
            return f"{key} is not a mapping of numbers"
    if status.get("last_eval") and not {"eval_return", "eval_success"} <= set(status["last_eval"]):
        return "last_eval lacks eval_return or eval_success"
    return None


def read_published_table(suite_dir: Path) -> pd.DataFrame:
    """A published store's metrics.parquet, every column checked and typed as a cell's
    metrics.csv reads (`cell` first): what reports and `harness run --from` read. pandas is
    imported here, not at the top: a training cell imports this module and never this."""
    import pandas as pd

    path = suite_dir / PUBLISHED_METRICS
    try:
        table = pd.read_parquet(path)
    except FileNotFoundError:
        raise HarnessError(
            f"{path}: missing from a published store; publish it again "
            "(`harness publish RUNS/SUITE --out {suite_dir}`)"
        ) from None
    except (OSError, ValueError) as err:  # pyarrow's errors derive from these
        raise HarnessError(f"{path}: not a metrics table ({err}); publish it again") from None
    want = ["cell", *METRIC_COLUMNS]
    if list(table.columns) != want:
        raise HarnessError(
            f"{path}: columns {list(table.columns)}, expected {want}; publish it again"
        )
    try:
        return pd.DataFrame(
            {
                "cell": table["cell"].astype(str),
                "phase": table["phase"].astype(str),
                "grad_step": table["grad_step"].astype("int64"),
                "env_step": table["env_step"].astype("int64"),
                "episode": table["episode"].astype("int64"),
                "metric": table["metric"].astype(str),
                "value": table["value"].astype("float64"),
            }
        )
    except (TypeError, ValueError) as err:
        raise HarnessError(
            f"{path}: a column of the wrong type ({err}); publish it again"
        ) from None


def read_manifest(suite_dir: str | Path) -> dict:
    """The suite's manifest.json, checked for the shape the runner writes. Missing is
    a HarnessError too; callers that accept a new suite check `exists()` first."""
    path = Path(suite_dir) / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise HarnessError(
            f"{Path(suite_dir)}: not a suite run folder (no {MANIFEST}); give RUNS/<suite>"
        ) from None
    except (ValueError, UnicodeDecodeError):
        manifest = None
    wrong = _manifest_shape_error(manifest)
    if wrong:
        raise HarnessError(
            f"{path}: not a suite manifest ({wrong}); delete it and rerun "
            "`harness run SUITE.yaml` to write it again (the cells' folders are kept and resume)"
        )
    return upgrade_manifest(path, manifest)


def upgrade_manifest(path: Path, manifest: dict) -> dict:
    """The manifest in today's layout. Version 0 (no `schema`): a manifest from before the
    commit history holds its one commit as `git_commit`, first run at `first_started`."""
    version = manifest.get(SCHEMA_KEY, 0)
    check_schema(path, version, MANIFEST_SCHEMA)
    if version == 0 and not manifest.get("git_history") and manifest.get("git_commit"):
        since = manifest.get("first_started")
        manifest = {**manifest, "git_history": [{"commit": manifest["git_commit"], "since": since}]}
    return {**manifest, SCHEMA_KEY: MANIFEST_SCHEMA}


def _manifest_shape_error(manifest) -> str | None:
    """What makes `manifest` not one the runner wrote, in words; None where nothing does."""
    if not isinstance(manifest, dict):
        return "damaged or cut short"
    cells = manifest.get("cells")
    if not isinstance(cells, dict) or not cells:
        return "no mapping of cells"
    if not all(isinstance(c, dict) for c in cells.values()):
        return "a cell's entry is not a mapping"
    order = manifest.get("cell_order", list(cells))
    if not isinstance(order, list) or not all(isinstance(c, str) and c in cells for c in order):
        return "cell_order is not a list of its cells"
    if not all(c and "/" not in c and c not in (".", "..") for c in cells):
        return "a cell's name is not a folder name"
    if not isinstance(manifest.get("git_history", []), list):
        return "git_history is not a list"
    if type(manifest.get(SCHEMA_KEY, 0)) is not int:
        return f"{SCHEMA_KEY} is not a whole number"
    return None


def write_status(cell_dir: str | Path, **fields) -> dict:
    """Merge `fields` into the cell's status.json."""
    assert fields.get("status", "running") in STATUSES, fields.get("status")
    status = read_status(cell_dir)
    status.update(fields)
    write_json(Path(cell_dir) / STATUS, status)
    return status
