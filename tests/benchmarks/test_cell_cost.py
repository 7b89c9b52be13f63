"""What a thesis-protocol cell pays per training env step, part by part, beside a baseline
commit (`make bench`; never part of `make test`).

A cell here is `harness train` of BTD3 with the thesis' protocol: horizon 200, success held 20
steps, 5 fresh test episodes after every 5th training episode, the thesis' observation set,
1,000 pretraining updates on 10 generated demos, then STEPS online env steps with one update
each, one thread. Its cost per training env step is (wall(STEPS) - wall(1)) / (STEPS - 1): the
same cell run to 1 online step pays start-up, pretraining and the first evaluation, so the
difference is the online phase alone, test episodes included. Both trees run in subprocesses;
in each round the 1-step cells of both run side by side, then the cells alone one after the
other, then the baseline's and the current cell side by side, one per core (what each cell of
a 2-worker suite pays, both on the same machine state: this shared machine's speed drifts by
tens of percent within minutes, so per-round ratios are what to read). The parts (env,
policy, buffer, sampling, update, logging, evaluation, checkpoints) come from the current
tree's status.json `time_s`.

    BENCH_BASELINE  the commit to compare with (default 0d72e86, main before issue #26)
    BENCH_STEPS     online env steps per cell (default 3000)
    BENCH_ROUNDS    alternating rounds alone (default 3)
    BENCH_CURRENT   YAML lines added to the current tree's cell only, e.g. "update_every: 50"
                    (Spinning Up's block schedule; a key the baseline may not know)
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import pytest
from test_speed import report

pytestmark = pytest.mark.benchmark
ROOT = Path(__file__).resolve().parents[2]
BASELINE = os.environ.get("BENCH_BASELINE", "0d72e86")
STEPS = int(os.environ.get("BENCH_STEPS", "3000"))
ROUNDS = int(os.environ.get("BENCH_ROUNDS", "3"))
CURRENT = os.environ.get("BENCH_CURRENT", "")
PARTS = ("env", "policy", "buffer", "sample", "update", "log", "eval", "checkpoint")


def gemm_floor_ms(obs_dim: int, act_dim: int, hidden=(256, 256), batch: int = 100) -> float:
    """A TD3 update's matrix multiplies at this core's own GEMM rate (torch.mm, one thread, a
    100x256 by 256x256 product): the learner's floor. Multiply-adds per sample: A for the
    actor, C for one critic; the critic step runs pi'(s') (A), both target and both online
    critics (4C) and their backward (~2x the online forward, 4C); the actor step, every 2nd
    update, runs pi (A), Q1 (C), Q1's input gradient (C) and pi's backward (2A)."""
    import time

    import torch

    torch.set_num_threads(1)
    a, b = torch.randn(100, 256), torch.randn(256, 256)
    for _ in range(50):
        torch.mm(a, b)
    t0 = time.perf_counter()
    for _ in range(2000):
        torch.mm(a, b)
    rate = 2 * 100 * 256 * 256 * 2000 / (time.perf_counter() - t0)  # FLOP/s
    sizes = lambda first, last: [first, *hidden, last]  # noqa: E731
    macs = lambda dims: sum(x * y for x, y in zip(dims, dims[1:]))  # noqa: E731
    actor, critic = macs(sizes(obs_dim, act_dim)), macs(sizes(obs_dim + act_dim, 1))
    per_sample = (actor + 8 * critic) + (3 * actor + 2 * critic) / 2
    return 2 * batch * per_sample / rate * 1000


def _config(dataset: str, steps: int, extra: str = "") -> str:
    return (
        f"algorithm: btd3\ndataset: {dataset}\ndataset_demos: 10\n"
        "task: {horizon: 200, hold_steps: 20, obs_keys: thesis}\n"
        f"budget: {{pretrain_steps: 1000, env_steps: {steps}}}\n"
        "eval_every: 5\neval_episodes: 5\neval_fresh_starts: true\n"
        "log_every: 200\ncheckpoint_every: 50\nrecord: false\nthreads: 1\n" + extra
    )


def _start(
    tree: Path, out: Path, dataset: str, steps: int, cache: Path, extra: str
) -> subprocess.Popen:
    out.parent.mkdir(parents=True, exist_ok=True)
    cfg = out.parent / f"{out.name}.yaml"
    cfg.write_text(_config(dataset, steps, extra))
    env = {**os.environ, "PYTHONPATH": str(tree), "HARNESS_CACHE": str(cache)}
    env["OMP_NUM_THREADS"] = "1"
    return subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "train", "--out", str(out), str(cfg)],
        cwd=tree,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(proc: subprocess.Popen, out: Path) -> dict:
    _, err = proc.communicate()
    assert proc.returncode == 0, err[-2000:]
    return json.loads((out / "status.json").read_text())


def _online_ms(cell: dict, one_step: dict) -> float:
    """ms per online env step: a STEPS cell's wall time less that of the same cell to 1 step."""
    return (cell["wall_seconds"] - one_step["wall_seconds"]) * 1000 / (STEPS - 1)


