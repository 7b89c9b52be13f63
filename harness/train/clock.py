"""A cell's wall clock and stop signals: the seconds it has run (start-up and earlier runs of the
cell included, so the cell's wall budget and the runner's outside limit count the same time),
whether its wall budget is spent, and the SIGTERM/SIGINT it caught."""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Iterator

STARTED_ENV = "HARNESS_CELL_STARTED"  # the runner's time.time() when it started this process


def startup_seconds() -> float:
    """Seconds since the runner started this process (imports, dataset, env build)."""
    try:
        return max(0.0, time.time() - float(os.environ[STARTED_ENV]))
    except (KeyError, ValueError):
        return 0.0


class CellClock:
    """The cell's elapsed wall seconds against its `wall_seconds` budget (None: no bound), and
    the name of the stop signal caught while `catching_signals` is on (None: none yet)."""

    def __init__(self, wall_seconds: float | None):
        self.wall_seconds = wall_seconds
        self.stop_signal: str | None = None
        self._t0 = time.monotonic() - startup_seconds()
        self._before = 0.0  # wall seconds of the cell's earlier runs (from its checkpoint)

    def resume_from(self, elapsed: float) -> None:
        self._before = float(elapsed)

    def elapsed(self) -> float:
        return self._before + time.monotonic() - self._t0

    def wall_exceeded(self) -> bool:
        return self.wall_seconds is not None and self.elapsed() >= self.wall_seconds

    def must_stop(self) -> bool:
        """A stop signal came, or the wall budget is spent."""
        return self.stop_signal is not None or self.wall_exceeded()

    @contextlib.contextmanager
    def catching_signals(self) -> Iterator[None]:
        """SIGTERM and SIGINT set stop_signal (the loop acts at its next safe point); the
        previous handlers come back afterwards."""

        def on_signal(signum, _frame) -> None:
            self.stop_signal = signal.Signals(signum).name

        old = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            yield
        finally:
            for s, h in old.items():
                signal.signal(s, h)
