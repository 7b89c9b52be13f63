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


DATA_FACTS = ("demos", "samples", "success_rate", "mean_length", "sha256", "arrays_sha256")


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


def published(manifest: dict) -> dict | None:
    """The manifest's `published` entry (where the cells came from, the cells left out) in a
    store `harness publish` wrote; None in a run store."""
    entry = manifest.get("published")
    return entry if isinstance(entry, dict) else None


def read_published_metrics(suite_dir: Path, order: list[str]) -> dict[str, pd.DataFrame]:
    """cell -> its rows of a published store's metrics.parquet, as read_metrics reads a cell's
    metrics.csv (the same columns, dtypes and order), for the cells in `order` that have rows."""
    m = store.read_published_table(suite_dir)
    out = {}
    for cell, rows in m.groupby("cell", sort=False):
        # strings as read_csv(dtype=str) gives them (object under pandas 2, str under 3)
        out[str(cell)] = rows.drop(columns="cell").reset_index(drop=True)
    return {c: out[c] for c in order if c in out}


@dataclass(frozen=True)
class StoreRead:
    """One store as read, before its cells are labelled (labels are relative to every cell a
    report shows, a joined store's included)."""

    dir: Path
    manifest: dict
    order: list[str]
    configs: dict[str, dict]
    learner_set: dict[str, dict]
    statuses: dict[str, dict]
    facts: dict[str, dict]
    metrics: dict[str, pd.DataFrame]
    # cell -> the suite of the store it was joined from ('' for the main store's own)
    origin: dict[str, str] = field(default_factory=dict)


def read_store(suite_dir: Path) -> StoreRead:
    if not (suite_dir / store.MANIFEST).is_file():
        raise HarnessError(
            f"{suite_dir}: not a run store (no {store.MANIFEST}); "
            "give RUNS/<suite> as written by `harness run`, or results/<suite> by `harness publish`"
        )
    manifest = store.read_manifest(suite_dir)
    order = manifest.get("cell_order") or list(manifest.get("cells", {}))
    configs = cell_configs(suite_dir, manifest, order)
    learner_set = {c: manifest["cells"].get(c, {}).get("learner_set") or {} for c in order}
    statuses = {c: store.read_status(suite_dir / c) for c in order}
    facts = {c: _dataset_facts(suite_dir / c) for c in order}
    if published(manifest) is not None:
        metrics = read_published_metrics(suite_dir, order)
    else:
        metrics = {}
        for cell in order:
            path = suite_dir / cell / store.METRICS
            if path.is_file() and path.stat().st_size > 0:
                metrics[cell] = read_metrics(path)
    return StoreRead(suite_dir, manifest, order, configs, learner_set, statuses, facts, metrics, {})


def _joined(main: StoreRead, other: StoreRead) -> StoreRead:
    """`main` with `other`'s cells beside its own, each named `<other suite>:<cell>` (so two
    stores of one suite never share a name); the manifest is main's, its cells extended."""
    suite = str(other.manifest.get("suite") or other.dir.name)
    prefix = f"{suite}:"

    def named(d: dict) -> dict:
        return {prefix + c: v for c, v in d.items()}

    manifest = {
        **main.manifest,
        "cells": {**main.manifest["cells"], **named(other.manifest["cells"])},
        "cell_order": [*main.order, *(prefix + c for c in other.order)],
        "joined": [*main.manifest.get("joined", []), _joined_entry(other)],
    }
    return StoreRead(
        main.dir,
        manifest,
        manifest["cell_order"],
        {**main.configs, **named(other.configs)},
        {**main.learner_set, **named(other.learner_set)},
        {**main.statuses, **named(other.statuses)},
        {**main.facts, **named(other.facts)},
        {**main.metrics, **named(other.metrics)},
        {**main.origin, **{prefix + c: suite for c in other.order}},
    )


def _joined_entry(other: StoreRead) -> dict:
    """What a report says of a store it shows beside the main one."""
    return {
        "dir": str(other.dir),
        "suite": other.manifest.get("suite"),
        "cells": len(other.order),
        "git_commit": other.manifest.get("git_commit"),
        "published": published(other.manifest) is not None,
    }


def _split_by_version(datasets: dict[str, str], facts: dict[str, dict]) -> dict[str, str]:
    """Dataset labels that keep generator versions apart: where cells of one label learnt from
    data of different versions (a user's store beside the published one, made before the
    generator changed), each gets its version (`lift-mh v3`, `lift-mh v4`)."""

    def version(cell: str):
        return (facts[cell].get("data_card") or {}).get("generator_version")

    versions: dict[str, set] = {}
    for cell, label in datasets.items():
        versions.setdefault(label, set()).add(version(cell))
    return {
        cell: f"{label} v{version(cell)}"
        if len(versions[label] - {None}) > 1 and version(cell) is not None
        else label
        for cell, label in datasets.items()
    }


def _apart(
    variants: dict[str, str], configs: dict, datasets: dict[str, str], origin: dict[str, str]
) -> dict[str, str]:
    """A joined store's cells that would share a label with the main store's (the same config
    run twice: `td3` in both) get their store in it (`td3[store=pub]`): runs of two stores are
    never averaged as seeds of one variant."""
    key = {c: (str(configs[c]["algorithm"]), datasets[c], v) for c, v in variants.items()}
    own = {key[c] for c in variants if not origin.get(c)}
    out = dict(variants)
    for c, v in variants.items():
        if origin.get(c) and key[c] in own:
            out[c] = ",".join(p for p in (v, f"store={origin[c]}") if p)
    return out


def read_suite_run(suite_dir: str | Path, joined: tuple[str | Path, ...] = ()) -> SuiteRun:
    """The store at `suite_dir` (a run store, or a published one), with the cells of each
    store in `joined` beside its own (`harness report RUNS/mine --with results/<suite>`):
    labels are computed over all of them, so a key that differs between the stores' cells
    names the variant, and data of different generator versions never shares a dataset label."""
    st = read_store(Path(suite_dir))
    for other in joined:
        st = _joined(st, read_store(Path(other)))
    manifest, order, configs = st.manifest, st.order, st.configs
    datasets = _split_by_version(dataset_labels(configs), st.facts)
    learner_set = st.learner_set
    variants = _apart(variant_labels(configs, datasets, learner_set), configs, datasets, st.origin)
    cell_rows, frames = [], []
    for cell in order:
        config, status = configs[cell], st.statuses[cell]
        row = {
            "cell": cell,
            "algorithm": config["algorithm"],
            "variant": variants[cell],
            "label": series_label(config["algorithm"], variants[cell]),
            "dataset": datasets[cell],
            "seed": int(config["seed"]),
            "status": status.get("status", "pending"),
            "stop_reason": status.get("stop_reason"),
            "env_step": status.get("env_step", 0),
            "grad_step": status.get("grad_step", 0),
            "wall_seconds": status.get("wall_seconds"),
            "q_range": tuple(config["q_range"]) if config.get("q_range") else None,
            **st.facts[cell],
        }
        cell_rows.append(row)
        if cell in st.metrics:
            m = st.metrics[cell].assign(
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
    return SuiteRun(st.dir, manifest, pd.DataFrame(cell_rows), metrics, configs, shared)
