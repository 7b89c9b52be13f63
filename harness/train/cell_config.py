"""A cell's config: the frozen TrainConfig a config YAML loads into, its resolution (every
setting made explicit: the learner's in full, the task from the dataset, the reward's Q range,
the step engine that will run) and its reading back from a run folder, where the resolved config
is the run's only input (harness/train/training.py runs it)."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from algorithms.registry import LEARNERS, learner_keys
from harness import store
from harness.config import from_mapping, nearest, read_yaml, to_mapping
from harness.env.tasks import (
    ResolvedTaskConfig,
    TaskConfig,
    as_resolved,
    resolve_task,
    reward_range,
    task_name_for_env,
)
from harness.errors import HarnessError
from harness.train.budgets import Budget
from harness.value_range import default_q_bound, q_interval

SPINUP_START_STEPS, SPINUP_UPDATE_AFTER = 10_000, 1_000  # Spinning Up's TD3 defaults
EVAL_SEED_OFFSET = 1_000_003  # evaluation episodes start from their own fixed stream
MAX_THREADS = 4096  # beyond any machine's cores; torch overflows far above it


@dataclass(frozen=True)
class TrainConfig:
    """Everything one cell needs; the resolved copy in the run folder is its only input."""

    algorithm: str = "ubtd3"
    """Learner: td3, btd3, ubtd3, td3bc (presets of algorithms/td3.py), bc (bc.py), sac, rlpd
    (sac.py), cql, calql (calql.py) or ibrl (ibrl.py); algorithms/registry.py lists them."""
    dataset: str | None = "lift-mh"
    """Generated dataset name (lift-ph, lift-mh, lift-mg, can-ph, can-mh, can-mg) or a path to a
    robomimic HDF5 file; the task's robosuite env comes from it. None = online only."""
    dataset_demos: int | None = None
    """Size of a generated dataset (None = the public dataset's size)."""
    dataset_seed: int = 0
    """Seed of a generated dataset."""
    filter_key: str | None = None
    """Only the demos in the file's mask/<filter_key> (e.g. train)."""
    seed: int = 0
    """Seed for networks, exploration, replay sampling and the env."""
    task: TaskConfig = field(default_factory=TaskConfig)
    """The online task (name, obs keys, horizon, hold_steps)."""
    learner: dict[str, Any] = field(default_factory=dict)
    """Overrides on the learner's config (e.g. {k_state: 2.0} on TD3Config); resolved in full in
    the run folder."""
    budget: Budget = field(default_factory=Budget)
    """Pretraining length and the bounds that stop the cell."""
    eval_every: int | None = 5
    """Evaluate after every this many training episodes (the thesis' text: "after every 5th
    trial"). None = only by eval_every_steps."""
    eval_every_steps: int | None = None
    """Also evaluate every this many online env steps, mid-episode if need be (the thesis' code,
    Spinning Up's epoch: "1000 samples", which is 5 trials only while episodes run to the
    horizon). None = by episodes only."""
    pretrain_eval_every: int | None = None
    """Also evaluate every this many pretraining gradient steps (robomimic's protocol: every 50
    epochs of 100 steps, the best checkpoint's success reported). None = once, at its end."""
    eval_episodes: int = 5
    """Deterministic test episodes per evaluation (the thesis: 5)."""
    eval_fresh_starts: bool = False
    """False: every evaluation replays the same eval_episodes start states (a paired comparison
    across checkpoints). True: each evaluation draws new ones from one continuing stream, as
    Spinning Up's test env (on which the thesis' code is built) does."""
    start_steps: int | None = None
    """Online env steps taken with uniform random actions before the policy acts (Spinning Up's
    start_steps). None = 0 for a cell with demonstrations (it goes online with its pretrained
    policy, as the thesis does) and Spinning Up's 10000 for an online-only cell; resolved."""
    update_after: int | None = None
    """No gradient steps before this many online env steps (Spinning Up's update_after). None =
    0 with demonstrations, Spinning Up's 1000 online only; resolved."""
    updates_per_step: float | None = None
    """Gradient steps per online env step; a fraction u spreads floor(n u) steps over n env
    steps (IBRL's 5 every 2nd step is 2.5). None = what the learner's config declares in its own
    updates_per_step (RLPD 20, IBRL 2.5), else 1; resolved."""
    update_every: int = 1
    """Spinning Up's update_every: the gradient steps due over every this many online env steps
    run together after the last of them (the same number in all, the policy fixed within the
    block). 1 = after every env step (what every run so far used); Spinning Up's TD3, on which
    the thesis' code is built, defaults to 50. A block keeps the learner's and the simulator's
    memory warm: measured in `make bench` (test_cell_cost.py)."""
    log_every: int = 100
    """Log batch and random-pair metrics every this many gradient steps."""
    pretrain_checkpoint_every: int = 5_000
    """Checkpoint every this many pretraining gradient steps."""
    checkpoint_every: int = 10
    """Checkpoint every this many online episodes (and on SIGTERM/SIGINT)."""
    replay_capacity: int = 1_000_000
    """Online transitions kept (a ring after the demonstrations, which are never dropped)."""
    q_range: tuple[float, float] | None = None
    """The interval every true Q lies in (harness/value_range.py): None = from the task's reward
    range and the learner's gamma ([0, 1] on lift and can: 0/1 reward, terminal on success);
    resolved, and left None where the task's reward range is unknown or the learner's critic
    learns a soft value (a learner config whose `soft_value` is True: SAC's entropy backup)."""
    q_bound: float | None = None
    """|Q| above this on a logged batch ends the cell as `diverged` (NaN/inf always do). None =
    100 x the largest |Q| in q_range (100 on lift and can), 1e4 without a q_range; resolved."""
    device: str = "cpu"
    """cpu or cuda."""
    threads: int = 1
    """torch intra-op threads (a second seed on the second core is usually the better use)."""
    record: bool = True
    """Write a Rerun recording (recording.rrd) beside the metrics."""

    def __post_init__(self) -> None:
        if self.algorithm not in LEARNERS:
            raise ValueError(
                f"algorithm '{self.algorithm}' is not one of {', '.join(LEARNERS)}"
                f"{nearest(self.algorithm, LEARNERS)}"
            )
        self._check_counts()
        self._check_schedule()
        self._check_ranges()
        check_device(self.device)

    def _check_counts(self) -> None:
        """Counts that must be at least 1."""
        for name in (
            "eval_episodes",
            "log_every",
            "checkpoint_every",
            "pretrain_checkpoint_every",
            "replay_capacity",
            "threads",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.threads > MAX_THREADS:
            raise ValueError(f"threads must be <= {MAX_THREADS}, got {self.threads:,}")

    def _check_schedule(self) -> None:
        """The online schedule: updates, evaluations, warm-up."""
        if self.updates_per_step is not None and self.updates_per_step < 0:
            raise ValueError(f"updates_per_step must be >= 0, got {self.updates_per_step}")
        if self.update_every < 1:
            raise ValueError(f"update_every must be >= 1, got {self.update_every}")
        if self.eval_every is None and self.eval_every_steps is None:
            raise ValueError("give eval_every (episodes) or eval_every_steps (env steps), or both")
        for name in ("eval_every", "eval_every_steps", "pretrain_eval_every"):
            if getattr(self, name) is not None and getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1 (or null), got {getattr(self, name)}")
        for name in ("start_steps", "update_after"):
            if getattr(self, name) is not None and getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    def _check_ranges(self) -> None:
        """Seeds, the dataset's size and the Q settings."""
        for name, top in (("seed", 2**32 - EVAL_SEED_OFFSET), ("dataset_seed", 2**32)):
            if not 0 <= getattr(self, name) < top:  # numpy's seeds; evaluation adds its offset
                raise ValueError(f"{name} must be in [0, {top}), got {getattr(self, name)}")
        if self.dataset_demos is not None and self.dataset_demos < 1:
            raise ValueError(
                f"dataset_demos must be >= 1 (or null for the full size), got {self.dataset_demos}"
            )
        if self.q_bound is not None and self.q_bound <= 0:
            raise ValueError(f"q_bound must be > 0, got {self.q_bound}")
        if self.q_range is not None and (
            len(self.q_range) != 2 or self.q_range[0] >= self.q_range[1]
        ):
            raise ValueError(
                f"q_range must be [low, high] with low < high, got {list(self.q_range)}"
            )

    def learner_config(self, where: str = "config") -> Any:
        spec = LEARNERS[self.algorithm]
        base = to_mapping(spec.config(**spec.preset))
        return from_mapping(spec.config, {**base, **self.learner}, where=f"{where}.learner")


@dataclass(frozen=True)
class ResolvedConfig(TrainConfig):
    """A TrainConfig after resolve(), or read back from a run folder: the settings resolution
    always fills are no longer optional, so the loop reads them as they are."""

    start_steps: int = field(kw_only=True)
    """Resolved start_steps: 0 with demonstrations, Spinning Up's 10000 online only."""
    update_after: int = field(kw_only=True)
    """Resolved update_after: 0 with demonstrations, Spinning Up's 1000 online only."""
    updates_per_step: float = field(kw_only=True)
    """Resolved updates_per_step: the cell's, else its learner's, else 1."""
    q_bound: float = field(kw_only=True)
    """Resolved q_bound: the cell's, else 100 x the largest |Q| in q_range, else 1e4."""
    task: ResolvedTaskConfig = field(default_factory=ResolvedTaskConfig)
    """Resolved task: its obs keys listed, its step engine the one that runs."""


def check_device(device: str) -> None:
    """cpu, cuda or cuda:N; a missing GPU is found before any run folder is made (see train)."""
    if not re.fullmatch(r"cpu|cuda(:\d+)?", device):
        raise ValueError(f"device must be cpu, cuda or cuda:N, got '{device}'")


def load_config(path: str | Path) -> TrainConfig:
    return _config_from(read_yaml(path), str(path))


def _config_from(data: Any, where: str) -> TrainConfig:
    cfg = from_mapping(TrainConfig, data, where=where)
    cfg.learner_config(where=where)  # unknown learner keys fail here, before anything runs
    return cfg


def resolve_dataset_path(cfg: TrainConfig) -> Path | None:
    if cfg.dataset is None:
        return None
    from harness.data.demos import resolve_dataset

    return resolve_dataset(cfg.dataset, cfg.dataset_demos, cfg.dataset_seed)


def resolve(cfg: TrainConfig) -> ResolvedConfig:
    """The fully explicit config: learner settings in full, task name from the dataset (read
    from a file's env_args, or known for a generated name, so nothing is generated here), and
    the step engine that will really run (`robosuite` where the fast step does not cover the
    env's controller)."""
    task = cfg.task
    env_args = None
    if cfg.dataset is not None:
        from harness.data.demos import dataset_env_args

        env_args = dataset_env_args(cfg.dataset)
        named = task_name_for_env(env_args["env_name"])
        if task.name not in (named, TaskConfig.name):  # the default follows the dataset
            raise HarnessError(
                f"task.name is '{task.name}' but dataset '{cfg.dataset}' was recorded on "
                f"{env_args['env_name']} ('{named}'); set task.name: {named} or leave it out"
            )
        task = replace(task, name=named)
    lc = cfg.learner_config()
    q_range = cfg.q_range
    soft = getattr(lc, "soft_value", False)  # a soft value's range is not the return's
    fills = hasattr(lc, "for_task")  # a learner setting that follows the task's reward
    reads = fills and getattr(lc, "needs_task_reward", True)
    rewards = reward_range(task) if reads or (q_range is None and not soft) else None
    if q_range is None and not soft and rewards is not None:
        q_range = q_interval(*rewards[:2], lc.gamma, terminal_on_reward=rewards[2])
    if fills:
        try:
            lc = lc.for_task(rewards)
        except ValueError as err:
            raise HarnessError(f"learner.{err}") from None
    q_bound = cfg.q_bound if cfg.q_bound is not None else default_q_bound(q_range)
    updates_per_step = resolve_updates_per_step(cfg, lc)
    if hasattr(lc, "updates_per_step"):  # the resolved learner says what the loop runs
        lc = replace(lc, updates_per_step=updates_per_step)
    online_only = cfg.dataset is None
    start_steps = (
        cfg.start_steps
        if cfg.start_steps is not None
        else (SPINUP_START_STEPS if online_only else 0)
    )
    update_after = (
        cfg.update_after
        if cfg.update_after is not None
        else (SPINUP_UPDATE_AFTER if online_only else 0)
    )
    return _resolved_config(
        cfg,
        start_steps=start_steps,
        update_after=update_after,
        updates_per_step=updates_per_step,
        q_bound=q_bound,
        task=resolve_task(task, env_args),
        learner=to_mapping(lc),
        q_range=q_range,
    )


_FILLED = ("start_steps", "update_after", "updates_per_step", "q_bound")  # always, by resolve


def _resolved_config(
    cfg: TrainConfig,
    *,
    start_steps: int,
    update_after: int,
    updates_per_step: float,
    q_bound: float,
    **changes: Any,
) -> ResolvedConfig:
    """cfg as a ResolvedConfig with the four settings resolution fills, and other changes."""
    settings = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(TrainConfig)}
    kept = {k: v for k, v in settings.items() if k not in _FILLED}
    merged = {**kept, **changes}
    if not isinstance(merged["task"], ResolvedTaskConfig):  # read back: the engine it ran
        merged["task"] = as_resolved(merged["task"])
    return ResolvedConfig(
        **merged,
        start_steps=start_steps,
        update_after=update_after,
        updates_per_step=updates_per_step,
        q_bound=q_bound,
    )


