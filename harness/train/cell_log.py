"""A cell's log: its metric rows (metrics.csv, flushed at every row, and the recording), its
status (status.json and the progress line, progress.py), and the divergence check on every
row of update metrics."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from harness import store
from harness.env.tasks import ROBOSUITE_TASKS
from harness.train.cell_config import ResolvedConfig
from harness.train.evaluation import EvalEpisode
from harness.train.heap import release_freed_memory
from harness.train.metrics import MetricsWriter
from harness.train.progress import PartTimes, Reporter
from harness.train.resume import Counters


class CellLog:
    """Rows, status and the divergence check of the cell in `run_dir`."""

    def __init__(
        self,
        cfg: ResolvedConfig,
        run_dir: Path,
        pretrain_steps: int,
        times: PartTimes,
        elapsed: Callable[[], float],
    ):
        """pretrain_steps: those the progress line counts (0 for a cell without demos);
        `times` and `elapsed` go into every status."""
        self.metrics = MetricsWriter(run_dir / store.METRICS)
        self.recorder = None
        if cfg.record:
            from harness.train.recording import CellRecorder

            self.recorder = CellRecorder(run_dir, cfg.algorithm, cfg.dataset)
        self.reporter = Reporter(
            run_dir,
            pretrain_steps,
            cfg.budget.env_steps,
            has_success=cfg.task.name in ROBOSUITE_TASKS,
        )
        self.q_bound = cfg.q_bound
        self.times, self.elapsed = times, elapsed

    def status(self, status: str, counters: Counters, **extra) -> None:
        self.reporter.status(status, counters, self.elapsed(), self.times, **extra)

    def write_row(self, phase: str, row: dict[str, float], counters: Counters) -> None:
        """One row of metrics at the counters' steps, flushed, and the status after it."""
        c = counters
        self.metrics.log(phase, c.grad_step, c.env_step, c.episode, row)
        self.metrics.flush()
        if self.recorder:
            self.recorder.log(phase, c.grad_step, c.env_step, row)
        self.status("running", counters, phase=phase)

    def write_update(
        self, phase: str, metrics: dict[str, torch.Tensor], counters: Counters
    ) -> str | None:
        """Write an update's metrics (the learner's diagnostics among them); return why the
        cell diverged, if it did."""
        names = list(metrics)
        values = torch.stack([metrics[n].float() for n in names]).cpu().tolist()  # one host sync
        row = dict(zip(names, values))
        self.write_row(phase, row, counters)
        release_freed_memory()  # else glibc keeps freed tensors' pages (harness/train/heap.py)
        return divergence(row, self.q_bound)

    def write_evaluation(
        self, row: dict[str, float], episodes: list[EvalEpisode], counters: Counters
    ) -> None:
        self.write_row("eval", row, counters)
        if self.recorder:
            self.recorder.trajectories(
                counters.grad_step,
                counters.env_step,
                [e.path for e in episodes],
                [e.held for e in episodes],
            )
        self.status("running", counters, phase="eval", last_eval=row)

    def after_resume(self) -> None:
        """The recording rebuilt from the metrics.csv a checkpoint covers."""
        if self.recorder:
            self.recorder.rebuild_from(self.metrics.path)

    def close(self) -> None:
        self.metrics.close()
        if self.recorder:
            self.recorder.close()


def divergence(row: dict[str, float], q_bound: float) -> str | None:
    """Why a row of update metrics says the cell diverged: a value that is not finite, or a Q
    metric beyond q_bound; None when it did not."""
    bad = [n for n, v in row.items() if not np.isfinite(v)]
    if bad:
        return f"{bad[0]} is {row[bad[0]]}"
    q = {n: v for n, v in row.items() if n.startswith("q") and abs(v) > q_bound}
    if q:
        n = next(iter(q))
        return f"{n} = {q[n]:.4g}, beyond q_bound {q_bound:g}"
    return None
