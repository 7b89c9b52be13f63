"""`harness publish RUNS/SUITE [--out results/SUITE]`: a suite's finished cells as a small store
that ships with the code (harness/store.py, "A published store"), so that `harness report
results/<suite>` regenerates every table and figure a results page quotes on a fresh clone, and
`harness report RUNS/mine --with results/<suite>` sets a new variant beside them.

Only finished cells go in (done, diverged, budget_exceeded: a running cell's figures are not its
result); the manifest names the rest. No checkpoints, recordings or logs: what a report reads
and nothing else, the metrics in one zstd-compressed Parquet file.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd

from harness import store
from harness.errors import HarnessError
from harness.output_guard import FOLDER, Output, check_output, remove_ours, swap_in
from harness.version import version_line
from reports.fidelity import EVIDENCE, TABLE
from reports.runstore import published, read_store

KEPT = (EVIDENCE, TABLE)
"""Evidence another command writes into results/<suite>/ (`harness demos fidelity --write`):
publish keeps them where it finds them, and may write into a folder holding only them."""
CELL_FILES = (store.CONFIG, store.STATUS, store.DATASET)


def _ours(folder: Path) -> bool:
    return (folder / store.PUBLISHED_MARK).is_file() or all(
        p.name in KEPT and p.is_file() for p in folder.iterdir()
    )


PUBLISH_OUTPUT = Output(
    "--out",
    "harness publish",
    _ours,
    f"a published store, with {store.PUBLISHED_MARK}, or a folder of {' and '.join(KEPT)} alone",
    FOLDER,
)


def publish(suite_dir: str | Path, out: str | Path | None = None) -> tuple[Path, list[str], dict]:
    """Write the published store; (its folder, the cells published, the cells left out and
    their statuses)."""
    source = read_store(Path(suite_dir))
    suite = str(source.manifest.get("suite") or source.dir.name)
    final = check_output(
        Path("results") / suite if out is None else out, PUBLISH_OUTPUT, store_dir=source.dir
    )
    if final.resolve() == source.dir.resolve():
        raise HarnessError(f"--out {final}: is the store being published; give another folder")
    cells = [c for c in source.order if source.statuses[c].get("status") in store.FINISHED]
    left_out = {
        c: source.statuses[c].get("status", "pending") for c in source.order if c not in cells
    }
    if not cells:
        raise HarnessError(
            f"{source.dir}: no finished cell to publish ({len(left_out)} cells, none done, "
            "diverged or budget_exceeded); wait for one"
        )
    staging = final.with_name(final.name + ".new")
    remove_ours(staging, store.PUBLISHED_MARK, "harness publish")  # a killed publish's
    staging.mkdir(parents=True)
    (staging / store.PUBLISHED_MARK).write_text(
        f"published from {source.dir}; `harness publish` replaces this folder\n"
    )
    for cell in cells:
        (staging / cell).mkdir()
        for name in CELL_FILES:
            if (source.dir / cell / name).is_file():
                shutil.copyfile(source.dir / cell / name, staging / cell / name)
    frames = [source.metrics[c].assign(cell=c) for c in cells if c in source.metrics]
    columns = ["cell", *store.METRIC_COLUMNS]
    metrics = pd.concat(frames, ignore_index=True)[columns] if frames else pd.DataFrame()
    if metrics.empty:
        raise HarnessError(
            f"{source.dir}: its finished cells logged no metrics; nothing to publish"
        )
    metrics.to_parquet(
        staging / store.PUBLISHED_METRICS, index=False, compression="zstd", compression_level=19
    )
    manifest = {  # every cell's entry kept: what the suite planned, read by a report's header
        **source.manifest,
        "cell_order": cells,
        "published": {
            "source": str(source.dir),
            "source_cells": len(source.order),
            "source_cell_order": source.order,
            "left_out": left_out,
            "by": version_line(),
            **({"earlier": published(source.manifest)} if published(source.manifest) else {}),
        },
    }
    store.write_json(staging / store.MANIFEST, manifest)
    if final.is_dir():
        for name in KEPT:
            if (final / name).is_file():
                shutil.copyfile(final / name, staging / name)
        if not (final / store.PUBLISHED_MARK).is_file():  # evidence alone: copied, so ours now
            (final / store.PUBLISHED_MARK).write_text("evidence alone, copied into the new one\n")
    swap_in(staging, final, store.PUBLISHED_MARK, "harness publish")
    return final, cells, left_out


def folder_size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def publish_cli(args) -> int:
    out, cells, left_out = publish(args.suite_dir, args.out)
    n = f"{len(cells)} cell{'s' if len(cells) != 1 else ''}"
    print(f"published {n} to {out} ({folder_size(out) / 1e6:.2f} MB)")
    if left_out:
        counts: dict[str, int] = {}
        for status in left_out.values():
            counts[status] = counts.get(status, 0) + 1
        print(
            f"left out {len(left_out)} unfinished: "
            + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
            + " (the manifest's published.left_out names them; publish again once they finish)"
        )
    print(f"report: harness report {out}")
    return 0
