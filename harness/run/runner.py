"""`harness run suite.yaml`: expand the matrix, check the run store against it (a changed cell is
refused, a grown budget goes on), make the datasets, run each cell as a `harness train`
subprocess under its budget through an executor (local or Ray), isolate failures, resume what
was interrupted, show progress and write the suite's manifest. `harness status` is status.py."""

from __future__ import annotations

import contextlib
import errno
import os
import platform
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from harness import store
from harness.config import to_mapping
from harness.errors import HarnessError
from harness.run.executors import Job, LocalExecutor, RayExecutor, child_setup, settle_status
from harness.run.from_published import read_published, take_published
from harness.run.status import (
    CellPhase,
    cell_phase,
    cell_progress_and_phase,
    cells_text,
    duration_text,
)
from harness.run.suites import Cell, Suite, load_suite, select_cells
from harness.train.budgets import PLANNED, Budget
from harness.version import git_commit

LOCK = ".lock"
PROGRESS_SECONDS = 30.0  # off a TTY: a progress line at most this often
PACKAGES = (
    "torch",
    "numpy",
    "robosuite",
    "mujoco",
    "h5py",
    "pandas",
    "rerun-sdk",
    "gymnasium",
    "ray",
)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[name] = metadata.version(name)
    return out


@contextlib.contextmanager
def suite_lock(suite_dir: Path):
    """One `harness run` per suite folder; the kernel drops the lock when its holder dies."""
    suite_dir.mkdir(parents=True, exist_ok=True)
    with store.folder_lock(suite_dir, LOCK, "another `harness run`"):
        yield


def _check_runs_dir(runs_dir: Path, suite_dir: Path) -> None:
    """The suite's folder lies directly in --runs-dir, which can be made and written."""
    if suite_dir.resolve().parent != runs_dir.resolve():
        raise HarnessError(
            f"suite folder {suite_dir} would lie outside --runs-dir {runs_dir}; rename the suite"
        )
    try:
        suite_dir.mkdir(parents=True, exist_ok=True)
        probe = suite_dir / ".write-probe"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise HarnessError(
            f"{suite_dir}: cannot write the run store there ({err.strerror}); "
            "give --runs-dir a folder you can write"
        ) from None


def _wait_for_release(cell_dir: Path, seconds: float) -> str | None:
    holder = store.cell_in_use(cell_dir)
    if holder:
        print(
            f"harness: waiting up to {seconds:.0f}s for {cell_dir.name} to stop: {holder}",
            file=sys.stderr,
        )
        holder = store.wait_for_release(cell_dir, seconds)
    return holder


def _never_started(cell_dir: Path) -> bool:
    """A cell planned but never run: its folder holds its config and a pending status alone."""
    return store.read_status(cell_dir).get("status", "pending") == "pending" and {
        p.name for p in cell_dir.iterdir()
    } <= {store.CONFIG, store.STATUS}


def _budget_grew(stored: dict, new: dict) -> bool:
    """Whether two configs differ only in the budget, the planned length no shorter in `new`
    (its limits, wall_seconds and memory_mb, may change too): such a cell goes on, not anew."""
    sb, nb = stored.get("budget") or {}, new.get("budget") or {}
    if {**stored, "budget": None} != {**new, "budget": None} or sb == nb:
        return False
    if sb.get("pretrain_steps") != nb.get("pretrain_steps"):
        return False
    for key in PLANNED:  # None is no bound: longer than any
        old, longer = sb.get(key), nb.get(key)
        if longer is not None and (old is None or longer < old):
            return False
    return True


def _extend(cell: Cell, d: Path, stored: dict, new: dict) -> None:
    """A cell under a longer budget: its config takes it; one that ended `done` at its planned
    length resumes from the checkpoint before its final one (the final state lies mid-episode;
    the one before, at an episode's end, is where any resume starts), so it continues to the
    metrics an uninterrupted run of the longer budget writes."""
    store.write_config(d, cell.config)
    st = store.read_status(d)
    bound = st.get("stop_reason")
    if st.get("status") == "done" and bound in PLANNED:
        if new["budget"][bound] == stored["budget"][bound]:
            return  # the bound that ended it did not move (only a limit changed)
        (d / store.CHECKPOINT).unlink(missing_ok=True)
        store.write_status(
            d, status="interrupted", stop_reason="continues to the suite's longer budget"
        )


