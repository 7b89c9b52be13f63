"""What a running cell tells the outside: a progress line on stdout (train.log under the runner)
at most every PROGRESS_SECONDS, and its status.json (what `harness status` and the runner read)."""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from harness import store

# a progress line at most this often
PROGRESS_SECONDS = float(os.environ.get("HARNESS_PROGRESS_SECONDS", "30"))


@dataclass
class PartTimes:
    """Where this process' wall time went, in seconds (since its start: a resumed cell counts
    afresh), as status.json's `time_s`; `make bench` divides them by the counts below. The parts
    of an online env step are timed apart; pretraining as a whole."""

    policy: float = 0.0
    """agent.act on the training episode's observation (random actions before start_steps)."""
    env: float = 0.0
    """task.step: physics, controller and the observation."""
    buffer: float = 0.0
    """ReplayBuffer.add."""
    sample: float = 0.0
    """ReplayBuffer.sample for the online updates."""
    update: float = 0.0
    """The online updates themselves (forward, backward, optimisers, target nets, metrics)."""
    log: float = 0.0
    """Writing the online updates' metric rows (diagnostics included) and status.json."""
    eval: float = 0.0
    """Test episodes, all of them (their env steps, policy and Q evaluations)."""
    checkpoint: float = 0.0
    """Writing checkpoints."""
    pretrain: float = 0.0
    """The pretraining updates, whole (sampling, updates, logs, periodic checkpoints)."""
    env_steps: int = 0
    """Online env steps timed."""
    eval_steps: int = 0
    """Env steps of the test episodes timed."""
    updates: int = 0
    """Online updates timed."""

    def status(self) -> dict:
        return {k: round(v, 3) if isinstance(v, float) else v for k, v in asdict(self).items()}


class Reporter:
    """Writes status.json on every call and, at most every PROGRESS_SECONDS, one plain line."""

    def __init__(
        self, run_dir: Path, pretrain_steps: int, env_steps: int | None, has_success: bool = True
    ):
        """pretrain_steps 0: an online-only cell (no pretraining fragment in the line);
        has_success False: a task without a success notion (a Gymnasium env: return only)."""
        self.dir, self.pretrain_steps, self.env_steps = run_dir, pretrain_steps, env_steps
        self.has_success = has_success
        self._last: tuple[float, int, bool | None] = (time.monotonic(), 0, None)
        self._last_eval: tuple[float, float] | None = None

    def status(self, status: str, counters, elapsed: float, times: PartTimes, **extra) -> None:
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
            time_env_s=round(times.policy + times.env + times.buffer, 3),
            time_learner_s=round(times.pretrain + times.sample + times.update + times.log, 3),
            time_s=times.status(),
            **extra,
        )

    def _line(self, phase: str | None, c, elapsed: float) -> None:
        now = time.monotonic()
        steps = c.env_step if c.pretrain_done else c.grad_step
        last_t, last_steps, last_phase = self._last
        if last_phase != c.pretrain_done:  # a start, a resume or the switch to online
            self._last = (now, steps, c.pretrain_done)
            return
        if now - last_t < PROGRESS_SECONDS:
            return
        unit = "env steps/s" if c.pretrain_done else "grad steps/s"
        ev = self._last_eval
        last = "-" if ev is None else f"return {ev[0]:.2f}"
        if ev is not None and self.has_success:
            last += f", success {ev[1]:.0%}"
        env = f"env {c.env_step}/{self.env_steps or '-'}"
        if self.pretrain_steps and not c.pretrain_done:
            steps_text = f"grad {c.grad_step}/{self.pretrain_steps} pretraining | {env}"
        else:
            steps_text = f"{env} | grad {c.grad_step}"
        rate = (steps - last_steps) / max(now - last_t, 1e-9)
        print(
            f"[{phase or 'start'}] {steps_text} | episode {c.episode} | {rate:.0f} {unit} | "
            f"last eval: {last} | {elapsed:.0f} s",
            flush=True,
        )
        self._last = (now, steps, c.pretrain_done)
