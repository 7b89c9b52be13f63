"""What a running cell tells the outside: a progress line on stdout (train.log under the runner)
at most every PROGRESS_SECONDS, and its status.json (what `harness status` and the runner read)."""

from __future__ import annotations

import os
import time
from pathlib import Path

from harness import store

# a progress line at most this often
PROGRESS_SECONDS = float(os.environ.get("HARNESS_PROGRESS_SECONDS", "30"))


class Reporter:
    """Writes status.json on every call and, at most every PROGRESS_SECONDS, one plain line."""

    def __init__(self, run_dir: Path, pretrain_steps: int, env_steps: int | None):
        self.dir, self.pretrain_steps, self.env_steps = run_dir, pretrain_steps, env_steps
        self._last: tuple[float, int, bool | None] = (time.monotonic(), 0, None)
        self._last_eval: tuple[float, float] | None = None

    def status(
        self, status: str, counters, elapsed: float, t_env: float, t_learn: float, **extra
    ) -> None:
        if "last_eval" in extra:
            self._last_eval = (
                extra["last_eval"]["eval_return"],
                extra["last_eval"]["eval_success"],
            )
        self._line(extra.get("phase"), counters, elapsed)
        store.write_status(
            self.dir,
            status=status,
            grad_step=counters.grad_step,
            env_step=counters.env_step,
            episode=counters.episode,
            wall_seconds=round(elapsed, 3),
            time_env_s=round(t_env, 3),
            time_learner_s=round(t_learn, 3),
            **extra,
        )

    def _line(self, phase: str | None, c, elapsed: float) -> None:
        now = time.monotonic()
        steps = c.env_step if c.pretrain_done else c.grad_step
        last_t, last_steps, last_phase = self._last
        if (
            last_phase != c.pretrain_done
        ):  # a start, a resume or the switch to online: a new baseline
            self._last = (now, steps, c.pretrain_done)
            return
        if now - last_t < PROGRESS_SECONDS:
            return
        unit = "env steps/s" if c.pretrain_done else "grad steps/s"
        ev = self._last_eval
        line = (
            f"[{phase or 'start'}] grad {c.grad_step}/{self.pretrain_steps} pretraining | "
            f"env {c.env_step}/{self.env_steps or '-'} | episode {c.episode} | "
            f"{(steps - last_steps) / max(now - last_t, 1e-9):.0f} {unit} | last eval: "
            f"{'-' if ev is None else f'return {ev[0]:.2f}, success {ev[1]:.0%}'} | {elapsed:.0f} s"
        )
        print(line, flush=True)
        self._last = (now, steps, c.pretrain_done)