def _check_store(suite: Suite, suite_dir: Path, force_new: bool) -> None:
    """Refuse to mix a changed suite into an existing run folder (unless --force-new). A cell
    that never started has no results to mix: it takes the suite's config as it is now; one
    whose budget alone grew goes on to it (_extend)."""
    mismatched, replanned, extended = _compare_cells(suite, suite_dir, force_new)
    manifest = suite_dir / store.MANIFEST
    stale = []
    if manifest.exists():
        old = store.read_manifest(suite_dir).get("cells", {})
        stale = [c for c in old if c not in {cell.id for cell in suite.cells}]
    if not (mismatched or stale):
        _take_changes(suite_dir, replanned, extended)
        return
    if not force_new:
        what = (
            f"cell {mismatched[0].id} has a different stored config"
            if mismatched
            else f"cell {stale[0]} is no longer in the suite"
        )
        raise HarnessError(
            f"{suite_dir}: the suite changed since these runs ({what}); "
            "use --force-new to keep the old runs aside and start anew, or a new --runs-dir"
        )
    aside = suite_dir.with_name(f"{suite_dir.name}.old-{datetime.now().strftime('%Y%m%d-%H%M%S')}")
    for entry in list(suite_dir.iterdir()):
        if entry.name != LOCK:
            aside.mkdir(exist_ok=True)
            shutil.move(str(entry), aside / entry.name)
    print(f"harness: earlier runs moved to {aside}", file=sys.stderr)


def _compare_cells(
    suite: Suite, suite_dir: Path, force_new: bool
) -> tuple[list[Cell], list[Cell], list[tuple[Cell, dict, dict]]]:
    """The started cells whose stored config differs from the suite's, split into those that
    never ran (replanned), those whose budget alone grew (extended) and the rest (mismatched)."""
    from harness.train.cell_config import stored_mapping

    mismatched: list[Cell] = []
    replanned: list[Cell] = []
    extended: list[tuple[Cell, dict, dict]] = []
    for cell in suite.cells:
        d = suite_dir / cell.id
        if not (d / store.CONFIG).exists():
            continue
        new = to_mapping(cell.config)
        stored: dict | None = None
        try:
            stored = stored_mapping(d)
            changed = stored != new
        except HarnessError as err:  # damaged: a cell that ran has lost its only input
            if not (force_new or _never_started(d)):
                raise HarnessError(
                    f"{err}; it is the only record of how cell {cell.id} ran: restore it, or "
                    "use --force-new to keep the old runs aside and start anew"
                ) from None
            changed = True
        if changed and _never_started(d):
            replanned.append(cell)
        elif changed and stored is not None and _budget_grew(stored, new):
            extended.append((cell, stored, new))
        elif changed:
            mismatched.append(cell)
    return mismatched, replanned, extended


def _take_changes(
    suite_dir: Path, replanned: list[Cell], extended: list[tuple[Cell, dict, dict]]
) -> None:
    """Cells never started take the suite's config; cells whose budget grew go on to it."""
    for cell in replanned:
        store.write_config(suite_dir / cell.id, cell.config)
    for cell, stored, new in extended:
        _extend(cell, suite_dir / cell.id, stored, new)
    for group, what in (
        (replanned, "taking the suite's changed config, not started yet"),
        ([c for c, _, _ in extended], "going on to the suite's longer budget"),
    ):
        if group:
            names = ", ".join(c.id for c in group[:3]) + (", ..." if len(group) > 3 else "")
            print(f"harness: {what}: {cells_text(len(group))} ({names})", file=sys.stderr)


def _commit_history(old: dict) -> list[dict]:
    """Every commit a `harness run` of this store ran at, oldest first, each with when it first
    did: cells resumed or started after a code change ran the newer code."""
    history = [h for h in old.get("git_history", []) if isinstance(h, dict) and "commit" in h]
    commit = git_commit()
    if not history or history[-1]["commit"] != commit:
        history.append({"commit": commit, "since": _now()})
    return history


def _write_manifest(suite: Suite, suite_dir: Path, **extra) -> None:
    path = suite_dir / store.MANIFEST
    old = store.read_manifest(suite_dir) if path.exists() else {}
    manifest = {
        store.SCHEMA_KEY: store.MANIFEST_SCHEMA,
        "suite": suite.name,
        "suite_file": str(suite.path),
        "suite_text": suite.text,
        "description": suite.description,
        "cells": {
            c.id: {"keys": c.keys, "learner_set": c.learner_set, "config": to_mapping(c.config)}
            for c in suite.cells
        },
        "cell_order": [c.id for c in suite.cells],
        "git_commit": git_commit(),
        "git_history": _commit_history(old),
        "versions": _versions(),
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "first_started": old.get("first_started", _now()),
        **extra,
    }
    store.write_json(path, manifest)


