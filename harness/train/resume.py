"""What a cell's checkpoint holds and how a run resumes from it: the counters, the keys a file
must have to be a cell's checkpoint, saving, and restoring from the newest usable file.

A checkpoint holds everything needed to continue exactly: networks, optimisers, replay buffer,
normaliser, counters and every RNG, with the length of metrics.csv it covers.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import torch

from algorithms.agent import Agent
from harness import store
from harness.checkpoint import load_checkpoint, previous_path, save_checkpoint
from harness.data.replay import ReplayBuffer
from harness.env.tasks import Task
from harness.errors import HarnessError
from harness.train.metrics import MetricsWriter

CHECKPOINT_KEYS = (
    "counters",
    "agent",
    "buffer",
    "task_rng",
    "eval_task_rng",
    "torch_rng",
    "metrics_offset",
)
"""What save_cell writes; a file without them is not a cell's checkpoint."""


@dataclass
class Counters:
    """Where a cell stands; checkpointed, so a resume continues from exactly here."""

    grad_step: int = 0
    env_step: int = 0
    episode: int = 0
    evaluations: int = 0
    pretrain_done: bool = False
    elapsed: float = 0.0  # wall seconds of all earlier runs of the cell


@dataclass(frozen=True)
class CellParts:
    """The live objects of a cell that a checkpoint saves and restores."""

    agent: Agent
    buffer: ReplayBuffer
    task: Task
    eval_task: Task
    metrics: MetricsWriter


@dataclass(frozen=True)
class Resumed:
    """What a restored checkpoint hands back to the loop."""

    counters: Counters
    task_rng: dict
    """The training env's RNG, set after the first episode's seeded reset (resume_task)."""


def save_cell(path: Path, parts: CellParts, counters: Counters) -> None:
    state = {  # CHECKPOINT_KEYS and the layout's version
        store.SCHEMA_KEY: store.CHECKPOINT_SCHEMA,
        "counters": dataclasses.asdict(counters),
        "agent": parts.agent.state_dict(),
        "buffer": parts.buffer.state_dict(),
        "task_rng": parts.task.rng_state(),
        "eval_task_rng": parts.eval_task.rng_state(),
        "torch_rng": torch.get_rng_state(),
        "metrics_offset": parts.metrics.offset(),
    }
    save_checkpoint(path, state)


def newest_usable(path: Path, metrics: MetricsWriter) -> dict | None:
    """The newest checkpoint whose digest holds and that metrics.csv still covers with whole
    rows: `path`, else the one before it (checkpoint.prev.pt), else None; each step back is one
    line in train.log, never a silent resume."""
    for p in (path, previous_path(path)):
        if p.exists() and not p.is_file():  # every later checkpoint would fail on it
            raise HarnessError(f"{p}: not a file where a checkpoint belongs; move it away")
    for p in (path, previous_path(path)):
        if not p.exists():
            continue
        try:
            candidate = load_checkpoint(p)
            if not set(CHECKPOINT_KEYS) <= set(candidate):
                raise HarnessError(f"{p}: not a checkpoint of a cell (another torch file)")
            candidate = upgrade_checkpoint(p, candidate)
            metrics.check_covers(int(candidate["metrics_offset"]))
        except HarnessError as err:
            print(f"harness: {err}; going back to an earlier checkpoint", flush=True)
            continue
        if p != path:
            print(f"harness: resuming from {p.name}", flush=True)
        return candidate
    if path.exists() or previous_path(path).exists():
        print("harness: no usable checkpoint; the cell starts over", flush=True)
    return None


def upgrade_checkpoint(path: Path, state: dict) -> dict:
    """A cell's checkpoint in today's layout (store.py's schema versions). Version 0 (no
    `schema`): the counters may lack `evaluations` (0: the fresh-starts stream not begun) and
    the buffer its `mc_return` column (zeros: no learner then read it)."""
    version = state.get(store.SCHEMA_KEY, 0)
    if type(version) is not int:
        raise HarnessError(f"{path}: not a checkpoint of a cell (its schema is {version!r})")
    store.check_schema(path, version, store.CHECKPOINT_SCHEMA)
    if version == 0:
        buffer = state["buffer"]
        if "mc_return" not in buffer:
            buffer = {**buffer, "mc_return": torch.zeros(len(buffer["rew"]), dtype=torch.float32)}
        counters = {"evaluations": 0, **state["counters"]}
        state = {**state, "counters": counters, "buffer": buffer}
    return {**state, store.SCHEMA_KEY: store.CHECKPOINT_SCHEMA}


def resume_cell(path: Path, parts: CellParts, fresh_eval_seed: int | None) -> Resumed | None:
    """Restore the cell's parts from the newest usable checkpoint; None (metrics.csv emptied of
    rows a run killed before its first checkpoint wrote) where there is none. `fresh_eval_seed`:
    the seed of the evaluation env's one stream under eval_fresh_starts, else None."""
    state = newest_usable(path, parts.metrics)
    if state is None:
        parts.metrics.restart()
        return None
    parts.agent.load_state_dict(state["agent"])
    parts.buffer.load_state_dict(state["buffer"])
    counters = Counters(**state["counters"])
    if fresh_eval_seed is not None and counters.evaluations > 0:
        resume_task(parts.eval_task, fresh_eval_seed, state["eval_task_rng"])
    torch.set_rng_state(state["torch_rng"])
    parts.metrics.truncate(int(state["metrics_offset"]))
    return Resumed(counters, state["task_rng"])


def resume_task(task: Task, seed: int, rng_state: dict) -> None:
    """Put a task where a checkpoint left its stream of episodes: a seeded reset first builds
    the model as the first run's seeded reset did (Lift's cube size is drawn then), then the
    checkpoint's RNG carries on. The caller resets once more for the next episode."""
    task.reset(seed=seed)
    task.set_rng_state(rng_state)