def resolve_updates_per_step(cfg: TrainConfig, lc: Any) -> float:
    """The cell's own updates_per_step, else its learner's ask (RLPD's utd_ratio), else 1."""
    asked = getattr(lc, "updates_per_step", None)
    if cfg.updates_per_step is None:
        return 1 if asked is None else asked
    if "updates_per_step" in cfg.learner and asked is not None and asked != cfg.updates_per_step:
        raise HarnessError(
            f"updates_per_step is {cfg.updates_per_step:g} for the cell but "
            f"{asked:g} in learner: set one of them"
        )
    return cfg.updates_per_step


def upgrade_config(cfg: TrainConfig, raw: dict, version: int, where: str) -> ResolvedConfig:
    """A stored config in today's layout (store.py's schema versions). Version 1 holds every
    setting resolution fills. Version 0, a run folder written before a setting existed, ran as
    the code did then: robosuite's own step, no warm-up, the critics in the task's reward units
    (reward_units; its preset's binary_reward_units then change nothing: a calql cell started
    before 065633d, an rlpd one before 031bb6d), one update per env step and the default
    q_bound where the file has none. Its resume keeps that, rather than taking today's
    defaults."""
    if version >= 1:
        missing = [k for k in _FILLED if getattr(cfg, k) is None]
        if missing:
            raise HarnessError(
                f"{where}: {missing[0]} is missing or null, which a schema {version} config "
                "always holds (a damaged file); restore it"
            )
        return _resolved_config(cfg, **{k: getattr(cfg, k) for k in _FILLED})
    if "engine" not in (raw.get("task") or {}):
        cfg = replace(cfg, task=replace(cfg.task, engine="robosuite"))
    learner = raw.get("learner") or {}
    keys = learner_keys()[cfg.algorithm]
    if "reward_units" in keys and "reward_units" not in learner:
        cfg = replace(cfg, learner={**cfg.learner, "reward_units": (1.0, 0.0)})  # the task's own
    if "binary_reward_units" in keys and "binary_reward_units" not in learner:
        preset = to_mapping(cfg.learner_config())["binary_reward_units"]
        cfg = replace(cfg, learner={**cfg.learner, "binary_reward_units": preset})
    return _resolved_config(
        cfg,
        start_steps=raw.get("start_steps") or 0,
        update_after=raw.get("update_after") or 0,
        updates_per_step=1 if cfg.updates_per_step is None else cfg.updates_per_step,
        q_bound=default_q_bound(cfg.q_range) if cfg.q_bound is None else cfg.q_bound,
    )