class ProgressView:
    """A live view on a TTY, a plain line every 30 s elsewhere."""

    def __init__(self, suite_dir: Path, cells: list[str], total: int, already: int):
        self.dir, self.cells, self.total, self.already = suite_dir, cells, total, already
        self.running: dict[str, float] = {}
        self.counts: dict[str, int] = {}
        self.durations: list[float] = []
        self.tty = sys.stderr.isatty()
        self._last = 0.0
        self._lines = 0
        self.t0 = time.monotonic()
        self._phase_seen: dict[str, tuple[CellPhase, CellPhase]] = {}  # (first, last seen)

    def _phase_left(self, cell: str, phase: CellPhase | None) -> float | None:
        """Seconds until the current phase ends at the rate the cell has run since this view
        first saw it in that phase, on the cell's own wall clock (a queue wait does not count; a
        rewind to a checkpoint starts the rate again); None until it has one."""
        if phase is None or phase.total is None or phase.wall_seconds is None:
            return None
        seen = self._phase_seen.get(cell)
        if seen is None or seen[1].name != phase.name or phase.done < seen[1].done:
            self._phase_seen[cell] = (phase, phase)
            return None
        first = seen[0]
        self._phase_seen[cell] = (first, phase)
        steps, secs = phase.done - first.done, phase.wall_seconds - (first.wall_seconds or 0.0)
        if steps <= 0 or secs <= 0:
            return None
        return max(0, phase.total - phase.done) * secs / steps

    @staticmethod
    def _phase_text(phase: CellPhase | None, left: float | None) -> str:
        """', env steps done in ~40 min' (`left` from `_phase_left`); '' until it has a rate."""
        if phase is None or left is None:
            return ""
        what = {"pretrain": "pretraining", "env": "env steps", "grad": "grad steps"}[phase.name]
        return f", {what} done in ~{duration_text(left)}"

    def start(self, cell: str) -> None:
        self.running[cell] = time.monotonic()
        self._phase_seen.pop(cell, None)

    def done(self, cell: str, status: str, reason: str | None = None) -> None:
        """A cell that ran its whole budget (done, budget_exceeded) feeds the ETA with its whole
        wall time (over every resume: its status' wall_seconds; this process' share where that
        is unreadable). One that ended early (diverged, failed, interrupted) feeds nothing: a
        critic that diverged 18k steps into 500k says nothing of what the next cell costs."""
        here = time.monotonic() - self.running.pop(cell, time.monotonic())
        self._phase_seen.pop(cell, None)
        if status in ("done", "budget_exceeded"):
            phase = cell_phase(self.dir / cell)  # never raises: an unreadable status is None
            wall = None if phase is None else phase.wall_seconds
            self.durations.append(wall if wall is not None else here)
        self.counts[status] = self.counts.get(status, 0) + 1
        why = f" ({reason})" if reason else ""
        print(f"[{self.finished}/{self.total}] {cell}: {status}{why}", file=sys.stderr, flush=True)
        self._lines = 0

    @property
    def finished(self) -> int:
        return self.already + sum(self.counts.values())

    def _eta(
        self,
        workers: int,
        phases: dict[str, CellPhase | None],
        lefts: dict[str, float | None] | None = None,
    ) -> str:
        """The cells left at the finished cells' mean wall time, a running one (its phase in
        `phases`) only for the share of its planned steps still to come (one 83% through its env
        steps owes 17% of a cell). Before any cell has finished, a cell's wall time is guessed
        from the running cells in their last phase: the wall they have run plus what their rate
        says is left (`lefts`, seconds), marked so; '?' where none has a rate yet."""
        left = self.total - self.finished
        if left <= 0:
            return "?"
        durations, guessed = self.durations, ""
        if not durations:
            lefts = lefts or {}
            durations = [
                phase.wall_seconds + cell_left
                for c, phase in phases.items()
                if phase is not None and phase.name != "pretrain" and phase.wall_seconds
                if (cell_left := lefts.get(c)) is not None
            ]
            guessed = " (no cell finished yet: from the running cells' rates)"
        if not durations:
            return "?"
        mean = sum(durations) / len(durations)
        owed = float(left - len(self.running))
        for cell in self.running:
            phase = phases.get(cell)
            if phase is None or phase.name == "pretrain" or not phase.total:
                owed += 1.0
            else:
                owed += 1.0 - min(1.0, phase.done / phase.total)
        return duration_text(mean * owed / max(1, min(workers, left))) + guessed

    def tick(self, workers: int) -> None:
        now = time.monotonic()
        if not self.tty and now - self._last < PROGRESS_SECONDS:
            return
        self._last = now
        counts = (
            ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items())) or "none finished yet"
        )
        rows, phases, lefts = [], {}, {}
        for c, t in self.running.items():  # one read of each running cell's files
            progress, phases[c] = cell_progress_and_phase(self.dir / c)
            lefts[c] = self._phase_left(c, phases[c])
            rows.append(f"  {c}: {progress}, {now - t:.0f}s{self._phase_text(phases[c], lefts[c])}")
        head = (
            f"{self.finished}/{self.total} cells finished ({counts}); "
            f"running {len(self.running)}; ETA {self._eta(workers, phases, lefts)}"
        )
        if self.tty:
            sys.stderr.write("\x1b[F\x1b[K" * self._lines + "\n".join([head, *rows]) + "\n")
            self._lines = 1 + len(rows)
        else:
            sys.stderr.write("\n".join([head, *rows]) + "\n")
        sys.stderr.flush()