@pytest.fixture(scope="module")
def trees(tmp_path_factory):
    base = tmp_path_factory.mktemp("baseline") / "tree"
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base), BASELINE],
        check=True,
        capture_output=True,
    )
    yield {"baseline": base, "current": ROOT}
    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)])


@pytest.mark.parametrize("dataset", ["lift-mg", "can-mg"])
def test_thesis_cell_cost_vs_baseline(benchmark, tmp_path, trees, dataset):
    caches = {k: tmp_path / f"cache-{k}" for k in trees}  # generator versions may differ

    def cells(name: str, steps: int, keys) -> dict[str, dict]:
        """The cells of the trees in `keys` at once (one per core); their status.json."""
        outs = {k: tmp_path / k / name for k in keys}
        extra = {"baseline": "", "current": CURRENT.strip() + "\n" if CURRENT else ""}
        procs = {
            k: _start(trees[k], out, dataset, steps, caches[k], extra[k]) for k, out in outs.items()
        }
        return {k: _finish(proc, outs[k]) for k, proc in procs.items()}

    for k in trees:  # datasets and numba caches first
        cells("warm", 1, [k])
    alone: dict[str, list[float]] = {k: [] for k in trees}
    pair: dict[str, list[float]] = {k: [] for k in trees}
    parts: list[dict] = []
    for r in range(ROUNDS):
        start = cells(f"one{r}", 1, trees)  # start-up, pretraining, the first evaluation
        for k in trees:
            st = cells(f"alone{r}", STEPS, [k])[k]
            alone[k].append(_online_ms(st, start[k]))
            if k == "current":
                parts.append(st["time_s"])
        for k, st in cells(f"pair{r}", STEPS, trees).items():
            pair[k].append(_online_ms(st, start[k]))
    benchmark.pedantic(lambda: None, rounds=1)
    ratio = lambda d: [b / c for b, c in zip(d["baseline"], d["current"])]  # noqa: E731
    med = statistics.median
    per_part = {p: med([t[p] * 1000 / t["env_steps"] for t in parts]) for p in PARTS}
    evals = med([t["eval_steps"] / t["env_steps"] for t in parts])
    update_ms = med([t["update"] * 1000 / max(t["updates"], 1) for t in parts])
    from harness.env.tasks import TaskConfig, make_task

    task = make_task(TaskConfig(name=dataset.split("-")[0], obs_keys="thesis"))
    floor = gemm_floor_ms(task.obs_dim, task.act_dim)
    task.close()
    fmt = lambda xs: " ".join(f"{x:.2f}" for x in xs)  # noqa: E731
    report(
        f"thesis-protocol BTD3 cell on {dataset}: {STEPS} online env steps after 1000 "
        f"pretraining updates, ms per training env step, {ROUNDS} rounds (medians; per-round "
        f"ratios in brackets){'; current cell with ' + CURRENT if CURRENT else ''}",
        [
            f"alone         baseline {BASELINE} {med(alone['baseline']):.2f}   current "
            f"{med(alone['current']):.2f}   {med(ratio(alone)):.2f}x fewer ms "
            f"[{fmt(ratio(alone))}] (target >= 1.5x)",
            f"side by side  baseline {med(pair['baseline']):.2f}   current "
            f"{med(pair['current']):.2f}   {med(ratio(pair)):.2f}x [{fmt(ratio(pair))}]",
            "current alone, part by part (ms per training env step): "
            + ", ".join(f"{p} {v:.2f}" for p, v in per_part.items()),
            f"  ({evals:.2f} test-episode steps per training step, the first evaluation's "
            f"included; parts sum to {sum(per_part.values()):.2f})",
            f"one update {update_ms:.2f} ms; its matrix multiplies at this core's GEMM rate "
            f"{floor:.2f} ms (the learner floor; {update_ms / floor:.1f}x)",
        ],
    )