def read_run_config(config_path: str | None, run_dir: Path) -> ResolvedConfig:
    """The resolved config: read back (a resume) or resolved from CONFIG (a new run; nothing is
    written yet, so a bad config, device or dataset leaves no half-made run folder)."""
    stored = run_dir / store.CONFIG
    if stored.exists():
        version = store.config_schema(run_dir)
        raw = read_yaml(stored)
        if not isinstance(raw, dict) or not raw:  # from_mapping would read empty as the defaults
            raise HarnessError(f"{stored}: empty or not a mapping of settings (a damaged file)")
        cfg = upgrade_config(_config_from(raw, str(stored)), raw, version, str(stored))
        if config_path is not None and to_mapping(_resolved(config_path)) != to_mapping(cfg):
            raise HarnessError(
                f"{run_dir} holds a run of a different config; "
                "give a new --out, or omit CONFIG to resume it"
            )
        return cfg
    if config_path is None:
        raise HarnessError(
            f"{run_dir}: no run there to resume (no {store.CONFIG}); give a CONFIG to start one"
        )
    return _resolved(config_path)


def stored_mapping(run_dir: Path) -> dict:
    """A cell folder's stored config as today's code reads it, as a mapping: a key added since
    it was written takes the value that reproduces how it ran (read_run_config), so a new
    setting alone does not make a stored cell differ from its suite's (the runner's check of a
    changed suite, `harness run --from`'s of a published cell)."""
    return to_mapping(read_run_config(None, run_dir))


def _resolved(config_path: str) -> ResolvedConfig:
    """CONFIG loaded and resolved; a resolve error names the file."""
    cfg = load_config(config_path)
    try:
        return resolve(cfg)
    except HarnessError as err:  # a setting that conflicts with the dataset or task: name the file
        raise HarnessError(
            str(err) if str(err).startswith(str(config_path)) else f"{config_path}: {err}"
        ) from None