def prepare_datasets(
    cells: list[Cell], suite_dir: Path, workers: int, stop: threading.Event | None = None
) -> set[str]:
    """Generate the cells' generated datasets up front, then recompute the obs of those whose
    files lack a cell's obs keys, `workers` at a time, so that no cell waits on another's work
    (cells would serialise on the cache locks otherwise). Stopped (`stop` set: a signal), the
    ids of the cells whose dataset job was under way; else none."""
    from harness.data.catalogue import DATASET_NAMES, cache_path, dataset_file

    users: dict[str, set[str]] = {}  # a job's label -> the cells waiting on it

    specs = {
        (c.config.dataset, c.config.dataset_demos, c.config.dataset_seed)
        for c in cells
        if c.config.dataset in DATASET_NAMES
    }
    queue = sorted(
        (s for s in specs if not cache_path(*s).exists()), key=lambda s: (s[0], s[1] or 0, s[2])
    )
    jobs = []
    for name, demos, seed in queue:
        cmd = [sys.executable, "-m", "harness.cli", "demos", "make", name, "--seed", str(seed)]
        label = f"dataset {name} ({demos if demos is not None else 'full size'})"
        jobs.append((label, cmd + ([] if demos is None else ["--demos", str(demos)])))
        users[label] = {
            c.id
            for c in cells
            if (c.config.dataset, c.config.dataset_demos, c.config.dataset_seed)
            == (name, demos, seed)
        }
    started = _run_before_cells(jobs, workers, suite_dir / "datasets.log", "generating", stop)
    if stop is not None and stop.is_set():
        return {c for label in started for c in users[label]}

    from harness.data.obs_from_states import needs_recompute

    recompute = {}
    for c in cells:
        if c.config.dataset is None or c.config.task.env_kwargs:
            continue  # (a cell with its own env_kwargs makes its own copy)
        path = (
            cache_path(c.config.dataset, c.config.dataset_demos, c.config.dataset_seed)
            if c.config.dataset in DATASET_NAMES
            else dataset_file(c.config.dataset)
        )
        try:
            if path.exists() and needs_recompute(path, c.config.task.obs_keys):
                recompute[(str(path), c.config.task.obs_keys)] = path.name
                users.setdefault(f"obs of {path.name} from its states", set()).add(c.id)
        except HarnessError as err:  # a damaged file: its cells fail on it, the others go on
            print(f"harness: {err}", file=sys.stderr)
    jobs = [
        (
            f"obs of {label} from its states",
            [sys.executable, "-m", "harness.cli", "demos", "obs", path, "--keys", ",".join(keys)],
        )
        for (path, keys), label in sorted(recompute.items())
    ]
    started = _run_before_cells(jobs, workers, suite_dir / "datasets.log", "recomputing", stop)
    return {c for label in started for c in users[label]}


