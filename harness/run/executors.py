"""Executors: where a cell's subprocess runs. Both run the same function, `run_cell_process`:
`harness train --out CELL_DIR` in its own process group, log captured, memory capped with
setrlimit in the child, wall time enforced from outside (SIGTERM so it checkpoints, SIGKILL
after the grace period). The local executor calls it from a thread pool; the Ray executor
ships it to the cluster as a task."""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from harness import store

# A cell gets this long past its own wall budget (which it enforces itself) before the runner
# stops it from outside: the outside limit is for hangs, not for normal budget stops.
WALL_SLACK_SECONDS = 15.0
# memory_mb caps resident memory (RSS), watched from outside. The child also gets an
# address-space rlimit this much higher as a backstop that fails a runaway allocation at once:
# torch, MuJoCo and numba reserve a few GB of address space they never touch (a Lift cell:
# ~4.6 GB virtual, 0.9 GB RSS).
VIRTUAL_HEADROOM_MB = 8192
# A cell that has used no CPU time and written no status for this long is stalled (a process
# that ended in a futex wait after a full disk did so, 2026-12-20): the runner stops it as for a
# budget, SIGTERM then SIGKILL, and it ends interrupted, for a rerun to resume from its last
# checkpoint, rather than holding a worker until its wall budget. A working cell burns CPU in
# every phase and writes its status at every log.
STALL_SECONDS = 1800.0
_MEMORY_MARKERS = (
    "MemoryError",
    "Cannot allocate memory",
    "std::bad_alloc",
    "DefaultCPUAllocator: can't allocate",
)


@dataclass
class CellResult:
    cell_dir: str
    returncode: int | None
    # "wall_seconds" / "memory_mb" / "stalled" when the runner stopped it, "interrupted" on
    # Ctrl-C, "lost_node" / "held" (Ray)
    killed_for: str | None
    seconds: float
    error: str | None = None  # the cell could not be started at all (its folder unwritable, ...)


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def child_setup(memory_mb: int | None) -> Callable[[], None]:
    """Runs in a cell's (or a dataset job's) process before exec: it gets SIGTERM (checkpoint,
    or keep the demos saved, and stop) when the runner dies, however it dies (a SIGKILL, a closed
    terminal), so nothing outlives its runner and writes on unwatched; and the memory backstop."""
    runner = os.getpid()
    libc = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None

    def preexec() -> None:
        if libc is not None:
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
            if os.getppid() != runner:  # the runner died before the line above
                os._exit(3)
        if memory_mb:
            import resource

            limit = (int(memory_mb) + VIRTUAL_HEADROOM_MB) * 1024 * 1024
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return preexec


def _rss_mb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except (FileNotFoundError, ProcessLookupError, ValueError):
        pass
    return 0.0


def _cpu_ticks(pid: int) -> int | None:
    """utime + stime of a process (clock ticks), None where /proc does not say."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])  # fields 14 and 15 of proc(5)
    except (OSError, IndexError, ValueError):
        return None


class StallWatch:
    """Tells when a cell's process has used no CPU time and its status has not changed for
    `limit` seconds. Armed only once the trainer runs (its status names its pid): before that a
    cell may rightly wait on a dataset another process is making. Where /proc cannot say (not
    Linux), it never calls a stall."""

    def __init__(self, pid: int, status_path: Path, limit: float):
        self.pid, self.path, self.limit = pid, status_path, limit
        self._seen: tuple[int | None, int | None] = (None, None)
        self._since = time.monotonic()
        self._armed = False

    def _mtime(self) -> int | None:
        try:
            return self.path.stat().st_mtime_ns
        except OSError:
            return None

    def stalled(self) -> bool:
        if not self._armed:
            with contextlib.suppress(Exception):  # a status half-written: look again later
                self._armed = store.read_status(self.path.parent).get("pid") == self.pid
            if not self._armed:
                return False
        now = (_cpu_ticks(self.pid), self._mtime())
        if now[0] is None or now != self._seen:
            self._seen, self._since = now, time.monotonic()
            return False
        return time.monotonic() - self._since > self.limit


def run_cell_process(
    cell_dir: str,
    wall_seconds: float | None,
    memory_mb: int | None,
    grace_seconds: float,
    stop: threading.Event | None = None,
    release_wait: float = 0.0,
    stall_seconds: float | None = STALL_SECONDS,
) -> CellResult:
    """Run one cell to its end; returns how it ended (the cell writes its own status).
    `release_wait`: a resubmitted cell first waits this long for its previous process to let go.
    `stall_seconds`: stop it as stalled after this long without CPU time or status (None: never)."""
    t0 = time.monotonic()
    if release_wait and store.wait_for_release(Path(cell_dir), release_wait):
        # Its old process still writes (or a dead node's lock has not expired yet): not a
        # failure, it stays interrupted for a later `harness run`.
        return CellResult(cell_dir, None, "held", time.monotonic() - t0)
    cmd = [sys.executable, "-m", "harness.cli", "train", "--out", cell_dir]
    full_env = {
        **os.environ,
        "PYTHONUNBUFFERED": "1",
        "OMP_NUM_THREADS": "1",
        "MUJOCO_GL": "disable",
        "HARNESS_CELL_STARTED": repr(time.time()),
    }
    try:
        log = open(Path(cell_dir) / store.LOG, "ab")  # noqa: SIM115 (closed below)
    except OSError as err:
        return CellResult(
            cell_dir,
            None,
            None,
            time.monotonic() - t0,
            error=f"cannot open {store.LOG}: {err.strerror}",
        )
    with log:
        proc = subprocess.Popen(
            cmd,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=child_setup(memory_mb),
            env=full_env,
        )
        deadline = None if wall_seconds is None else t0 + wall_seconds + WALL_SLACK_SECONDS
        watch = StallWatch(proc.pid, Path(cell_dir) / store.STATUS, stall_seconds or math.inf)
        killed_for = None
        checked = time.monotonic()
        while proc.poll() is None:
            if killed_for is None and deadline is not None and time.monotonic() > deadline:
                killed_for = "wall_seconds"
            if killed_for is None and time.monotonic() - checked > 5.0:
                checked = time.monotonic()
                if watch.stalled():
                    killed_for = "stalled"
            if killed_for is None and memory_mb and _rss_mb(proc.pid) > memory_mb:
                killed_for = "memory_mb"
            if killed_for is None and stop is not None and stop.is_set():
                killed_for = "interrupted"
            if killed_for is not None:
                _stop_group(proc, grace_seconds)
                break
            time.sleep(0.2)
        proc.wait()
    return CellResult(cell_dir, proc.returncode, killed_for, time.monotonic() - t0)


def _stop_group(proc: subprocess.Popen, grace_seconds: float) -> None:
    """SIGTERM the cell's process group (it checkpoints), SIGKILL whatever is left after grace."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=grace_seconds)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)


