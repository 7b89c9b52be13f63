"""Read a suite's run store (harness/store.py describes the layout): the only input of reports."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

from harness import store
from harness.errors import HarnessError
from reports.variants import dataset_labels, series_label, variant_labels


@dataclass(frozen=True)
class SuiteRun:
    dir: Path
    manifest: dict
    # one row per cell: cell, algorithm, variant, label, dataset, seed, status, ...
    cells: pd.DataFrame
    # tidy: cell, algorithm, variant, label, dataset, seed, status, phase, grad_step, env_step,
    # episode, metric, value
    metrics: pd.DataFrame


# what every aggregate keeps apart (reports/variants.py)
GROUP = ["algorithm", "variant", "dataset"]


DATA_FACTS = ("demos", "samples", "success_rate", "mean_length", "sha256")


def _dataset_facts(cell_dir: Path) -> dict:
    """data_<fact> from the cell's dataset.json (harness/data/datasets.py dataset_facts); absent
    before the cell started, for online-only cells and for run folders older than the file."""
    try:
        facts = json.loads((cell_dir / store.DATASET).read_text())
    except (OSError, ValueError):
        return {}
    return {f"data_{k}": facts.get(k) for k in DATA_FACTS} if isinstance(facts, dict) else {}


def read_suite_run(suite_dir: str | Path) -> SuiteRun:
    suite_dir = Path(suite_dir)
    if not (suite_dir / store.MANIFEST).is_file():
        raise HarnessError(
            f"{suite_dir}: not a run store (no {store.MANIFEST}); "
            "give RUNS/<suite> as written by `harness run`"
        )
    manifest = json.loads((suite_dir / store.MANIFEST).read_text())
    order = manifest.get("cell_order") or list(manifest.get("cells", {}))
    configs = {}
    for cell in order:
        try:
            configs[cell] = yaml.safe_load((suite_dir / cell / store.CONFIG).read_text())
        except FileNotFoundError:
            configs[cell] = manifest["cells"][cell]["config"]
    datasets = dataset_labels(configs)
    variants = variant_labels(configs, datasets)
    cell_rows, frames = [], []
    for cell in order:
        d, config = suite_dir / cell, configs[cell]
        st = store.read_status(d)
        row = {
            "cell": cell,
            "algorithm": config["algorithm"],
            "variant": variants[cell],
            "label": series_label(config["algorithm"], variants[cell]),
            "dataset": datasets[cell],
            "seed": int(config["seed"]),
            "status": st.get("status", "pending"),
            "stop_reason": st.get("stop_reason"),
            "env_step": st.get("env_step", 0),
            "grad_step": st.get("grad_step", 0),
            "wall_seconds": st.get("wall_seconds"),
            "q_range": tuple(config["q_range"]) if config.get("q_range") else None,
            **_dataset_facts(d),
        }
        cell_rows.append(row)
        path = d / store.METRICS
        if path.is_file() and path.stat().st_size > 0:
            m = pd.read_csv(
                path,
                dtype={
                    "phase": str,
                    "metric": str,
                    "grad_step": "int64",
                    "env_step": "int64",
                    "episode": "int64",
                    "value": "float64",
                },
            )
            m = m.assign(
                **{
                    k: row[k]
                    for k in ("cell", "algorithm", "variant", "label", "dataset", "seed", "status")
                }
            )
            frames.append(m)
    if not frames or sum(len(f) for f in frames) == 0:
        raise HarnessError(
            f"{suite_dir}: no metrics yet (no cell has logged anything); "
            "run `harness run` first, or wait"
        )
    cols = [
        "cell",
        "algorithm",
        "variant",
        "label",
        "dataset",
        "seed",
        "status",
        "phase",
        "grad_step",
        "env_step",
        "episode",
        "metric",
        "value",
    ]
    metrics = pd.concat(frames, ignore_index=True)[cols]
    return SuiteRun(suite_dir, manifest, pd.DataFrame(cell_rows), metrics)
