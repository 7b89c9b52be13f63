"""Read a suite's run store (harness/store.py describes the layout): the only input of reports."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml

from harness import store
from harness.errors import HarnessError
from harness.store import METRIC_COLUMNS, PHASES
from reports.variants import dataset_labels, series_label, shared_learner_keys, variant_labels


@dataclass(frozen=True)
class SuiteRun:
    dir: Path
    manifest: dict
    # one row per cell: cell, algorithm, variant, label, dataset, seed, status, ...
    cells: pd.DataFrame
    # tidy: cell, algorithm, variant, label, dataset, seed, status, phase, grad_step, env_step,
    # episode, metric, value
    metrics: pd.DataFrame
    # cell -> its resolved config as stored (cell_configs), read once for every reader
    configs: dict[str, dict]
    # learner keys the suite set on every cell alike: said once, in no label (reports/variants.py)
    shared_learner: dict = field(default_factory=dict)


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
    if not isinstance(facts, dict):
        return {}
    return {**{f"data_{k}": facts.get(k) for k in DATA_FACTS}, "data_card": facts}


_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_INT = r"\d+"


def read_metrics(path: Path) -> pd.DataFrame:
    """A cell's metrics.csv, every row checked: a row that does not parse (a NUL, a cut or
    garbled line) is a HarnessError naming the file and line. A last line without its newline
    is a row being written (or cut by a kill) and is left out, as a resume would cut it."""
    raw = path.read_bytes()
    if b"\x00" in raw:
        line = raw.count(b"\n", 0, raw.index(b"\x00")) + 1
        raise HarnessError(
            f"{path}: line {line} holds NUL bytes (a damaged file); the report reads no further"
        )
    text = raw.decode("utf-8", errors="replace")
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    header = ",".join(METRIC_COLUMNS)
    if not text.startswith(header + "\n"):
        raise HarnessError(f"{path}: line 1 is not the header {header}")
    try:
        m = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False)
    except pd.errors.ParserError:  # too many fields, an unclosed quote: find the first such line
        lines = text.splitlines()
        bad = next(
            (i for i, ln in enumerate(lines[1:], start=2) if ln.count(",") != 5 or '"' in ln),
            len(lines),
        )
        raise HarnessError(
            f"{path}: line {bad} is not a metrics row ({lines[bad - 1][:120]!r})"
        ) from None
    ok = (
        m["phase"].isin(PHASES)
        & m["metric"].str.fullmatch(_NAME)
        & m[["grad_step", "env_step", "episode"]].apply(lambda c: c.str.fullmatch(_INT)).all(axis=1)
    )
    value = pd.to_numeric(m["value"], errors="coerce")  # repr floats, nan, inf, -inf
    ok &= value.notna() | m["value"].eq("nan")
    if not ok.all():
        first = int((~ok).to_numpy().argmax())
        raise HarnessError(
            f"{path}: line {first + 2} is not a metrics row ({','.join(m.iloc[first])!r})"
        )
    return m.assign(
        grad_step=m["grad_step"].astype("int64"),
        env_step=m["env_step"].astype("int64"),
        episode=m["episode"].astype("int64"),
        value=value.astype("float64"),
    )


def cell_configs(suite_dir: Path, manifest: dict, order: list[str]) -> dict[str, dict]:
    """cell -> its resolved config: the cell's config.yaml, the manifest's copy before the cell
    has started."""
    configs = {}
    for cell in order:
        path = suite_dir / cell / store.CONFIG
        try:
            config = yaml.safe_load(path.read_bytes())
        except FileNotFoundError:
            config, path = manifest["cells"][cell].get("config"), suite_dir / store.MANIFEST
        except yaml.YAMLError:  # a reader error too: bytes that are not UTF-8
            config = None
        whole = (
            isinstance(config, dict)
            and isinstance(config.get("algorithm"), str)
            and isinstance(config.get("seed"), int)
        )
        if not whole and path.name == store.MANIFEST:
            raise HarnessError(
                f"{path}: cell {cell}'s config is damaged; delete {store.MANIFEST} and rerun "
                "`harness run SUITE.yaml` to write it again (the cells' folders are kept)"
            )
        if not whole:
            raise HarnessError(
                f"{path}: cell {cell}'s config is damaged (a mapping with its algorithm and seed "
                f"expected); delete {store.CONFIG} and rerun `harness run`, which writes the "
                "suite's copy again (until then a report reads the manifest's)"
            )
        configs[cell] = config
    return configs


def read_suite_run(suite_dir: str | Path) -> SuiteRun:
    suite_dir = Path(suite_dir)
    if not (suite_dir / store.MANIFEST).is_file():
        raise HarnessError(
            f"{suite_dir}: not a run store (no {store.MANIFEST}); "
            "give RUNS/<suite> as written by `harness run`"
        )
    manifest = store.read_manifest(suite_dir)
    order = manifest.get("cell_order") or list(manifest.get("cells", {}))
    configs = cell_configs(suite_dir, manifest, order)
    datasets = dataset_labels(configs)
    learner_set = {c: manifest["cells"].get(c, {}).get("learner_set") or {} for c in order}
    variants = variant_labels(configs, datasets, learner_set)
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
            m = read_metrics(path)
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
    shared = shared_learner_keys(learner_set)
    return SuiteRun(suite_dir, manifest, pd.DataFrame(cell_rows), metrics, configs, shared)
