"""`harness run SUITE.yaml --from results/<suite>`: a run store started from a published store's
finished cells, so that a store lost with its machine (or a cluster's share of a suite) reruns
only what the published evidence lacks. A cell is taken where the published one finished with
the config this suite resolves it to, key for key; its config, status, dataset facts and metrics
rows come in as the cell wrote them and the runner skips it as finished. Nothing the store
already holds is replaced: a cell that has a status or metrics of its own keeps them.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from harness import store
from harness.config import to_mapping
from harness.errors import HarnessError
from harness.run.status import cells_text
from harness.run.suites import Suite
from harness.train.cell_config import stored_mapping  # as the runner's check reads a cell
from harness.train.metrics import MetricsWriter

if TYPE_CHECKING:  # pandas is imported where a published table is read (store), not by `run`
    import pandas as pd

_FOREIGN = ("pid", "runner_pid")  # another machine's processes: nothing here to ask about


def _first_difference(a, b, path: str = "") -> str | None:
    """The first key at which two loaded configs differ, as `a.b.c`; None where they are equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            where = f"{path}.{key}" if path else str(key)
            if key not in a or key not in b:
                return where
            found = _first_difference(a[key], b[key], where)
            if found:
                return found
        return None
    return None if a == b else (path or "the whole config")


def read_published(published_dir: Path) -> tuple[list[str], pd.DataFrame]:
    """A published store's cell order and metrics rows, read (and refused in one line) before
    the run writes anything."""
    if not (published_dir / store.PUBLISHED_MARK).is_file():
        raise HarnessError(
            f"--from {published_dir}: not a published store (no {store.PUBLISHED_MARK}); give "
            "results/<suite> as written by `harness publish`"
        )
    order = store.read_manifest(published_dir).get("cell_order") or []
    metrics = store.read_published_table(published_dir)
    return list(order), metrics


def _write_metrics(path: Path, rows: pd.DataFrame) -> None:
    """The rows written by the cell's own writer (harness/train/metrics.py), every bit kept;
    into a file beside, then renamed, so a killed take leaves no half a metrics.csv."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.unlink(missing_ok=True)  # a killed take's: the writer appends
    writer = MetricsWriter(tmp)
    for phase, grad, env, episode, metric, value in rows[list(store.METRIC_COLUMNS)].itertuples(
        index=False
    ):
        writer.log(phase, grad, env, episode, {metric: value})
    writer.close()
    tmp.replace(path)


def take_published(
    suite: Suite,
    suite_dir: Path,
    published_dir: Path,
    published: tuple[list[str], pd.DataFrame],
    selected: set[str],
) -> int:
    """Copy in the published finished cells (`read_published`) this suite has among
    `selected`, with equal configs, into cells of `suite_dir` that hold nothing of their own;
    how many were taken. The published cells that differ are named on stderr with where."""
    order, metrics = published
    taken, differ = 0, []
    for cell in suite.cells:
        source, d = published_dir / cell.id, suite_dir / cell.id
        if cell.id not in selected or cell.id not in order:
            continue
        status = store.read_status(source)
        if status.get("status") not in store.FINISHED:
            continue
        d.mkdir(parents=True, exist_ok=True)
        if not (d / store.CONFIG).exists():
            store.write_config(d, cell.config)
        own = store.read_status(d).get("status", "pending") != "pending"
        if own or (d / store.METRICS).exists():
            continue  # its own work: never replaced
        where = _first_difference(stored_mapping(source), to_mapping(cell.config))
        if where:
            differ.append(f"{cell.id} ({where})")
            continue
        if (source / store.DATASET).is_file():
            shutil.copyfile(source / store.DATASET, d / store.DATASET)
        _write_metrics(d / store.METRICS, metrics[metrics["cell"] == cell.id])
        kept = {k: v for k, v in status.items() if k not in _FOREIGN}
        store.write_json(d / store.STATUS, {**kept, "published_from": str(published_dir)})
        taken += 1
    print(f"harness: took {cells_text(taken)}, finished, from {published_dir}", file=sys.stderr)
    if differ:
        print(
            f"harness: {cells_text(len(differ))} published differ from this suite's config and run "
            f"here: {', '.join(differ)}",
            file=sys.stderr,
        )
    return taken
