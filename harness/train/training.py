"""One cell: pretrain on demonstrations, then train online, under a budget (`harness train`).

    load demos into the replay buffer -> pretrain_steps gradient steps (no env) -> evaluate
    -> episodes with exploration noise, updates_per_step updates per env step,
       evaluate every eval_every episodes -> stop at the first budget bound

`Trainer` reads top to bottom as build, pretraining, online, lifecycle; the rest is beside it:
the run folder is the contract (harness/store.py): the resolved config is written first and is
the run's only input; metrics are appended and flushed at every log interval (cell_log.py); a
checkpoint holds everything needed to continue exactly (resume.py); the wall clock and stop
signals are clock.py's, the evaluation call's bookkeeping evaluator.py's, the online update
schedule update_schedule.py's. Online checkpoints are taken at episode boundaries, so a SIGTERM
lets the current episode finish (at most `horizon` steps) before the cell checkpoints and exits.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import os
import socket
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import torch

from algorithms.agent import Agent, Box
from algorithms.registry import LEARNERS
from harness import store
from harness.config import read_yaml, to_mapping
from harness.data.datasets import Demonstrations, dataset_facts, load_demonstrations
from harness.data.replay import ReplayBuffer
from harness.env.controller_differences import controller_differences
from harness.env.tasks import make_task
from harness.errors import HarnessError
from harness.output_guard import CELL_FILES, RUN_OUTPUT, check_output, run_folder_ours
from harness.train.cell_config import (
    EVAL_SEED_OFFSET,
    ResolvedConfig,
    check_device,
    read_run_config,
    resolve_dataset_path,
)
from harness.train.cell_log import CellLog
from harness.train.clock import CellClock
from harness.train.evaluator import Evaluator
from harness.train.progress import PartTimes
from harness.train.resume import CellParts, Counters, resume_cell, resume_task, save_cell
from harness.train.update_schedule import block_updates

RANDOM_ACTION_SEED = 7_000_001  # start_steps' uniform actions: a stream of their own


class Trainer:
    """Runs one cell in `run_dir`; `run()` returns the final status."""

    # -- build ----------------------------------------------------------------------------------
    def __init__(self, cfg: ResolvedConfig, run_dir: Path, demos: Demonstrations | None):
        self.cfg = cfg
        torch.set_num_threads(cfg.threads)
        env_args = demos.env_args if demos is not None else None
        if env_args is not None:  # into train.log: what no error would show
            log_controller_differences(env_args, cfg.dataset)
        self.task = make_task(cfg.task, env_args, cfg.dataset)
        self.eval_task = make_task(cfg.task, env_args, cfg.dataset)
        self.agent = build_agent(cfg, self.task.obs_dim, self.task.act_dim, demos)
        self.buffer = build_buffer(cfg, self.task.obs_dim, self.task.act_dim, demos)
        if demos is not None:
            t = demos.transitions
            gamma = self.agent.gamma if self.agent.needs_mc_return else None  # mc_return
            self.buffer.load_demonstrations(  # once: the prefix is reloaded the same on resume
                t.obs, t.actions, t.rewards, t.next_obs, t.dones, demos.demo_lengths, gamma
            )
        self.box_from_replay = self.agent.box_from_replay or demos is None
        self.counters = Counters()
        self.times = PartTimes()
        self.clock = CellClock(cfg.budget.wall_seconds)  # the wall budget counts start-up too
        pretrain_steps = cfg.budget.pretrain_steps if demos is not None else 0
        self.log = CellLog(cfg, run_dir, pretrain_steps, self.times, self.clock.elapsed)
        self.evaluate = Evaluator(cfg, self.agent, self.eval_task, self.log, self.times, self.clock)
        self.parts = CellParts(self.agent, self.buffer, self.task, self.eval_task, self.log.metrics)
        self._pending_task_rng: dict | None = None  # the env RNG of a checkpoint being resumed
        self._ckpt_path = run_dir / store.CHECKPOINT

    # -- pretraining ----------------------------------------------------------------------------
    def _pretrain(self) -> tuple[str, str] | None:
        cfg, c, clock = self.cfg, self.counters, self.clock
        total = cfg.budget.pretrain_steps if self.buffer.size > 0 else 0
        if cfg.budget.grad_steps is not None:
            total = min(total, cfg.budget.grad_steps)
        t0 = time.perf_counter()
        while c.grad_step < total:
            if clock.stop_signal:
                self._checkpoint()
                return "interrupted", clock.stop_signal
            if clock.wall_exceeded():
                return "budget_exceeded", "wall_seconds"
            reason = self._update("pretrain")
            if reason:
                return "diverged", reason
            every = cfg.pretrain_eval_every
            due = every and c.grad_step % every == 0 and c.grad_step < total
            if due and self.evaluate(c) is None:  # cut short: the last checkpoint stands
                if clock.stop_signal:
                    return self._interrupt()
                return "budget_exceeded", "wall_seconds"
            if c.grad_step % cfg.pretrain_checkpoint_every == 0:
                self._checkpoint()
        self.times.pretrain += time.perf_counter() - t0
        c.pretrain_done = True
        self.evaluate(c)
        if clock.stop_signal:
            return self._interrupt()
        if not self.evaluate.cut:
            self._checkpoint()
        if cfg.budget.grad_steps is not None and c.grad_step >= cfg.budget.grad_steps:
            return "done", "grad_steps"
        return None

    def _update(self, phase: str) -> str | None:
        """One gradient step of the phase; a divergence reason, if its logged row shows one."""
        want_metrics = (self.counters.grad_step + 1) % self.cfg.log_every == 0
        agent, times = self.agent, self.times
        t0 = time.perf_counter()
        batch = self.buffer.sample(
            agent.batch_size,
            demo_fraction=agent.demo_fraction,
            with_mc_return=agent.needs_mc_return,
        )
        t1 = time.perf_counter()
        step = agent.pretrain_update if phase == "pretrain" else agent.update
        metrics = step(batch, want_metrics=want_metrics)
        self.counters.grad_step += 1
        t2 = time.perf_counter()
        if phase == "online":  # pretraining is timed as a whole
            times.sample += t1 - t0
            times.update += t2 - t1
            times.updates += 1
        if metrics is None:
            return None
        metrics = {**metrics, **agent.diagnostics()}
        reason = self.log.write_update(phase, metrics, self.counters)
        if phase == "online":
            times.log += time.perf_counter() - t2
        return reason

    # -- online ---------------------------------------------------------------------------------
    def _online(self) -> tuple[str, str]:
        """Spinning Up's loop: act, step, store, learn; at each episode's end log it, evaluate
        and checkpoint. Returns (status, reason) at the first budget bound, signal or divergence."""
        cfg, c, times = self.cfg, self.counters, self.times
        obs = self._first_observation()
        ep_return, ep_len, ep_t0 = 0.0, 0, time.perf_counter()
        while True:
            planned = cfg.budget.planned_stop(c.env_step, c.grad_step)
            if planned:
                return "done", planned
            if self.clock.wall_exceeded():
                return "budget_exceeded", "wall_seconds"
            # Act and step; `term` is success, the done of the TD target (a horizon cut is not).
            t0 = time.perf_counter()
            a = self._act(obs)
            t1 = time.perf_counter()
            next_obs, r, term, _trunc, info = self.task.step(a)
            t2 = time.perf_counter()
            self.buffer.add(obs, a, r, next_obs, float(term))
            times.policy += t1 - t0
            times.env += t2 - t1
            times.buffer += time.perf_counter() - t2
            times.env_steps += 1
            c.env_step += 1
            ep_return += r
            ep_len += 1
            # Learn: updates_per_step gradient steps per env step, once update_after steps are in.
            reason = self._learn()
            if reason:
                return "diverged", reason
            obs = next_obs
            if cfg.eval_every_steps and c.env_step % cfg.eval_every_steps == 0:
                self.evaluate(c)  # its own env: the training episode goes on where it was
            if not info["episode_over"]:
                continue
            # The episode is over (success held for hold_steps, or the horizon).
            self._end_episode(ep_return, ep_len, info, time.perf_counter() - ep_t0)
            if self.clock.stop_signal:
                return self._interrupt()
            if c.episode % cfg.checkpoint_every == 0 and not self.evaluate.cut:
                self._checkpoint()
            obs, _ = self.task.reset()
            ep_return, ep_len, ep_t0 = 0.0, 0, time.perf_counter()

    def _first_observation(self) -> np.ndarray:
        """The first online episode's start: the cell's seed, or where a checkpoint left the
        stream of episodes."""
        if self._pending_task_rng is not None and self.counters.episode > 0:
            resume_task(self.task, self.cfg.seed, self._pending_task_rng)
            return self.task.reset()[0]
        return self.task.reset(seed=self.cfg.seed)[0]

    def _act(self, obs: np.ndarray) -> np.ndarray:
        """Uniform random actions for the first start_steps env steps (a function of the step
        index, so a resume draws the same), then the noisy policy."""
        env_step = self.counters.env_step
        if env_step < self.cfg.start_steps:
            rng = np.random.default_rng([self.cfg.seed, RANDOM_ACTION_SEED, env_step])
            return rng.uniform(-1.0, 1.0, self.task.act_dim)
        return self.agent.act(obs, explore=True)

    def _learn(self) -> str | None:
        """The online gradient steps due at this env step; a divergence reason, if any."""
        after, every = self.cfg.update_after, self.cfg.update_every
        env_step = self.counters.env_step
        if not self.agent.learns_online or env_step <= after or env_step % every:
            return None
        for _ in range(block_updates(env_step, self.cfg.updates_per_step, every, after)):
            reason = self._update("online")
            if reason:
                return reason
        return None

    def _end_episode(self, ep_return: float, ep_len: int, info: dict, seconds: float) -> None:
        """Log the training episode, fill its rows' MC returns, refresh a replay box, evaluate
        every eval_every episodes."""
        self.counters.episode += 1
        if self.agent.needs_mc_return:
            # A truncated episode's tail counts 0, as in the Cal-QL authors' code; written before
            # the next checkpoint (always at an episode's end), so a resume has them.
            self.buffer.write_episode_mc_returns(ep_len, self.agent.gamma)
        row = {
            "train_return": ep_return,
            "train_success": float(info["success_steps"] >= self.cfg.task.hold_steps),
            "train_length": float(ep_len),
            "env_steps_per_s": ep_len / max(seconds, 1e-9),
        }
        self.log.write_row("online", row, self.counters)
        if self.box_from_replay:
            self.agent.set_box(*self.buffer.box())
        if self.cfg.eval_every and self.counters.episode % self.cfg.eval_every == 0:
            self.evaluate(self.counters)

    # -- lifecycle ------------------------------------------------------------------------------
    def run(self) -> str:
        try:
            with self.clock.catching_signals():
                resumed = self._restore()
                self.log.status(
                    "running",
                    self.counters,
                    phase="pretrain",
                    resumed=resumed,
                    stop_reason=None,
                    pid=os.getpid(),
                    host=socket.gethostname(),
                )
                result = None if self.counters.pretrain_done else self._pretrain()
                if result is None:
                    if self.box_from_replay and self.buffer.size > 0:
                        self.agent.set_box(*self.buffer.box())
                    result = self._online()
                status, reason = result
                if status != "interrupted":
                    self._checkpoint()  # the final state, for users who want the trained policy
                self.log.metrics.flush()
                self.log.status(status, self.counters, stop_reason=reason)
                return status
        finally:
            self.log.close()
            self.task.close()
            self.eval_task.close()

    def _restore(self) -> bool:
        """Continue from the newest usable checkpoint (resume.py), else start over."""
        fresh_eval_seed = self.cfg.seed + EVAL_SEED_OFFSET if self.cfg.eval_fresh_starts else None
        resumed = resume_cell(self._ckpt_path, self.parts, fresh_eval_seed)
        if resumed is None:
            return False
        self.counters, self._pending_task_rng = resumed.counters, resumed.task_rng
        self.log.after_resume()
        self.clock.resume_from(self.counters.elapsed)
        return True

    def _checkpoint(self) -> None:
        t0 = time.perf_counter()
        self.counters.elapsed = self.clock.elapsed()
        save_cell(self._ckpt_path, self.parts, self.counters)
        self.times.checkpoint += time.perf_counter() - t0

    def _interrupt(self) -> tuple[str, str]:
        """Stop on a signal with a checkpoint here, unless an evaluation was cut short: then the
        last checkpoint stands and the evaluation runs again on resume, so the resume is exact."""
        if not self.evaluate.cut:
            self._checkpoint()
        return "interrupted", str(self.clock.stop_signal)


def build_agent(
    cfg: ResolvedConfig, obs_dim: int, act_dim: int, demos: Demonstrations | None
) -> Agent:
    """The cell's learner, normalised by the demos' statistics and given their box (if any)."""
    mean: np.ndarray | None = None
    std: np.ndarray | None = None
    box: Box | None = None
    if demos is not None:
        t = demos.transitions
        if t.obs.shape[1] != obs_dim or t.actions.shape[1] != act_dim:
            raise HarnessError(
                f"{demos.path}: demos have obs/action dims "
                f"{t.obs.shape[1]}/{t.actions.shape[1]}, "
                f"the task gives {obs_dim}/{act_dim}: check task.obs_keys"
            )
        mean, std, box = demos.obs_mean, demos.obs_std, demos.box
    try:
        return LEARNERS[cfg.algorithm].make(
            cfg.learner_config(), obs_dim, act_dim, mean, std, box, seed=cfg.seed, device=cfg.device
        )
    except ValueError as err:  # a learner refusing its inputs (e.g. no box to draw pairs from)
        raise HarnessError(str(err)) from None


def build_buffer(
    cfg: ResolvedConfig, obs_dim: int, act_dim: int, demos: Demonstrations | None
) -> ReplayBuffer:
    """An empty replay buffer with rows for the demos and replay_capacity online rows."""
    n_demo = len(demos.transitions) if demos is not None else 0
    rows = n_demo + cfg.replay_capacity
    try:
        return ReplayBuffer(obs_dim, act_dim, rows, seed=cfg.seed, device=cfg.device)
    except (MemoryError, ValueError):  # numpy: "Unable to allocate", "dimension exceeded"
        gb = ReplayBuffer.nbytes(obs_dim, act_dim, rows) / 1e9
        raise HarnessError(
            f"replay_capacity: {cfg.replay_capacity:,} rows (with the {n_demo:,} demo rows, "
            f"{gb:,.3g} GB) cannot be allocated on this machine; lower replay_capacity"
        ) from None


def log_controller_differences(env_args: dict, dataset: str | None) -> None:
    """The dataset's controller settings where they differ from robosuite's default, a line
    each (stdout: the cell's train.log under `harness run`)."""
    lines = controller_differences(env_args)
    if lines:
        print(f"dataset {dataset}: controller settings unlike robosuite's default:", flush=True)
        for line in lines:
            print(f"  {line}", flush=True)


def train(run_dir: str | Path, config_path: str | None = None, device: str | None = None) -> str:
    """Run (or resume) the cell in `run_dir`, holding its lock; returns its final status."""
    cfg, resuming = cell_config(Path(run_dir), config_path, device)
    return run_cell(Path(run_dir), cfg, resuming)


def cell_config(
    run_dir: Path, config_path: str | None, device: str | None
) -> tuple[ResolvedConfig, bool]:
    """The cell's resolved config, read once per `harness train` (a resume reads the folder's
    back), with --device over it; and whether the folder held a run already."""
    resuming = (run_dir / store.CONFIG).exists()  # the config is the folder's, read back
    cfg = read_run_config(config_path, run_dir)
    if device is not None:
        try:
            check_device(device)
        except ValueError as err:
            raise HarnessError(f"--device: {err}") from None
        cfg = dataclasses.replace(cfg, device=device)
    if cfg.device.startswith("cuda") and not torch.cuda.is_available():
        raise HarnessError(
            f"device '{cfg.device}' asked for, but torch sees no CUDA GPU here; use --device cpu"
        )
    return cfg, resuming


def run_cell(run_dir: Path, cfg: ResolvedConfig, resuming: bool) -> str:
    """Load the demos, take the cell's lock, write its config (a new run) and run it."""
    source = resolve_dataset_path(cfg)
    demos = None
    if source is not None:
        from harness.data.obs_from_states import with_obs_keys

        # keys the file lacks: from its states
        demos_path = with_obs_keys(source, cfg.task.obs_keys, cfg.task.env_kwargs)
        demos = load_demonstrations(demos_path, cfg.task.obs_keys, cfg.filter_key)
    run_dir.mkdir(parents=True, exist_ok=True)
    with store.folder_lock(run_dir, store.CELL_LOCK, "another `harness train`"):
        if not (run_dir / store.CONFIG).exists():
            store.write_config(run_dir, cfg)
        elif not resuming and _stored_differs(run_dir, cfg):
            # another run began here between reading CONFIG and taking the lock
            raise HarnessError(
                f"{run_dir} holds a run of a different config; "
                "give a new --out, or omit CONFIG to resume it"
            )
        if demos is not None and source is not None and not (run_dir / store.DATASET).exists():
            store.write_json(run_dir / store.DATASET, dataset_facts(demos, source))
        previous = store.read_status(run_dir)
        if previous.get("status") in store.FINISHED:
            print(
                f"{run_dir}: already {previous['status']} ({previous.get('stop_reason')}); "
                "nothing to do"
            )
            return previous["status"]
        return Trainer(cfg, run_dir, demos).run()


def _stored_differs(run_dir: Path, cfg: ResolvedConfig) -> bool:
    """Whether the config another `harness train` wrote here since ours was read (by this code,
    so as it is) differs from ours, the device aside."""
    stored = read_yaml(run_dir / store.CONFIG)
    return not isinstance(stored, dict) or {**stored, "device": cfg.device} != to_mapping(cfg)


def _memory_limit(cfg: ResolvedConfig | None) -> str:
    """What a MemoryError met: the cell's memory_mb budget, else the machine's memory."""
    budget = cfg.budget.memory_mb if cfg is not None else None
    if budget is not None:
        return f"its memory_mb budget, {budget:,} MB"
    return "this machine's memory: lower learner.hidden, batch_size or replay_capacity"


def train_cli(args) -> int:
    run_dir = Path(args.out)
    check_output(run_dir, RUN_OUTPUT, getattr(args, "force", False))
    if run_dir.is_dir() and not run_folder_ours(run_dir):  # --force: what was there goes
        for name in CELL_FILES:
            (run_dir / name).unlink(missing_ok=True)
    cfg: ResolvedConfig | None = None
    try:
        cfg, resuming = cell_config(run_dir, args.config, args.device)
        status = run_cell(run_dir, cfg, resuming)
    except store.FolderInUse:
        raise  # another process owns the cell: its status is not ours to write
    except HarnessError as err:
        if (run_dir / store.CONFIG).exists():
            store.write_status(run_dir, status="failed", error=str(err))
        raise
    except Exception as err:
        if isinstance(err, OSError) and err.errno == errno.ENOSPC:
            # Not a failure of the cell: it stops at its last checkpoint and a rerun resumes it.
            with contextlib.suppress(OSError):
                store.write_status(run_dir, status="interrupted", stop_reason=store.NO_SPACE)
            print(
                "harness: no space left on device; the cell stops at its last checkpoint: "
                "free space and rerun to resume it",
                file=sys.stderr,
            )
            return 3
        # MemoryError, or torch's allocator failing under the memory_mb rlimit.
        if isinstance(err, MemoryError) or "can't allocate memory" in str(err):
            store.write_status(
                run_dir,
                status="budget_exceeded",
                stop_reason="memory_mb",
                error=f"{err.__class__.__name__}: {str(err)[:300]}",
            )
            print(f"harness: cell ran out of memory ({_memory_limit(cfg)})", file=sys.stderr)
            return 4
        if (run_dir / store.CONFIG).exists():  # else no run began: nothing to mark
            store.write_status(run_dir, status="failed", error=f"{err.__class__.__name__}: {err}")
        traceback.print_exc()
        return 1
    print(f"{run_dir}: {status}")
    return 3 if status == "interrupted" else 0
