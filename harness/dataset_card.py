"""The dataset card: a demonstration file's figures beside those of the public robomimic file it
stands for, row by row, so a reader sees how close a generated stand-in is.

The public figures come from robomimic's dataset documentation (`docs/datasets/
robomimic_v0.1.md`), the paper (Mandlekar et al., CoRL 2021, Table 1: low-dim success %, best
checkpoint, 3 seeds), `generate_paper_configs.py` at v0.1.0 and the notebook
`examples/notebooks/datasets.ipynb` at v0.3.0 (lift-ph's per-demo lengths). Where a figure was
never published it reads "not published". The card takes the facts a cell records
(`dataset.json`, harness/data/datasets.py `dataset_facts`), so `harness demos card` and every
report's Datasets section print the same rows.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

# Filter keys of the public files (`mask/`): ph and mg carry the split and percentage keys,
# mh also the operator tiers, their pairs and each operator.
_SPLIT_KEYS = tuple(
    k
    for base in ("", "20_percent", "50_percent")
    for k in ((base, f"{base}_train", f"{base}_valid") if base else ("train", "valid"))
)
_MH_KEYS = (
    *("better", "okay", "worse", "worse_okay", "worse_better", "okay_better"),
    *(f"{t}_operator_{i}" for t in ("better", "okay", "worse") for i in (1, 2)),
)


@dataclass(frozen=True)
class PublicDataset:
    """What robomimic published of one of its low-dim files."""

    demos: int
    sources: str
    bc: float  # Table 1, BC, low-dim, success %
    others: dict[str, float] = field(default_factory=dict)  # Table 1's other learners
    samples: int | None = None
    mean_length: float | None = None
    length_sd: float | None = None
    length_min: int | None = None
    length_max: int | None = None
    success_rate: float | None = None
    tiers: str | None = None
    filter_keys: tuple[str, ...] | None = None
    horizon: int = 400  # robomimic's rollout horizon for its figures


PUBLIC: dict[str, PublicDataset] = {
    "lift-ph": PublicDataset(
        200,
        "1 proficient operator",
        100.0,
        {"BC-RNN": 100.0, "BCQ": 100.0, "CQL": 92.7},
        samples=9_666,
        mean_length=48.3,
        length_sd=6.1,
        length_min=36,
        length_max=64,
        success_rate=1.0,
        filter_keys=_SPLIT_KEYS,
    ),
    "lift-mh": PublicDataset(
        300,
        "6 operators x 50 demos (2 better, 2 okay, 2 worse)",
        100.0,
        {"BC-RNN": 100.0, "BCQ": 100.0, "CQL": 56.7},
        samples=31_127,
        success_rate=1.0,
        tiers="lower quality takes longer: better < okay < worse",
        filter_keys=_SPLIT_KEYS + _MH_KEYS,
        horizon=500,
    ),
    "lift-mg": PublicDataset(
        1_500,
        "5 SAC checkpoints x 300 rollouts of 150 steps, failures kept",
        65.3,
        {"BC-RNN": 70.7, "BCQ": 91.3, "CQL": 64.0},
        samples=225_000,
    ),
    "can-ph": PublicDataset(
        200,
        "1 proficient operator",
        95.3,
        {"BC-RNN": 100.0, "BCQ": 88.7, "CQL": 38.0},
        success_rate=1.0,
        filter_keys=_SPLIT_KEYS,
    ),
    "can-mh": PublicDataset(
        300,
        "6 operators x 50 demos (2 better, 2 okay, 2 worse)",
        86.0,
        {"BC-RNN": 100.0, "BCQ": 62.7, "CQL": 22.0},
        success_rate=1.0,
        tiers="lower quality takes longer: better < okay < worse",
        filter_keys=_SPLIT_KEYS + _MH_KEYS,
        horizon=500,
    ),
    "can-mg": PublicDataset(
        3_900,
        "13 SAC checkpoints x 300 rollouts of 150 steps, failures kept",
        64.7,
        {"BC-RNN": 68.7, "BCQ": 75.3, "CQL": 1.3},
        samples=585_000,
    ),
}

UNPUBLISHED = "not published"


def _num(x, fmt: str = ",") -> str:
    return UNPUBLISHED if x is None else format(x, fmt)


def _lengths(mean, sd, lo, hi) -> str:
    if mean is None:
        return UNPUBLISHED
    spread = f" (sd {sd:.1f})" if sd is not None else ""
    span = f", {lo}-{hi}" if lo is not None else ""
    return f"mean {mean:.1f}{spread}{span}"


def _public_lengths(p: PublicDataset) -> str:
    if p.mean_length is None and p.samples is not None:  # its mean, not its spread, is known
        return f"mean {p.samples / p.demos:.1f} (samples / demos; spread not published)"
    return _lengths(p.mean_length, p.length_sd, p.length_min, p.length_max)


def _tiers(tiers: dict | None) -> str:
    if not tiers:
        return "one source"
    return "; ".join(
        f"{t}: {v['demos']} demos, mean length {v['mean_length']:.1f}, "
        f"success {v['success_rate']:.0%}"
        for t, v in tiers.items()
    )


def _keys(have: list[str] | None, want: tuple[str, ...] | None) -> tuple[str, str]:
    mine = f"{len(have)}: {', '.join(have)}" if have else "none"
    if want is None:
        return mine, UNPUBLISHED
    missing = [k for k in want if k not in (have or [])]
    if not missing:
        return mine, f"{len(want)}, all of them in this file"
    return mine, f"{len(want)}: {', '.join(want)} (this file lacks {', '.join(missing)})"


def card_rows(
    facts: dict,
    public: PublicDataset | None,
    bc: dict | None = None,
    replay: dict | None = None,
    with_bc: bool = True,
) -> list[tuple[str, str, str]]:
    """(row, this file, the public file) for each figure; the public column is empty where the
    file stands for no public file. `bc`: a measured BC success (keys success, seeds, source);
    `replay`: an action-replay result (keys recorded_success, replay_success, engine);
    `with_bc` False leaves the BC row out (a report, which reads only the run store)."""
    p = public
    ours_keys, public_keys = _keys(facts.get("filter_keys"), p.filter_keys if p else None)
    rows = [
        ("demos", f"{facts['demos']:,}", f"{p.demos:,}" if p else ""),
        ("samples", f"{facts['samples']:,}", _num(p.samples) if p else ""),
        (
            "lengths",
            _lengths(
                facts["mean_length"],
                facts.get("length_sd"),
                facts.get("length_min"),
                facts.get("length_max"),
            ),
            _public_lengths(p) if p else "",
        ),
        (
            "success rate",
            f"{facts['success_rate']:.1%}",
            (UNPUBLISHED if p.success_rate is None else f"{p.success_rate:.0%}") if p else "",
        ),
        (
            "sources",
            _tiers(facts.get("tiers")),
            (p.sources + (f"; {p.tiers}" if p.tiers else "")) if p else "",
        ),
        ("filter keys", ours_keys, public_keys if p else ""),
    ]
    if bc is not None:
        seeds = f"{bc['seeds']} seed{'s' if bc['seeds'] != 1 else ''}"
        ours_bc = f"{bc['success']:.1%} ({seeds}; {bc['source']})"
    else:
        ours_bc = "not measured"
    public_bc = ""
    if p:
        others = ", ".join(f"{k} {v:.1f}" for k, v in p.others.items())
        public_bc = f"{p.bc:.1f}% (robomimic Table 1, horizon {p.horizon}; {others})"
    if with_bc:
        rows.append(("BC success", ours_bc, public_bc))
    if replay is not None:
        done = replay["recorded_success"]
        share = replay["replay_success"] / done if done else float("nan")
        rows.append(
            (
                "action replay",
                f"{replay['replay_success']} of {done} successful demos succeed again "
                f"({share:.0%}, {replay['engine']} step)",
                "",
            )
        )
    return rows


def render(title: str, rows: list[tuple[str, str, str]], with_public: bool) -> str:
    """The card as text: a row a line, the public figure under ours where there is one."""
    width = max(len(r[0]) for r in rows)
    lines = [title]
    for name, ours, theirs in rows:
        lines.append(f"  {name:<{width}}  {ours}")
        if with_public and theirs:
            lines.append(f"  {'':<{width}}  public: {theirs}")
    return "\n".join(lines)


def measured_bc(path: Path, dataset: str, generator_version: int | None) -> dict | None:
    """The BC success the fidelity suite measured for a generated dataset of this version
    (results/dataset-fidelity/bc.json, written from its report), or None."""
    try:
        table = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    entry = table.get(dataset) if isinstance(table, dict) else None
    if not isinstance(entry, dict) or entry.get("generator_version") != generator_version:
        return None
    return entry
