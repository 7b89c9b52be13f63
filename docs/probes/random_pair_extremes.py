"""C2's size (issue 48): BTD3's random-pair Q extremes after pretraining, over more pairs than the
diagnostics' 1,000 and under three readings of Algorithm 3's "normalized demonstration data".

    .venv/bin/python docs/probes/random_pair_extremes.py OUT [--norms zscore,minmax,none]

Pretrains `suites/probe-random-pairs-lift-mh.yaml`'s cells (C4's seed-0 pretraining: BTD3, UBTD3)
into OUT/NORM/CELL once per normalisation (a folder with a checkpoint is kept), then prints each
critic's Q over n = 1k to 1M pairs drawn uniformly from the K-scaled demonstration box:
- zscore: the harness' own (the demos' mean and std), as every cell runs;
- minmax: the box's centre and half-range, so the box is [-1, 1] in every dimension;
- none: raw observations.
The two other readings patch the demonstrations' statistics in this process only; the learner,
its box (kept in the space the critic sees) and every other setting are the cells'.
"""

import argparse
from pathlib import Path

import numpy as np
import torch

from algorithms.registry import LEARNERS
from algorithms.td3 import sample_box
from harness import store
from harness.checkpoint import load_checkpoint
from harness.data.datasets import Demonstrations
from harness.run.suites import load_suite
from harness.train.cell_config import read_run_config
from harness.train.training import train

SUITE = Path(__file__).resolve().parents[2] / "suites" / "probe-random-pairs-lift-mh.yaml"
PAIRS = (1_000, 10_000, 100_000, 1_000_000)
KS = (1.0, 1.5, 2.0)


def _minmax(demos: Demonstrations) -> tuple[np.ndarray, np.ndarray]:
    low, high = demos.box[0], demos.box[1]
    half = (high - low) / 2
    centre = ((high + low) / 2).astype(np.float32)
    return centre, np.where(half < 1e-6, 1.0, half).astype(np.float32)


def _none(demos: Demonstrations) -> tuple[np.ndarray, np.ndarray]:
    d = demos.transitions.obs.shape[1]
    return np.zeros(d, np.float32), np.ones(d, np.float32)


STATISTICS = {"zscore": None, "minmax": _minmax, "none": _none}


def pretrain(cell_dir: Path, config, norm: str) -> None:
    if (cell_dir / "checkpoint.pt").exists():
        return
    original = Demonstrations.obs_mean, Demonstrations.obs_std
    stats = STATISTICS[norm]
    if stats is not None:
        Demonstrations.obs_mean = property(lambda self: stats(self)[0])
        Demonstrations.obs_std = property(lambda self: stats(self)[1])
    try:
        cell_dir.mkdir(parents=True, exist_ok=True)
        store.write_config(cell_dir, config)
        print(f"{cell_dir}: {train(cell_dir)}", flush=True)
    finally:
        Demonstrations.obs_mean, Demonstrations.obs_std = original


@torch.no_grad()
def extremes(cell_dir: Path) -> None:
    cfg = read_run_config(None, cell_dir)
    state = load_checkpoint(cell_dir / "checkpoint.pt")["agent"]
    mean, std = state["obs_mean"].numpy(), state["obs_std"].numpy()
    box = tuple(x.numpy() for x in state["box"])
    agent = LEARNERS[cfg.algorithm].make(
        cfg.learner_config(), mean.shape[0], box[2].shape[0], mean, std, box, seed=0, device="cpu"
    )
    agent.load_state_dict(state)
    gen = torch.Generator().manual_seed(123)
    print(
        f"{cell_dir} ({state['updates']} updates): critic 1's Q on n random pairs, min / mean / max"
    )
    for k in KS:
        row = []
        for n in PAIRS:
            s, a = sample_box(*agent.box_obs, k, n, gen), sample_box(*agent.box_act, k, n, gen)
            q = agent.critic(s, a)[0]
            row.append(f"n={n:,}: {q.min():.2f} / {q.mean():.2f} / {q.max():.2f}")
        print(f"  K={k:g}  " + "  ".join(row))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--norms", default="zscore,minmax,none")
    args = ap.parse_args()
    norms = args.norms.split(",")
    unknown = [n for n in norms if n not in STATISTICS]
    if unknown:
        raise SystemExit(f"--norms: {unknown[0]!r} is not one of {', '.join(STATISTICS)}")
    cells = load_suite(SUITE).cells
    for norm in norms:
        for cell in cells:
            pretrain(args.out / norm / cell.id, cell.config, norm)
    for norm in norms:
        print(f"== {norm}")
        for cell in cells:
            extremes(args.out / norm / cell.id)


if __name__ == "__main__":
    main()