class _BeforeCellsJob:
    """One dataset job's process, its output copied into the shared log line by line (so a
    failure names its own last line, not another job's) and its latest progress line kept."""

    DONE_OF = re.compile(r"(\d+)/(\d+) demos")

    def __init__(self, label: str, cmd: list[str], log, lock: threading.Lock):
        self.label, self.last, self.shown = label, "", ""
        self.first: tuple[int, float] | None = None  # (demos done, when) at the first progress
        self.proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            preexec_fn=child_setup(None),  # SIGTERM when the runner dies, as the cells get
        )
        self._copy = threading.Thread(target=self._copy_out, args=(log, lock), daemon=True)
        self._copy.start()

    def _copy_out(self, log, lock: threading.Lock) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            with lock:
                log.write(raw)
                log.flush()
            line = raw.decode(errors="replace").strip()
            if line:
                self.last = line
                done = self.DONE_OF.search(line)
                if done and self.first is None:
                    self.first = (int(done.group(1)), time.monotonic())

    def finished(self) -> int | None:
        code = self.proc.poll()
        if code is not None:
            self._copy.join(timeout=5)  # the last lines are in the log before it is read
        return code

    def progress(self) -> str:
        """'dataset can-mg (full size): 390/3900 demos, ..., ~37 min left', or ''
        when nothing new was printed since the last call."""
        line = self.last
        if not line or line == self.shown:
            return ""
        self.shown = line
        done, eta = self.DONE_OF.search(line), ""
        if done and self.first is not None:
            k, n = int(done.group(1)), int(done.group(2))
            rate = (k - self.first[0]) / max(time.monotonic() - self.first[1], 1e-9)
            if rate > 0 and k < n:
                eta = f", ~{duration_text((n - k) / rate)} left"
        return f"{self.label}: {line}{eta}"


def _run_before_cells(
    jobs: list[tuple[str, list[str]]],
    workers: int,
    log_path: Path,
    doing: str,
    stop: threading.Event | None = None,
) -> list[str]:
    """Run (label, command) jobs `workers` at a time, output to `log_path`, each job's latest
    progress shown every 30 s; the first failure stops the rest and is one line naming its
    reason. `stop` set (a signal) stops them as the cell phase stops cells: each job gets
    SIGTERM (a generation keeps the demos it saved) and the labels of those under way are
    returned; [] once all are done."""
    if not jobs:
        return []
    print(
        f"harness: {doing} before the cells start: {', '.join(label for label, _ in jobs)}",
        file=sys.stderr,
    )
    queue = list(jobs)
    running: list[_BeforeCellsJob] = []
    lock = threading.Lock()
    shown = time.monotonic()
    with open(log_path, "ab") as log:
        while queue or running:
            while queue and len(running) < workers and not (stop and stop.is_set()):
                running.append(_BeforeCellsJob(*queue.pop(0), log, lock))
            time.sleep(0.2)
            if stop is not None and stop.is_set():
                _stop_jobs(running)
                return [job.label for job in running]
            for job in [j for j in running if j.finished() is not None]:
                running.remove(job)
                code = job.proc.returncode
                if code != 0:
                    _stop_jobs(running)
                    why = (
                        f": {job.last.removeprefix('harness: error: ')}"
                        if job.last
                        else f" (exit {code})"
                    )
                    raise HarnessError(f"{doing} {job.label} failed{why} (log: {log_path})")
                print(f"harness: {job.label} ready", file=sys.stderr)
            if time.monotonic() - shown >= PROGRESS_SECONDS:
                shown = time.monotonic()
                for job in running:
                    if line := job.progress():
                        print(f"harness: {line}", file=sys.stderr)
    return []


def _stop_jobs(jobs: list[_BeforeCellsJob], grace_seconds: float = 30.0) -> None:
    """SIGTERM each job, then SIGKILL what is left after the grace: none outlives the runner."""
    for job in jobs:
        job.proc.terminate()
    deadline = time.monotonic() + grace_seconds
    for job in jobs:
        try:
            job.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            job.proc.kill()
            job.proc.wait()