def settle_status(result: CellResult, memory_mb: int | None) -> dict:
    """The cell's final status from what it wrote and how its process ended."""
    cell_dir = Path(result.cell_dir)
    if result.error:
        return store.write_status(cell_dir, status="failed", error=result.error)
    status = store.read_status(cell_dir)
    if status.get("status") in store.FINISHED + ("interrupted", "failed"):
        if result.killed_for in ("wall_seconds", "memory_mb") and status["status"] == "interrupted":
            status = store.write_status(
                cell_dir, status="budget_exceeded", stop_reason=result.killed_for
            )
        return store.write_status(
            cell_dir, exit_code=result.returncode, run_seconds=round(result.seconds, 3)
        )
    # It died without saying how: find out from the way it ended and its log.
    tail = _log_tail(cell_dir / store.LOG)
    if result.killed_for in ("wall_seconds", "memory_mb"):
        fields = {"status": "budget_exceeded", "stop_reason": result.killed_for}
    elif result.killed_for == "interrupted":
        fields = {"status": "interrupted", "stop_reason": "runner stopped"}
    elif result.killed_for == "lost_node":  # a Ray node went away with the cell on it
        fields = {"status": "interrupted", "stop_reason": "lost its node"}
    elif result.killed_for == "stalled":
        fields = {
            "status": "interrupted",
            "stop_reason": "stalled: no CPU time and no status change (executor.stall_seconds)",
        }
    elif result.killed_for == "held":
        fields = {"status": "interrupted", "stop_reason": "its previous process still held it"}
    elif memory_mb and any(m in tail for m in _MEMORY_MARKERS):
        fields = {"status": "budget_exceeded", "stop_reason": "memory_mb"}
    elif result.returncode == 3:  # `harness train` stopped on a full disk and could not say so
        reason = store.NO_SPACE if store.NO_SPACE in tail else "stopped, exit code 3"
        fields = {"status": "interrupted", "stop_reason": reason}
    elif result.returncode is not None and result.returncode < 0:
        # Killed from outside (OOM killer, a lost node, kill -9): resumable from its checkpoint.
        fields = {
            "status": "interrupted",
            "stop_reason": f"killed by {_signal_name(-result.returncode)}",
        }
    else:
        last = [ln for ln in tail.splitlines() if ln.strip()]
        fields = {
            "status": "failed",
            "error": last[-1][:500] if last else f"exit code {result.returncode}",
        }
    return store.write_status(
        cell_dir, exit_code=result.returncode, run_seconds=round(result.seconds, 3), **fields
    )


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:  # a real-time signal has no name
        return f"signal {number}"


def _log_tail(path: Path, size: int = 8192) -> str:
    try:
        with open(path, "rb") as fh:
            fh.seek(max(0, path.stat().st_size - size))
            return fh.read().decode(errors="replace")
    except FileNotFoundError:
        return ""


@dataclass
class Job:
    cell_dir: str
    wall_seconds: float | None
    memory_mb: int | None


