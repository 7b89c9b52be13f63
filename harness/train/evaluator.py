"""The evaluation call's bookkeeping: which start states each test episode takes, cutting the
evaluation short when the cell must stop, its time in the part times, and its row logged.
The rollout itself is evaluation.py's."""

from __future__ import annotations

import time

from algorithms.agent import Agent
from harness.env.tasks import Task
from harness.train.cell_config import EVAL_SEED_OFFSET, ResolvedConfig
from harness.train.cell_log import CellLog
from harness.train.clock import CellClock
from harness.train.evaluation import eval_episode, evaluation_row
from harness.train.progress import PartTimes
from harness.train.resume import Counters


class Evaluator:
    """Runs the cell's evaluations on its own env; `cut` is True once one was cut short (the
    eval env has moved on: no checkpoint may follow, the last one stands)."""

    def __init__(
        self,
        cfg: ResolvedConfig,
        agent: Agent,
        eval_task: Task,
        log: CellLog,
        times: PartTimes,
        clock: CellClock,
    ):
        self.cfg, self.agent, self.eval_task = cfg, agent, eval_task
        self.log, self.times, self.clock = log, times, clock
        self.cut = False

    def __call__(self, counters: Counters) -> dict[str, float] | None:
        """The eval_episodes test episodes and their row; None, logging nothing, where a stop
        signal or the wall budget cuts them short (checked every few env steps)."""
        cfg, episodes, t0 = self.cfg, [], time.perf_counter()
        for i in range(cfg.eval_episodes):
            # Fixed starts: every evaluation reseeds. Fresh: the first seeds one stream, the rest
            # continue it.
            seeded = i == 0 and (not cfg.eval_fresh_starts or counters.evaluations == 0)
            seed = cfg.seed + EVAL_SEED_OFFSET if seeded else None
            episode = (
                None
                if self.clock.must_stop()
                else eval_episode(
                    self.agent, self.eval_task, cfg.task.hold_steps, seed, self.clock.must_stop
                )
            )
            if episode is None:
                self.cut = True
                return None
            episodes.append(episode)
        self.times.eval += time.perf_counter() - t0
        self.times.eval_steps += sum(len(e.rewards) for e in episodes)
        row = evaluation_row(episodes)
        counters.evaluations += 1
        self.log.write_evaluation(row, episodes, counters)
        return row