@contextlib.contextmanager
def _stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP (a closed terminal) set `stop`, said in one line, in the
    preparation as in the cell phase: what runs checkpoints and a later `harness run` goes on."""

    def on_signal(_sig, _frame) -> None:
        if not stop.is_set():
            print(
                "\nharness: stopping; cells checkpoint and a later `harness run` continues them",
                file=sys.stderr,
            )
        stop.set()

    handlers = {
        s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    }
    try:
        yield
    finally:
        for s, old in handlers.items():
            signal.signal(s, old)


def run_suite(args) -> int:
    """`harness run`: every cell of the suite not yet finished, each as its own process."""
    suite = load_suite(args.suite)
    cells = select_cells(suite, getattr(args, "cells", None))
    suite_dir = Path(args.runs_dir) / suite.name
    executor_cfg = suite.executor
    kind = args.executor or executor_cfg.kind
    workers = args.workers or executor_cfg.workers or os.cpu_count() or 1
    if args.dry_run:
        _print_plan(suite, cells, suite_dir, kind, workers)
        return 0
    # Before anything is written: a missing Ray, or no cluster, leaves the store as it was.
    executor: LocalExecutor | RayExecutor
    if kind == "ray":
        executor = RayExecutor(
            args.address or executor_cfg.address,
            executor_cfg.cpus_per_cell,
            executor_cfg.grace_seconds,
            executor_cfg.lost_node_retries,
            executor_cfg.stall_seconds,
        )
    else:
        executor = LocalExecutor(workers, executor_cfg.grace_seconds, executor_cfg.stall_seconds)
    source = Path(args.from_published) if getattr(args, "from_published", None) else None
    published = read_published(source) if source else None  # refused before anything is written
    _check_runs_dir(Path(args.runs_dir), suite_dir)
    if (suite_dir / store.PUBLISHED_MARK).is_file():  # before the lock: nothing written there
        raise HarnessError(
            f"{suite_dir}: a published store (`harness publish`), which reports read and no run "
            "writes; give `harness run` another --runs-dir"
        )
    with suite_lock(suite_dir):
        _check_store(suite, suite_dir, args.force_new)
        _write_manifest(suite, suite_dir, last_started=_now(), last_ended=None)
        if source and published:
            take_published(suite, suite_dir, source, published, {c.id for c in cells})
        todo, skipped = _cells_to_run(
            suite,
            {c.id for c in cells},
            suite_dir,
            args.retry_failed,
            executor_cfg.grace_seconds,
            retry_exceeded=getattr(args, "retry_exceeded", False),
        )
        view = ProgressView(suite_dir, [c.id for c in cells], len(cells), skipped)
        disk_full = False
        with _stop_on_signals(executor.stop):
            if todo and kind == "local":
                waiting = prepare_datasets(cells, suite_dir, workers, executor.stop)
                for job in todo:
                    if Path(job.cell_dir).name in waiting:
                        store.write_status(
                            job.cell_dir,
                            status="interrupted",
                            stop_reason="runner stopped while preparing its dataset",
                        )
            if not executor.stop.is_set():
                disk_full = _execute(executor, todo, view, workers)
        _write_manifest(
            suite, suite_dir, last_ended=_now(), wall_seconds=round(time.monotonic() - view.t0, 3)
        )
    if disk_full:  # the CLI's one line for it; the statuses could not all be written
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    statuses = [store.read_status(suite_dir / c.id).get("status") for c in cells]
    summary = ", ".join(f"{s} {statuses.count(s)}" for s in store.STATUSES if statuses.count(s))
    print(f"{suite_dir}: {summary}")
    if executor.stop.is_set():
        return 130
    return 0 if all(s in store.FINISHED for s in statuses) else 1


def _print_plan(suite: Suite, cells: list[Cell], suite_dir: Path, kind: str, workers: int) -> None:
    of = f" of {len(suite.cells)}" if len(cells) < len(suite.cells) else ""
    print(
        f"suite {suite.name}: {len(cells)}{of} {'cell' if len(suite.cells) == 1 else 'cells'} "
        f"-> {suite_dir}/ "
        f"(executor {kind}, {workers} {'worker' if workers == 1 else 'workers'})"
    )
    for cell in cells:
        print(f"  {cell.id}: {_budget_text(cell.config.budget)}")


def _budget_text(b: Budget) -> str:
    """'pretrain 10, env_steps 20, wall 3600 s, memory no limit': a limit left unset (None)
    reads as what it means, not as 'None'."""
    steps = [
        ("pretrain", b.pretrain_steps),
        ("env_steps", b.env_steps),
        ("grad_steps", b.grad_steps),
    ]
    parts = [f"{name} {n}" for name, n in steps if n is not None]
    parts.append("wall no limit" if b.wall_seconds is None else f"wall {b.wall_seconds:g} s")
    parts.append("memory no limit" if b.memory_mb is None else f"memory {b.memory_mb} MB")
    return ", ".join(parts)


def _cells_to_run(
    suite: Suite,
    selected: set[str],
    suite_dir: Path,
    retry_failed: bool,
    grace_seconds: float,
    retry_exceeded: bool = False,
) -> tuple[list[Job], int]:
    """Each cell's folder and config written; the jobs of the selected ones not finished (nor
    failed, nor over budget, unless retried) and not held by another process; and how many
    were skipped. A retried budget_exceeded cell continues from its last checkpoint under the
    same budget: for a cell cut by a fault since fixed (the heap's creep under memory_mb,
    harness/train/heap.py)."""
    todo, skipped = [], 0
    for cell in suite.cells:
        d = suite_dir / cell.id
        d.mkdir(parents=True, exist_ok=True)
        if not (d / store.CONFIG).exists():
            store.write_config(d, cell.config)
        if cell.id not in selected:
            continue  # planned (its folder and config), run by another --cells share
        previous = store.read_status(d)
        status = previous.get("status", "pending")
        if status == "budget_exceeded" and retry_exceeded:
            status = "interrupted"
            store.write_status(
                d,
                status=status,
                stop_reason=f"retried after budget_exceeded ({previous.get('stop_reason')})",
            )
        if status in store.FINISHED or (status == "failed" and not retry_failed):
            skipped += 1
            continue
        holder = _wait_for_release(d, grace_seconds + 5)
        if holder:  # a hand-run `harness train`, most likely
            print(
                f"harness: skipping {cell.id}: {holder}; rerun `harness run` once it has stopped",
                file=sys.stderr,
            )
            continue
        if status == "pending":
            store.write_status(d, status="pending")
        b = cell.config.budget
        todo.append(Job(str(d), b.wall_seconds, b.memory_mb))
    if skipped:
        print(
            f"harness: {cells_text(skipped)} already finished or failed "
            f"(see `harness status {suite_dir}`; --retry-failed reruns failed ones, "
            "--retry-exceeded continues those over budget)",
            file=sys.stderr,
        )
    return todo, skipped


def _execute(executor, todo: list[Job], view: ProgressView, workers: int) -> bool:
    """Run the jobs; each settles its status as it ends. A signal (`_stop_on_signals`) stops
    the executor: cells checkpoint and a later `harness run` continues them.
    So does a full disk (True): a cell started on it would only fail, so none is."""
    disk_full = threading.Event()

    def on_disk_full(cell_dir: str) -> None:
        if not disk_full.is_set():
            print(
                f"harness: no space left on device ({Path(cell_dir).name}); starting no more "
                "cells: free space and rerun `harness run`, every cell resumes from its last "
                "checkpoint",
                file=sys.stderr,
            )
        disk_full.set()
        executor.stop.set()

    def on_start(job: Job) -> bool:
        try:
            # The last run's reason, exit and process no longer apply; the cell writes its own
            # pid. Until it does, the runner's pid says whether anyone will (`harness status`).
            store.write_status(
                job.cell_dir,
                status="running",
                stop_reason=None,
                exit_code=None,
                run_seconds=None,
                pid=None,
                runner_pid=os.getpid(),
                host=socket.gethostname(),
            )
        except OSError as err:  # the cell itself will fail on it; the other cells go on
            print(
                f"harness: {job.cell_dir}: cannot write its status ({err.strerror})",
                file=sys.stderr,
            )
            if err.errno == errno.ENOSPC:
                on_disk_full(job.cell_dir)
                return False  # never started: its status stays what it was (pending)
        view.start(Path(job.cell_dir).name)
        return True

    def on_done(job: Job, result) -> None:
        reason = None
        try:
            settled = settle_status(result, job.memory_mb)
            status = settled["status"]
            if status == "failed" and settled.get("error"):  # the reason's one line
                reason = str(settled["error"]).splitlines()[0][:300]
            if settled.get("stop_reason") == store.NO_SPACE:  # the cell's own word for it
                on_disk_full(job.cell_dir)
        except OSError as err:
            status = f"unrecorded ({err.strerror}{f': {err.filename}' if err.filename else ''})"
            if err.errno == errno.ENOSPC:
                on_disk_full(job.cell_dir)
        except HarnessError as err:  # a status file damaged from outside
            status = f"unrecorded ({err})"
        view.done(Path(job.cell_dir).name, status, reason)

    executor.map(todo, on_start, on_done, lambda: view.tick(workers))
    return disk_full.is_set()