class LocalExecutor:
    """Cells as subprocesses on this machine, `workers` at a time."""

    def __init__(
        self, workers: int, grace_seconds: float, stall_seconds: float | None = STALL_SECONDS
    ):
        self.workers = max(1, workers)
        self.grace, self.stall = grace_seconds, stall_seconds
        self.stop = threading.Event()

    def map(
        self,
        jobs: Iterable[Job],
        on_start: Callable[[Job], bool],  # False: not to be started (its status unwritable)
        on_done: Callable[[Job, CellResult], None],
        tick: Callable[[], None],
    ) -> None:
        jobs = list(jobs)
        with ThreadPoolExecutor(self.workers) as pool:
            pending: dict[Future, Job] = {}
            queue = list(jobs)
            while queue or pending:
                while queue and len(pending) < self.workers and not self.stop.is_set():
                    job = queue.pop(0)
                    if not on_start(job):
                        continue
                    pending[
                        pool.submit(
                            run_cell_process,
                            job.cell_dir,
                            job.wall_seconds,
                            job.memory_mb,
                            self.grace,
                            self.stop,
                            0.0,
                            self.stall,
                        )
                    ] = job
                if self.stop.is_set():
                    queue.clear()
                if not pending:
                    break
                done, _ = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
                for fut in done:
                    on_done(pending.pop(fut), fut.result())
                tick()


class RayExecutor:
    """Cells as Ray tasks (`cpus_per_cell` CPUs each); the run store must be on a path every node
    sees. The task runs the same `run_cell_process` as the local executor. A cell whose node is
    lost (its task fails with a Ray system error, not an error of its own) is recorded as
    interrupted and resubmitted, up to `lost_node_retries` times: it resumes from its last
    checkpoint on whichever node has room."""

    def __init__(
        self,
        address: str,
        cpus_per_cell: float,
        grace_seconds: float,
        lost_node_retries: int = 2,
        stall_seconds: float | None = STALL_SECONDS,
    ):
        try:
            import ray
        except ImportError:
            from harness.errors import HarnessError

            raise HarnessError("the ray executor needs Ray: pip install -e '.[ray]'") from None
        self.ray = ray
        if not ray.is_initialized():
            ray.init(address=address, log_to_driver=False)
        self.cpus = cpus_per_cell
        self.grace, self.stall = grace_seconds, stall_seconds
        self.retries = lost_node_retries
        self.stop = threading.Event()

    def map(self, jobs: Iterable[Job], on_start, on_done, tick) -> None:
        ray = self.ray
        # max_retries=0: Ray must not rerun a lost task behind our back; we record the loss first.
        remote = ray.remote(num_cpus=self.cpus, max_retries=0)(run_cell_process)
        refs: dict = {}
        lost: dict[str, int] = {}

        def submit(job: Job, release_wait: float = 0.0) -> None:
            refs[
                remote.remote(
                    job.cell_dir,
                    job.wall_seconds,
                    job.memory_mb,
                    self.grace,
                    None,
                    release_wait,
                    self.stall,
                )
            ] = job

        for job in jobs:
            if on_start(job):
                submit(job)
        while refs:
            if self.stop.is_set():
                for ref in refs:
                    ray.cancel(ref, force=True)  # also kills the cell's subprocess
                for job in refs.values():
                    on_done(job, CellResult(job.cell_dir, None, "interrupted", 0.0))
                return
            done, _ = ray.wait(list(refs), num_returns=1, timeout=1.0)
            for ref in done:
                job = refs.pop(ref)
                lost_how = None
                try:
                    result = ray.get(ref)
                    if (
                        result.killed_for is None
                        and result.returncode is not None
                        and result.returncode < 0
                    ):
                        # The cell's process was killed from outside while its task lived on
                        # (a node going down kills them in either order).
                        lost_how = f"was killed by {_signal_name(-result.returncode)}"
                except ray.exceptions.RayTaskError as err:  # run_cell_process itself raised
                    result = CellResult(
                        job.cell_dir,
                        None,
                        None,
                        0.0,
                        error=f"ray task failed: {str(err).splitlines()[0][:300]}",
                    )
                except ray.exceptions.RayError as err:  # the node or the worker is gone
                    result = CellResult(job.cell_dir, None, "lost_node", 0.0)
                    lost_how = f"lost its node ({type(err).__name__})"
                if lost_how and lost.get(job.cell_dir, 0) < self.retries:
                    try:  # recorded first: the runner may die too
                        resumable = (
                            settle_status(result, job.memory_mb).get("status") == "interrupted"
                        )
                    except OSError:  # its folder cannot be written: on_done records that
                        resumable = False
                    if resumable:  # not a crash of its own (SIGSEGV after failing, a memory abort)
                        n = lost[job.cell_dir] = lost.get(job.cell_dir, 0) + 1
                        print(
                            f"harness: {Path(job.cell_dir).name} {lost_how}; "
                            "resuming it from its checkpoint "
                            f"on a node with room ({n}/{self.retries})",
                            file=sys.stderr,
                        )
                        submit(job, release_wait=self.grace + 5)
                        continue
                on_done(job, result)
            tick()
